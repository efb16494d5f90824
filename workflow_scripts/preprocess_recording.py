"""Rule preprocess_recording: read (any format), check, low-pass filter and segment a recording."""

import logging

from synergy_elbow.angles import ELBOW
from synergy_elbow.io import load_recording, read_events, read_meta
from synergy_elbow.io.folder import load_options
from synergy_elbow.io.plain import check_sidecar_rate
from synergy_elbow.logs import configure_logging
from synergy_elbow.preprocess import butterworth_lowpass, check_recording, segment_recording
from synergy_elbow.tables import write_table
from synergy_elbow.targets import assign_targets
from synergy_elbow.tracking import log_run, run_script


def _targets(movements, meta, segments, max_distance_m):
    """Without cues: targets from the fingertip's reach end, when the metadata places them."""
    if "targets" not in meta or not all(c in movements.columns for c in ELBOW):
        logging.info("no cue events and no target positions: targets left NA")
        return movements
    meta = {**meta, "segments": meta.get("segments", segments)}
    return assign_targets(movements, meta, max_distance_m=max_distance_m)


def main(smk) -> None:
    configure_logging(smk.log[0])
    w, cfg = smk.wildcards, smk.params.cfg
    importer = dict(getattr(smk.params, "importer", None) or {})
    source = str(getattr(smk.input, "recording", None) or smk.input.csv)
    events_path = getattr(smk.input, "events", None)
    meta = read_meta(smk.input.meta) if getattr(smk.input, "meta", None) else {}
    raw = load_recording(source, fs_hz=cfg["fs_hz"], **load_options(importer))
    if meta:
        check_sidecar_rate(
            meta, meta_path=smk.input.meta, source=source, data_rate_hz=raw.attrs["source_fs_hz"]
        )
    if meta.get("amputee", False):
        raw = raw.drop(columns=[c for c in ELBOW if c in raw.columns])
    clean = check_recording(
        raw,
        source=source,
        fs_hz=cfg["fs_hz"],
        max_gap_s=cfg["max_gap_s"],
        min_duration_s=cfg["min_duration_s"],
        required=list(smk.params.required),
    )
    filtered = butterworth_lowpass(clean, fs_hz=cfg["fs_hz"], **cfg["filter"])
    events = read_events(events_path) if events_path else None
    movements = segment_recording(
        filtered, events, source=source, fs_hz=cfg["fs_hz"], **cfg["segment"]
    )
    if events is None:
        segments = raw.attrs.get("segments", {})
        movements = _targets(movements, meta, segments, importer.get("max_target_distance_m"))
    for i, (key, value) in enumerate(
        (("protocol", w.protocol), ("subject", w.subject), ("session", w.session))
    ):
        movements.insert(i, key, value)
    inputs = [source] + ([events_path] if events_path else [])
    write_table(movements, smk.output.movements, "movements", config=cfg, inputs=inputs)
    n_movements = int(movements["movement"].nunique())
    logging.info("%s (%s): %d movements", source, raw.attrs.get("format"), n_movements)
    log_run(
        stage="preprocess",
        rule="preprocess_recording",
        wildcards={"protocol": w.protocol, "subject": w.subject, "session": w.session},
        params=cfg,
        metrics={"n_movements": n_movements, "duration_s": float(raw["time_s"].iloc[-1])},
    )


if __name__ == "__main__":
    run_script(main, snakemake)  # noqa: F821  (injected by Snakemake)
