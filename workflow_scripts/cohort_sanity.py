"""Rule cohort_sanity: the cohort's reaching kinematics beside published human values."""

import pandas as pd

from synergy_elbow.io import read_meta
from synergy_elbow.logs import configure_logging
from synergy_elbow.sanity import (
    fingertip_speed,
    joint_range_summary,
    movement_metrics,
    plot_sanity,
    published_reference,
    speed_profiles,
    summarise,
)
from synergy_elbow.tables import read_table, to_markdown, write_table, write_text
from synergy_elbow.tracking import log_run, run_script


def _recording_metrics(movements: pd.DataFrame, meta: dict) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Metrics and speed profiles of one recording from its detected movements."""
    samples = movements.assign(time_s=movements["onset_s"] + movements["time_s"])
    bounds = samples.groupby("movement").agg(onset_s=("time_s", "min"), offset_s=("time_s", "max"))
    columns = ["time_s", *[c for c in samples.columns if c[:3] in ("sh_", "el_", "hd_")]]
    samples = samples[columns].reset_index(drop=True)
    bounds = bounds.reset_index()
    # The movements are the pipeline's filtered ones: no second low-pass, one FK for both.
    track = fingertip_speed(samples, meta, cutoff_hz=None)
    return (
        movement_metrics(samples, bounds, meta, track=track),
        speed_profiles(samples, bounds, meta, track=track),
    )


def _without_elbow(subjects: dict[str, str]) -> str:
    """The subjects left out of this report and of every elbow model, and why."""
    lines = [f"- {who}: {why}" for who, why in sorted(subjects.items())] or ["- none"]
    return "\n## Subjects without elbow angles (treated as amputees)\n\n" + "\n".join(lines) + "\n"


def main(smk) -> None:
    configure_logging(smk.log[0])
    metas = {}
    for path in smk.input.meta:
        meta = read_meta(path)
        metas[meta.get("protocol"), meta.get("subject"), meta.get("session")] = meta
    frames, angles, profiles = [], [], []
    for path in smk.input.movements:
        movements = read_table(path, "movements")
        key = tuple(movements[["protocol", "subject", "session"]].iloc[0])
        angles.append(movements.filter(regex=r"^(sh|el)_"))
        meta = metas.get(key, {})
        if "segments" not in meta:
            continue  # no anthropometry: no fingertip, no hand-space metrics
        metrics, profile = _recording_metrics(movements, meta)
        profiles.append(profile.assign(movement=profile["movement"] + 10_000 * len(profiles)))
        frames.append(metrics.assign(protocol=key[0], subject=key[1], session=key[2]))
    metrics = pd.concat(frames, ignore_index=True)
    reference = published_reference()
    summary = summarise(metrics)
    ranges = joint_range_summary(pd.concat(angles, ignore_index=True), reference)
    inputs = [*smk.input.movements, *smk.input.meta]
    write_table(metrics, smk.output.metrics, "sanity_metrics", config=smk.params.cfg, inputs=inputs)
    write_text(summary.to_csv(index=False), smk.output.summary_csv)
    write_text(
        "# Cohort sanity report\n\nKinematics of every able-bodied movement (outward reach)\n\n"
        + to_markdown(summary)
        + "\n## Joint ranges over all movements\n\n"
        + to_markdown(ranges)
        + "\n## Published values\n\n"
        + to_markdown(reference)
        + _without_elbow(dict(smk.params.without_elbow)),
        smk.output.summary_md,
    )
    plot_sanity(metrics, reference, smk.output.figure, profiles=pd.concat(profiles))
    log_run(
        stage="data",
        rule="cohort_sanity",
        params=smk.params.cfg,
        metrics={"n_movements": len(metrics), "joints_within_rom": int(ranges["within_rom"].sum())},
        artifacts=[smk.output.figure, smk.output.summary_md],
    )


if __name__ == "__main__":
    run_script(main, snakemake)  # noqa: F821  (injected by Snakemake)
