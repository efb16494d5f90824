"""The real-people study's config slices: each rule's ``cfg`` param, typed
(:class:`~synergy_elbow.plumbing.config.RuleSlice`). A cohort's slice holds its own task and input
sets (``names.task_sets``, ``names.input_sets``), so the synthetic cohort's jobs do not
re-run when only the database's sets change."""

from typing import Any, Literal

from pydantic import Field

from synergy_elbow.plumbing.settings import MappedColumn, RuleSlice, TrainingConfig
from synergy_elbow.studies.real.names import input_sets, task_sets
from synergy_elbow.studies.study1.settings import LstmConfig, MethodologyConfig


def subject_map(real: dict[str, Any], subject: str) -> dict[str, Any]:
    """``real.column_map`` with the subject's sign overrides (``real.subject_signs``)."""
    signs = real["subject_signs"].get(subject, {})
    return {
        key: {**entry, "sign": signs.get(key, entry["sign"])}
        for key, entry in real["column_map"].items()
    }


class ImportRealSlice(RuleSlice):
    """One database subject's trials through the importer (rule ``import_real``)."""

    column_map: dict[str, MappedColumn] = Field(description="the subject's column map")
    scapula: dict[str, str] = Field(description="scapula columns -> database columns")
    angle_unit: Literal["deg", "rad"]
    source_fs_hz: float = Field(description="the database's rate, Hz")
    fs_hz: float = Field(description="the pipeline rate the trials are resampled to, Hz")
    resample: Literal["poly", "linear", "slerp"]

    @classmethod
    def take(cls, config: dict[str, Any], *, subject: str) -> dict[str, Any]:
        real = config["real"]
        return {
            "column_map": subject_map(real, subject),
            **{k: real[k] for k in ("scapula", "angle_unit", "source_fs_hz")},
            "fs_hz": config["preprocess"]["fs_hz"],
            "resample": config["data"]["importer"]["resample"],
        }


class CohortRealSlice(RuleSlice):
    """One synthetic subject's movements as trials (rule ``cohort_real``)."""

    trials: list[int] = Field(description="repetitions kept (training and test trials)")

    @classmethod
    def take(cls, config: dict[str, Any], **context: Any) -> dict[str, Any]:
        real = config["real"]
        return {"trials": sorted(real["train_trials"] + real["test_trials"])}


class DesignSlice(RuleSlice):
    """What a cohort's models are: task and input sets, split, synergies, network."""

    task_sets: dict[str, list[str]] = Field(description="task set -> tasks ([] = all)")
    input_sets: dict[str, list[str]] = Field(description="input set -> columns")
    train_trials: list[int]
    test_trials: list[int]
    methodologies: dict[str, MethodologyConfig]
    layers: int = Field(description="LSTM depth")
    window: int = Field(description="previous time steps per prediction")
    train_stride: int = Field(description="every n-th training window")
    lstm: LstmConfig
    training: TrainingConfig
    grid_training: Literal["batched", "one_at_a_time"] = Field(
        description="study1.grid_training: how a grid's models are trained"
    )
    variants: dict[str, list[str]] = Field(description="synergy variants (synergies.variants)")
    sign_reference: dict[str, list[str]]
    variance_threshold: float
    n_samples: int = Field(description="samples per time-normalised average")

    @classmethod
    def design(
        cls, config: dict[str, Any], cohort: str, methods: list[str], training: dict, stride: int
    ) -> dict[str, Any]:
        real, s1, syn = config["real"], config["study1"], config["synergies"]
        return {
            "task_sets": task_sets(cohort, real["task_sets"]),
            "input_sets": input_sets(cohort, real["input_sets"], list(real["scapula"])),
            "train_trials": real["train_trials"],
            "test_trials": real["test_trials"],
            "methodologies": {m: s1["methodologies"][m] for m in methods},
            "layers": real["layers"],
            "window": s1["window"],
            "train_stride": stride,
            "lstm": s1["lstm"],
            "training": training,
            "grid_training": s1["grid_training"],
            **{k: syn[k] for k in ("variants", "sign_reference", "variance_threshold")},
            "n_samples": config["preprocess"]["n_samples"],
        }


class TrainRealSlice(DesignSlice):
    """One subject's personal models (rule ``train_real``)."""

    @classmethod
    def take(cls, config: dict[str, Any], *, cohort: str) -> dict[str, Any]:
        real = config["real"]
        return cls.design(
            config, cohort, real["methodologies"], real["training"], real["train_stride"]
        )


class GenericRealSlice(DesignSlice):
    """The generic models that leave one subject out (rule ``generic_real``)."""

    subjects: list[str] = Field(description="the cohort's subjects")
    repetitions: int = Field(description="first training trials per task of each subject")

    @classmethod
    def take(cls, config: dict[str, Any], *, cohort: str, subjects: list[str]) -> dict[str, Any]:
        generic = config["real"]["generic"]
        design = cls.design(
            config, cohort, generic["methodologies"], generic["training"], generic["train_stride"]
        )
        return design | {
            "subjects": subjects,
            "repetitions": generic["repetitions"],
        }


class CrossRealSlice(RuleSlice):
    """Every (test subject, model subject) pair of a cohort (rule ``cross_subject_real``)."""

    subjects: list[str] = Field(description="the cohort's subjects")
    task_sets: dict[str, list[str]]
    input_sets: dict[str, list[str]]
    test_trials: list[int]
    methodologies: dict[str, MethodologyConfig]
    layers: int = Field(description="LSTM depth of the models")
    window: int
    calibrations: list[Literal["test", "model", "generic"]]
    direct_scaling: Literal["model", "test_subject"]

    @classmethod
    def take(cls, config: dict[str, Any], *, cohort: str, subjects: list[str]) -> dict[str, Any]:
        real, s1 = config["real"], config["study1"]
        return {
            "subjects": subjects,
            "task_sets": task_sets(cohort, real["task_sets"]),
            "input_sets": input_sets(cohort, real["input_sets"], list(real["scapula"])),
            "test_trials": real["test_trials"],
            "methodologies": {m: s1["methodologies"][m] for m in real["methodologies"]},
            "layers": real["layers"],
            "window": s1["window"],
            "calibrations": real["calibrations"],
            "direct_scaling": s1["cross_subject"]["direct_scaling"],
        }


class SummariseRealSlice(RuleSlice):
    """Tables, overview and summary of both cohorts (rule ``summarise_real``)."""

    comparisons: list[tuple[str, str, str]] = Field(description="(cohort, tasks, inputs)")
    layers: int
    calibrations: list[Literal["test", "model", "generic"]]
    alpha: float = Field(description="significance level of ANOVA/Tukey (study1.alpha)")

    @classmethod
    def take(cls, config: dict[str, Any], *, comparisons: list) -> dict[str, Any]:
        real = config["real"]
        return {
            "comparisons": comparisons,
            "layers": real["layers"],
            "calibrations": real["calibrations"],
            "alpha": config["study1"]["alpha"],
        }
