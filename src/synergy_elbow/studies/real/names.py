"""The real-people study's names, for the DAG and the package alike (no numpy, no torch):
cohorts, task codes, model names and the tables ``summarise_real`` writes.

Two cohorts run through the same code: ``UE_ADL`` (the shipped UE_ADLdatabase, 16 people)
and the synthetic cohort's protocol (``P1``: ``real.cohort_protocol``), each under
``results/real/<cohort>/``.
"""

from collections.abc import Mapping, Sequence

from synergy_elbow.studies.study1.names import model_name, table_schemas

DATABASE = "UE_ADL"
SESSION = "s1"
TASK_CODES = {"F": 1, "A": 2, "D": 3, "C": 4}
"""The database's tasks (forward reach, reach across, drink, comb) as target numbers."""
COHORT_TASKS = "targets"
"""The synthetic cohort's one task set: every target of its protocol."""
EVALUATIONS = ("within", "cross_test", "cross_model", "cross_generic", "loso")
"""The overview's evaluations: a subject's own models on its later trials, another
subject's models under each calibration, and the leave-one-subject-out generic models."""


def task_sets(cohort: str, configured: Mapping[str, Sequence[str]]) -> dict[str, list[str]]:
    """A cohort's task sets: the database's configured ones, or the cohort's one set."""
    if cohort == DATABASE:
        return {name: list(tasks) for name, tasks in configured.items()}
    return {COHORT_TASKS: []}


def input_sets(
    cohort: str, configured: Mapping[str, Sequence[str]], scapula: Sequence[str]
) -> dict[str, list[str]]:
    """A cohort's input sets: all configured for the database, those without scapula
    columns for the synthetic cohort (it has no scapula)."""
    return {
        name: list(cols)
        for name, cols in configured.items()
        if cohort == DATABASE or not set(cols) & set(scapula)
    }


def model_stem(tasks: str, method: str, layers: int, inputs: str) -> str:
    """File stem of one model: ``reaches_synergy2_M2_Ishoulder``."""
    return f"{tasks}_{model_name(method, layers, inputs)}"


def model_stems(
    tasks: Sequence[str], methods: Sequence[str], layers: int, inputs: Sequence[str]
) -> list[str]:
    """Every model stem of one subject's job, task set by task set."""
    return [model_stem(t, m, layers, i) for t in tasks for i in inputs for m in methods]


def prefix(cohort: str, tasks: str, inputs: str) -> str:
    """The table-name prefix of one comparison: ``ue_adl_reaches_shoulder_``."""
    return f"{cohort.lower()}_{tasks}_{inputs}_"


def table_schemas_real(
    comparisons: Sequence[tuple[str, str, str]], calibrations: Sequence[str]
) -> dict[str, str]:
    """Every table ``summarise_real`` writes, with its schema: study 1's numbered tables
    (2.3-2.11, the calibrations' with their suffix) per (cohort, tasks, inputs), then the
    overview and the generic models' table."""
    out = {}
    for cohort, tasks, inputs in comparisons:
        head = prefix(cohort, tasks, inputs)
        out |= {head + k: v for k, v in table_schemas([inputs], calibrations).items()}
    return out | {"overview": "real_overview", "loso_generic": "real_generic_table"}
