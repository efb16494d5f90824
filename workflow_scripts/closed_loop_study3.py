"""Rule closed_loop_study3: one subject's closed-loop episodes in every condition."""

from synergy_elbow.jobserver import hand_over

if __name__ == "__main__":  # run by Snakemake: in the warm job server, if one is up
    hand_over(snakemake)  # noqa: F821

import json
from pathlib import Path

from synergy_elbow.closed_loop.run import configs, run_subject
from synergy_elbow.closed_loop.slices import ClosedLoopStudy3Slice
from synergy_elbow.closed_loop.user import make_user
from synergy_elbow.logs import configure_logging
from synergy_elbow.realtime.export import load_realtime
from synergy_elbow.tables import write_table
from synergy_elbow.targets import segments_of
from synergy_elbow.tracking import log_run, run_script


def main(smk) -> None:
    import torch

    configure_logging(smk.log[0])
    torch.set_num_threads(1)
    cfg = ClosedLoopStudy3Slice.model_validate(smk.params.cfg)
    subject = smk.wildcards.subject
    meta = json.loads(Path(smk.input.meta).read_text())
    segments = None if cfg.synthetic else segments_of(meta)
    user = make_user(cfg.cohort, smk.params.seed, subject, segments)
    exports = {n: load_realtime(p) for n, p in zip(cfg.exports, smk.input.exports, strict=True)}
    control, task, tau = configs(cfg)
    out = run_subject(
        user,
        subject,
        exports,
        live_cfg=None,
        control=control,
        task=task,
        tau_s=tau,
        repetitions=cfg.closed_loop.repetitions,
        seed=smk.params.seed,
        goal_errors=cfg.goal_errors,
    )
    write_table(out["episodes"], smk.output.episodes, "closed_loop_episodes", config=cfg)
    write_table(out["frames"], smk.output.frames, "closed_loop_frames", config=cfg)
    touched = out["episodes"].groupby("condition")["touched"].sum()
    log_run(
        stage="study3",
        rule="closed_loop_study3",
        wildcards={"subject": subject},
        params=cfg,
        metrics={f"touched.{c}": float(v) for c, v in touched.items()},
    )


if __name__ == "__main__":
    run_script(main, snakemake)  # noqa: F821  (injected by Snakemake)
