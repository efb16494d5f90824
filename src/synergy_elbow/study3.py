"""Study 3 (SPEC §8): synergy-space CNN-LSTM models of 3D reaching, personal and generic.

A model predicts the activations of a synergy space (PCA of the scaled training averages,
SPEC §5) from shoulder (3DOF) or shoulder and head (6DOF) angles; the reconstruction
``C Wᵀ + mean`` gives the elbow rows, the inverse scaling degrees. Three kinds:

* ``p``: a P-Model, one subject's own training repetitions and own synergy space;
* ``g``: the G-Model, the first ``generic_repetitions`` repetitions per target of every
  able-bodied subject, in the generalised synergy space (SPEC §9: PCA of all subjects'
  pooled training averages);
* ``gavg``: the G-Model-AVG, the across-subject average movement per target, same space.

Every model file carries its scaling and synergy matrix (``realtime.export.realtime_extra``),
so evaluation, the amputee validation and the TorchScript export read nothing else.
"""

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from synergy_elbow.kinematics import ELBOW
from synergy_elbow.models import ModelSpec
from synergy_elbow.preprocess import (
    angle_columns,
    apply_scaling,
    average_movements,
    fit_scaling,
    invert_scaling,
    time_normalise,
)
from synergy_elbow.realtime.export import realtime_extra
from synergy_elbow.synergy import Synergies, fit_synergies, read_weights, stack_movements
from synergy_elbow.train import (
    TrainConfig,
    TrainResult,
    fit_model,
    make_windows,
    predict,
    progress_logger,
)

FloatArray = NDArray[np.float64]
MODEL_LABELS = {"p": "P-Model", "g": "G-Model", "gavg": "G-Model-AVG"}
GENERIC = "generic"
VARIANT = "study3"

log = logging.getLogger(__name__)


class Study3Error(ValueError):
    """Data that study 3 cannot use; the message says which."""


# --- data --------------------------------------------------------------------------------------


def split_train_test(
    movements: pd.DataFrame,
    /,
    *,
    train_session: str,
    test_session: str | None,
    test_repetitions: int,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Training and test movements of one subject: two sessions, or (``test_session`` None)
    the last ``test_repetitions`` repetitions per target of the training session as test."""
    train = movements[movements["session"] == train_session]
    if train.empty:
        raise Study3Error(f"no movements of the training session {train_session!r}")
    if test_session is not None:
        test = movements[movements["session"] == test_session]
        if test.empty:
            raise Study3Error(f"no movements of the test session {test_session!r}")
        return train.copy(), test.copy()
    reps = train.groupby("target")["repetition"].transform(lambda r: r.rank(method="dense"))
    last = train.groupby("target")["repetition"].transform("nunique")
    held = reps > last - test_repetitions
    if held.all() or not held.any():
        raise Study3Error(
            f"cannot hold out {test_repetitions} repetitions per target: "
            f"{int(last.min())} per target recorded"
        )
    return train[~held].copy(), train[held].copy()


def first_repetitions(movements: pd.DataFrame, /, *, n: int) -> pd.DataFrame:
    """The first ``n`` repetitions (in repetition order) of every target."""
    rank = movements.groupby("target")["repetition"].rank(method="dense")
    return movements[rank <= n].copy()


def averages_with_time(movements: pd.DataFrame, /, *, n_samples: int) -> pd.DataFrame:
    """Per-target averages (``preprocess.average_movements``) with ``time_s`` = phase x the
    target's mean duration."""
    cols = ["movement", "target", "repetition", "sample", "time_s", *angle_columns(movements)]
    averages = average_movements(movements[cols], n_samples=n_samples)
    duration = movements.groupby("movement").agg(target=("target", "first"), d=("time_s", "max"))
    mean = duration.groupby("target")["d"].mean()
    averages["target"] = averages["target"].astype("int64")
    averages["time_s"] = averages["phase"] * mean.loc[averages["target"]].to_numpy()
    return averages


def across_subject_average(
    averages: Sequence[pd.DataFrame], /, *, time_base: str, fs_hz: float
) -> pd.DataFrame:
    """The average movement per target over subjects' averages (equal ``n_samples``), as a
    movements-like table (movement = target - 1). ``time_base="fs"`` resamples each target
    to its mean duration at ``fs_hz``; ``"normalised"`` keeps the samples."""
    cols = [c for c in angle_columns(averages[0]) if all(c in a for a in averages)]
    stacked = pd.concat([a[["target", "sample", "time_s", *cols]] for a in averages])
    mean = stacked.groupby(["target", "sample"], sort=True).mean().reset_index()
    parts = []
    for target, part in mean.groupby("target", sort=True):
        values = part[cols].to_numpy(float)
        duration = float(part["time_s"].max())
        n = max(int(round(duration * fs_hz)) + 1, 2) if time_base == "fs" else len(part)
        values = time_normalise(values, n_samples=n)
        frame = pd.DataFrame(values, columns=cols)
        frame.insert(0, "time_s", np.linspace(0.0, duration, n))
        frame.insert(0, "sample", np.arange(n, dtype=np.int64))
        frame.insert(0, "repetition", 1)
        frame.insert(0, "target", int(target))
        frame.insert(0, "movement", int(target) - 1)
        parts.append(frame)
    return pd.concat(parts, ignore_index=True)


# --- synergy spaces ----------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SynergySpace:
    """Synergies of ``dofs`` (scaled units) and the [-1, 1] scaling of every angle."""

    synergies: Synergies
    dofs: list[str]
    scaling: pd.DataFrame

    def elbow_deg(self, activations: FloatArray) -> FloatArray:
        """Activations (samples x kept) -> el_x, el_y in degrees (samples x 2)."""
        full = self.synergies.reconstruct(np.asarray(activations, float))
        elbow = full[:, [self.dofs.index(c) for c in ELBOW]]
        return invert_scaling(elbow, self.scaling, columns=list(ELBOW))

    def activations(self, movements: pd.DataFrame) -> FloatArray:
        """Activations of (unscaled, degrees) data: projection of the scaled DOFs onto W."""
        scaled = apply_scaling(movements, self.scaling)
        return self.synergies.project(scaled[self.dofs].to_numpy(float))


def fit_space(
    averages: pd.DataFrame,
    /,
    *,
    dofs: Sequence[str],
    variance_threshold: float,
    components: int | None = None,
) -> SynergySpace:
    """Scaling and synergies fitted on training averages (one subject's or pooled).

    ``components`` fixes the number kept; None keeps the fewest explaining more than
    ``variance_threshold``. Component signs: el_y positive in the first (as the synergies
    stage), the largest loading positive in the others.
    """
    columns = angle_columns(averages)
    missing = [d for d in dofs if d not in columns]
    if missing:
        raise Study3Error(f"fit_space: averages lack the synergy DOFs {missing}")
    scaling = fit_scaling(averages, columns=columns)
    X = stack_movements(apply_scaling(averages, scaling), columns=dofs)
    reference = [list(dofs).index("el_y")]
    chosen = fit_synergies(X, variance_threshold=variance_threshold, sign_reference=reference)
    full = fit_synergies(X, variance_threshold=1.0, sign_reference=reference)
    k = components or chosen.n_kept
    syn = Synergies(
        W=full.W[:, :k].copy(),
        C=full.C[:, :k].copy(),
        mean=full.mean,
        explained_variance_ratio=full.explained_variance_ratio,
        n_kept=k,
        variance_threshold=variance_threshold,
    )
    return SynergySpace(syn, list(dofs), scaling)


def pool_averages(averages: Sequence[pd.DataFrame]) -> pd.DataFrame:
    """Subjects' averages stacked as one table of distinct 'targets' (subject-major), for a
    generalised synergy matrix (SPEC §9) and a common scaling."""
    parts = []
    for i, a in enumerate(averages):
        part = a.copy()
        part["target"] = part["target"].astype("int64") + 1000 * i
        parts.append(part)
    return pd.concat(parts, ignore_index=True)


def space_tables(
    space: SynergySpace, /, *, protocol: str, subject: str
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The ``synergy_weights`` (every component, kept flagged) and ``scaling`` tables."""
    syn = space.synergies
    n = syn.explained_variance_ratio.size
    W = np.zeros((len(space.dofs), n))
    W[:, : syn.n_kept] = syn.W
    weights = pd.DataFrame(
        {
            "protocol": protocol,
            "subject": subject,
            "variant": VARIANT,
            "dof": np.repeat(space.dofs, n),
            "component": np.tile(np.arange(1, n + 1), len(space.dofs)),
            "weight": W.ravel(),
            "mean": np.repeat(syn.mean, n),
            "kept": np.tile(np.arange(1, n + 1) <= syn.n_kept, len(space.dofs)),
        }
    )
    weights = weights[weights["kept"]].reset_index(drop=True)
    scaling = space.scaling.copy()
    scaling.insert(0, "subject", subject)
    scaling.insert(0, "protocol", protocol)
    return weights, scaling


def space_from_extra(extra: Mapping) -> SynergySpace:
    """The synergy space stored in a model file's ``extra`` (``realtime_extra`` layout)."""
    syn = extra["synergies"]
    W = np.asarray(syn["W"], float)
    synergies = Synergies(
        W=W,
        C=np.empty((0, W.shape[1])),
        mean=np.asarray(syn["mean"], float),
        explained_variance_ratio=np.full(W.shape[1], np.nan),
        n_kept=W.shape[1],
        variance_threshold=float("nan"),
    )
    return SynergySpace(synergies, list(syn["dofs"]), pd.DataFrame(extra["feature_scaling"]))


def space_from_tables(weights: pd.DataFrame, scaling: pd.DataFrame) -> SynergySpace:
    """The synergy space of stored ``synergy_weights`` (kept components) and ``scaling``."""
    kept = weights[weights["kept"] & (weights["variant"] == VARIANT)]
    dofs = list(dict.fromkeys(kept["dof"]))
    syn = read_weights(kept, variant=VARIANT, n_components=int(kept["component"].nunique()))
    return SynergySpace(syn, dofs, scaling[["column", "center_deg", "half_range_deg"]].copy())


# --- models ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Fitted:
    """A trained study-3 model with what its file and the training table need."""

    result: TrainResult
    spec: ModelSpec
    extra: dict
    n_movements: int
    n_windows: int


def _ordered(movements: pd.DataFrame) -> pd.DataFrame:
    return movements.sort_values(["movement", "sample"], kind="stable").reset_index(drop=True)


def input_sequences(
    movements: pd.DataFrame, space: SynergySpace, /, *, columns: Sequence[str]
) -> list[FloatArray]:
    """Per movement (in movement order) the scaled input columns."""
    scaled = apply_scaling(_ordered(movements), space.scaling)
    return [g[list(columns)].to_numpy(float) for _, g in scaled.groupby("movement", sort=True)]


def fit_space_model(
    train: pd.DataFrame,
    space: SynergySpace,
    /,
    *,
    columns: Sequence[str],
    network: Mapping[str, float],
    train_cfg: TrainConfig,
    window: int,
    stride: int,
    label: str,
    meta: Mapping[str, object],
    inputs_data: pd.DataFrame | None = None,
) -> Fitted:
    """Train a CNN-LSTM from ``columns`` to the space's activations on every ``stride``-th
    window of the training movements (ETA lines in the log).

    ``inputs_data``: the same movements (same ``movement``/``sample`` rows) whose
    ``columns`` the network is fed instead, e.g. low-passed as the live path does; the
    targets stay the activations of ``train``."""
    ordered = _ordered(train)
    source = ordered if inputs_data is None else _same_rows(_ordered(inputs_data), ordered)
    x = input_sequences(source, space, columns=columns)
    c = space.activations(ordered)
    bounds = np.cumsum([0, *(len(s) for s in x)])
    y = [c[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
    X, Y, index = make_windows(x, y, window=window)
    keep = index[:, 1] % stride == 0
    spec = ModelSpec(
        kind="cnn_lstm", n_inputs=len(columns), n_outputs=space.synergies.n_kept, **network
    )
    progress = progress_logger(label, train_cfg, log=log.info)
    result = fit_model(spec, X[keep], Y[keep], train_cfg, index=index[keep], progress=progress)
    syn = space.synergies
    extra = realtime_extra(
        columns,
        space.scaling,
        synergy_dofs=space.dofs,
        synergy_W=syn.W,
        synergy_mean=syn.mean,
        window=window,
    )
    extra |= dict(meta) | {"best_epoch": result.best_epoch, "epochs_run": result.epochs_run}
    log.info(
        "%s: %d windows, %d epochs (best %d), %.1f s",
        label,
        int(keep.sum()),
        result.epochs_run,
        result.best_epoch,
        result.wall_s,
    )
    return Fitted(result, spec, extra, len(x), int(keep.sum()))


def _same_rows(inputs: pd.DataFrame, targets: pd.DataFrame) -> pd.DataFrame:
    keys = ["movement", "sample"]
    if len(inputs) != len(targets) or not inputs[keys].equals(targets[keys]):
        raise Study3Error("inputs_data: not the same movement/sample rows as the training data")
    return inputs


def seeded(cfg: TrainConfig, seed: int, name: str) -> TrainConfig:
    """The trainer settings with a per-model seed from the one config seed."""
    import zlib

    return replace(cfg, seed=zlib.crc32(f"{seed}/study3/{name}".encode()) & 0x7FFFFFFF)


def predict_elbow(
    model, extra: Mapping, movements: pd.DataFrame, /
) -> tuple[pd.DataFrame, FloatArray]:
    """Elbow degrees (samples x 2) predicted for every sample of ``movements`` (ordered by
    movement and sample; the ordered table is returned beside them)."""
    space = space_from_extra(extra)
    ordered = _ordered(movements)
    x = input_sequences(ordered, space, columns=extra["columns"])
    X, _, _ = make_windows(x, None, window=int(extra["window"]))
    return ordered, space.elbow_deg(predict(model, X))


def training_row(fitted: Fitted, **keys: object) -> dict[str, object]:
    """One row of the ``study3_training`` table."""
    n_params = sum(p.numel() for p in fitted.result.model.parameters())
    return {
        **keys,
        "n_movements": fitted.n_movements,
        "n_windows": fitted.n_windows,
        "epochs": fitted.result.epochs_run,
        "best_epoch": fitted.result.best_epoch,
        "train_s": float(fitted.result.wall_s),
        "n_parameters": int(n_params),
    }


# --- jobs ----------------------------------------------------------------------------------------


def subject_space(train: pd.DataFrame, /, *, cfg: Mapping) -> SynergySpace:
    """A subject's own synergy space from the averages of its training repetitions."""
    averages = averages_with_time(train, n_samples=cfg["n_samples"])
    return fit_space(
        averages,
        dofs=cfg["synergy_dofs"],
        variance_threshold=cfg["variance_threshold"],
        components=cfg["components"],
    )


def split(movements: pd.DataFrame, /, *, cfg: Mapping) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``split_train_test`` with the study-3 config slice."""
    return split_train_test(
        movements,
        train_session=cfg["train_session"],
        test_session=cfg["test_session"],
        test_repetitions=cfg["test_repetitions"],
    )


def generic_data(
    trains: Mapping[str, pd.DataFrame], /, *, cfg: Mapping
) -> tuple[SynergySpace, pd.DataFrame, pd.DataFrame]:
    """The generalised synergy space (pooled training averages of every subject), the
    G-Model data (the first ``generic_repetitions`` per target of each subject) and the
    G-Model-AVG data (the across-subject average per target), both movements tables."""
    averages = [averages_with_time(t, n_samples=cfg["n_samples"]) for t in trains.values()]
    space = fit_space(
        pool_averages(averages),
        dofs=cfg["synergy_dofs"],
        variance_threshold=cfg["variance_threshold"],
        components=cfg["components"],
    )
    parts = []
    for i, train in enumerate(trains.values()):
        part = first_repetitions(train, n=cfg["generic_repetitions"])
        part["movement"] = part["movement"].astype("int64") + 100_000 * i
        parts.append(part)
    g_data = pd.concat(parts, ignore_index=True)
    avg = across_subject_average(averages, time_base=cfg["average_time_base"], fs_hz=cfg["fs_hz"])
    avg = avg.assign(protocol=cfg["protocol"], subject="average", session=cfg["train_session"])
    avg["target"] = pd.array(avg["target"], dtype="Int64")
    avg["repetition"] = pd.array(avg["repetition"], dtype="Int64")
    avg["onset_s"] = 0.0
    return space, g_data, avg


def train_input_sets(
    train: pd.DataFrame,
    space: SynergySpace,
    /,
    *,
    cfg: Mapping,
    model: str,
    model_subject: str,
    seed: int,
    model_path: Mapping[str, str],
    inputs_data: pd.DataFrame | None = None,
    input_filter: str = "zero_phase",
    member: int = 1,
) -> dict[str, pd.DataFrame]:
    """Train, save and tabulate one model per input set of ``model_path`` (keys of
    ``cfg["inputs"]``). ``inputs_data`` and ``input_filter``: the network's inputs and
    their name (``fit_space_model``); ``member`` > 1: an ensemble member, its own seed."""
    from synergy_elbow.train import save_model

    rows, histories = [], []
    base = TrainConfig(**cfg["training"], progress_every=5)
    sets = {k: v for k, v in cfg["inputs"].items() if k in model_path}
    warm_up(len(next(iter(sets.values()))), cfg["network"], threads=base.threads)
    for i, (inputs, columns) in enumerate(sets.items(), start=1):
        keys = {"model": model, "inputs": inputs, "model_subject": model_subject}
        seed_name = f"{model}_{inputs}_{model_subject}" + (f"_m{member}" if member > 1 else "")
        # the same seed for both input filters: the filter is the only difference
        name = seed_name + ("" if input_filter == "zero_phase" else f"_{input_filter}")
        log.info("model %d/%d: %s", i, len(sets), name)
        fitted = fit_space_model(
            train,
            space,
            columns=columns,
            network=cfg["network"],
            train_cfg=seeded(base, seed, seed_name),
            window=cfg["window"],
            stride=cfg["train_stride"],
            label=name,
            meta={**keys, "input_filter": input_filter, "member": member},
            inputs_data=inputs_data,
        )
        save_model(model_path[inputs], fitted.result.model, fitted.spec, fitted.extra)
        rows.append(training_row(fitted, **keys))
        histories.append(fitted.result.history.assign(**keys))
    return {"training": pd.DataFrame(rows), "history": pd.concat(histories, ignore_index=True)}


def warm_up(n_inputs: int, network: Mapping[str, float], *, threads: int) -> None:
    """One forward/backward pass of a throw-away network: the first LSTM call of a process
    costs seconds of library set-up, which would otherwise be billed to the first model's
    training time (and skew the G vs G-AVG comparison)."""
    import torch

    from synergy_elbow.models import build_model

    spec = ModelSpec(kind="cnn_lstm", n_inputs=n_inputs, n_outputs=1, **network)
    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        net = build_model(spec, seed=0)
        net(torch.zeros(8, 10, n_inputs)).sum().backward()
    finally:
        torch.set_num_threads(previous)


def training_children(training: pd.DataFrame, paths: Mapping[str, str], params: Mapping) -> list:
    """One MLflow child run per trained model (its training facts as metrics)."""
    from synergy_elbow.tracking import ChildRun

    facts = ("n_movements", "n_windows", "epochs", "best_epoch", "train_s", "n_parameters")
    return [
        ChildRun(
            f"{r['model']}_{r['inputs']}_{r['model_subject']}",
            params={**params["network"], **params["training"], "inputs": r["inputs"]},
            metrics={k: float(r[k]) for k in facts},
            artifacts=[paths[r["inputs"]]],
        )
        for r in training.to_dict("records")
    ]
