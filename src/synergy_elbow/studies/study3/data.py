"""Study 3 data (SPEC §8): the train/test split, the averages and the synergy spaces.

A model predicts the activations of a synergy space (PCA of the scaled training averages,
SPEC §5) from shoulder (3DOF) or shoulder and head (6DOF) angles; the reconstruction
``C Wᵀ + mean`` gives the elbow rows, the inverse scaling degrees. Three kinds:

* ``p``: a P-Model, one subject's own training repetitions and own synergy space;
* ``g``: the G-Model, the first ``generic_repetitions`` repetitions per target of every
  able-bodied subject, in the generalised synergy space (SPEC §9: PCA of all subjects'
  pooled training averages);
* ``gavg``: the G-Model-AVG, the across-subject average movement per target, same space.

Every model file carries its scaling and synergy matrix (``train.realtime_extra``),
so evaluation, the amputee validation and the TorchScript export read nothing else.
"""

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from synergy_elbow.angles import ELBOW
from synergy_elbow.preprocess import (
    angle_columns,
    apply_scaling,
    averages_with_time,
    fit_scaling,
    invert_scaling,
    time_normalise,
)
from synergy_elbow.studies.study3.names import VARIANT
from synergy_elbow.studies.study3.slices import GenericDataStudy3Slice, SpaceSlice, SplitSlice
from synergy_elbow.synergy import Synergies, fit_synergies, read_weights, stack_movements

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]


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


def ordered_rows(movements: pd.DataFrame) -> pd.DataFrame:
    return movements.sort_values(["movement", "sample"], kind="stable").reset_index(drop=True)


def input_sequences(
    movements: pd.DataFrame, space: SynergySpace, /, *, columns: Sequence[str]
) -> list[FloatArray]:
    """Per movement (in movement order) the scaled input columns."""
    missing = [c for c in columns if c not in movements.columns]
    if missing:
        raise Study3Error(
            f"the movements lack the model's input columns {missing}"
            + (" (a goal model: the sidecars' targets give them)" if "goal_x" in missing else "")
        )
    scaled = apply_scaling(ordered_rows(movements), space.scaling)
    return [g[list(columns)].to_numpy(float) for _, g in scaled.groupby("movement", sort=True)]


# --- jobs ----------------------------------------------------------------------------------------


def subject_space(train: pd.DataFrame, /, *, cfg: SpaceSlice) -> SynergySpace:
    """A subject's own synergy space from the averages of its training repetitions."""
    averages = averages_with_time(train, n_samples=cfg.n_samples)
    return fit_space(
        averages,
        dofs=cfg.synergy_dofs,
        variance_threshold=cfg.variance_threshold,
        components=cfg.components,
    )


def goal_data(g_data: pd.DataFrame, sidecars: Mapping[str, str], /) -> pd.DataFrame:
    """The G-Model data with each subject's goal (``goal.with_goal``) from its sidecar
    (``sidecars``: subject -> JSON file); an error names the file that lacks targets."""
    import json
    from pathlib import Path

    from synergy_elbow.goal import goal_positions, with_goal

    parts = []
    for subject, rows in g_data.groupby("subject", sort=False):
        path = sidecars[str(subject)]
        goals = goal_positions(json.loads(Path(path).read_text()), source=path)
        parts.append(with_goal(rows, goals, source=path))
    return pd.concat(parts).loc[g_data.index]


def goal_scaling(g_data: pd.DataFrame, scaling: pd.DataFrame, /) -> pd.DataFrame:
    """The generic ``scaling`` table with the goal's rows appended: the goal's range over
    the G-Model data mapped to [-1, 1] as the angles' are (centre and half range in cm,
    in the ``*_deg`` columns that hold each row's own unit)."""
    from synergy_elbow.goal import GOAL_COLUMNS

    rows = fit_scaling(g_data, columns=GOAL_COLUMNS)
    keys = scaling.iloc[:1][[c for c in scaling.columns if c not in rows.columns]]
    rows = rows.assign(**{c: keys[c].iloc[0] for c in keys.columns})[list(scaling.columns)]
    return pd.concat([scaling, rows], ignore_index=True)


def split(movements: pd.DataFrame, /, *, cfg: SplitSlice) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``split_train_test`` with the study-3 config slice."""
    return split_train_test(
        movements,
        train_session=cfg.train_session,
        test_session=cfg.test_session,
        test_repetitions=cfg.test_repetitions,
    )


def generic_data(
    trains: Mapping[str, pd.DataFrame], /, *, cfg: GenericDataStudy3Slice
) -> tuple[SynergySpace, pd.DataFrame, pd.DataFrame]:
    """The generalised synergy space (pooled training averages of every subject), the
    G-Model data (the first ``generic_repetitions`` per target of each subject) and the
    G-Model-AVG data (the across-subject average per target), both movements tables."""
    averages = [averages_with_time(t, n_samples=cfg.n_samples) for t in trains.values()]
    space = fit_space(
        pool_averages(averages),
        dofs=cfg.synergy_dofs,
        variance_threshold=cfg.variance_threshold,
        components=cfg.components,
    )
    parts = []
    for i, train in enumerate(trains.values()):
        part = first_repetitions(train, n=cfg.generic_repetitions)
        part["movement"] = part["movement"].astype("int64") + 100_000 * i
        parts.append(part)
    g_data = pd.concat(parts, ignore_index=True)
    avg = across_subject_average(averages, time_base=cfg.average_time_base, fs_hz=cfg.fs_hz)
    avg = avg.assign(protocol=cfg.protocol, subject="average", session=cfg.train_session)
    avg["target"] = pd.array(avg["target"], dtype="Int64")
    avg["repetition"] = pd.array(avg["repetition"], dtype="Int64")
    avg["onset_s"] = 0.0
    return space, g_data, avg
