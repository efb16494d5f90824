"""The study-3 forward-kinematics reference: do the measured angles touch their targets?

Every P3 subject's recording of the default cohort goes through the pipeline's check,
filter and segmentation, and the fingertip of the measured angles (study 3's forward
kinematics, the sidecar's arm) is compared with each target, with and without the P3
avatar-feedback drift compensation and without any drift (issue 13, docs/cohort.md).
Writes results/bench/fk_reference.json.
"""

import json
import time
from pathlib import Path

import pandas as pd
from common import (  # bench/common.py (run as python bench/fk_reference.py)
    cpu_model,
    recording_movements,
)

from synergy_elbow.cohort import generate_recording
from synergy_elbow.cohort.params import CohortConfig
from synergy_elbow.plumbing.config import validate_config
from synergy_elbow.studies.study3.evaluate import eval_subject, measured_touches
from synergy_elbow.studies.study3.reach import arm_of
from synergy_elbow.studies.study3.settings import FixedArmConfig

OUT = Path("results/bench/fk_reference.json")


def touches(cfg: dict, overrides: dict) -> pd.DataFrame:
    cohort = CohortConfig.model_validate({**cfg["data"]["synthetic"], **overrides})
    pre, s3 = cfg["preprocess"], cfg["study3"]
    rows = []
    n = cohort.subjects["P3"]
    for subject in [f"S{i:02d}" for i in range(1, n + 1)]:
        rec = generate_recording("P3", subject, "s1", cfg=cohort, seed=cfg["seed"])
        movements = recording_movements(rec, subject, pre)
        arm = arm_of(rec.meta, mode=s3["arm"], fixed=FixedArmConfig.model_validate(s3["fixed_arm"]))
        subject_eval = eval_subject(subject, movements, rec.meta, arm)
        rows.append(measured_touches(subject_eval, radius_m=s3["touch_radius_m"]))
    return pd.concat(rows, ignore_index=True)


def main() -> None:
    cfg = validate_config({})
    cases = {
        "avatar feedback (default)": {},
        "drift uncompensated": {"avatar_feedback": {"P3": False}},
        "no drift": {"drift_deg_per_sqrt_min": 0.0},
    }
    result = {"date": time.strftime("%Y-%m-%d"), "cpu": cpu_model(), "cases": {}}
    for name, overrides in cases.items():
        t = touches(cfg, overrides)
        result["cases"][name] = {
            "touched": int(t["touched"].sum()),
            "movements": len(t),
            "closest_mean_cm": round(100 * float(t["closest_m"].mean()), 2),
            "closest_max_cm": round(100 * float(t["closest_m"].max()), 2),
        }
        print(name, result["cases"][name], flush=True)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
