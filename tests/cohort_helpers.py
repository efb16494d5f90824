"""The cohort before its calibration on real people (``config/cohort_minimum_jerk.yaml``):
every reach one minimum-jerk stroke, for the tests of that stroke's known properties."""

from pathlib import Path

import yaml

from synergy_elbow.cohort import CohortConfig

MINIMUM_JERK_OVERLAY = Path(__file__).resolve().parents[1] / "config" / "cohort_minimum_jerk.yaml"


def minimum_jerk_overlay() -> dict:
    return yaml.safe_load(MINIMUM_JERK_OVERLAY.read_text())


def minimum_jerk_config(**changes) -> CohortConfig:
    """The default cohort with the overlay's values (and ``changes``) applied."""
    return CohortConfig.model_validate({**minimum_jerk_overlay()["data"]["synthetic"], **changes})
