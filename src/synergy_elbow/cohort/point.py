"""The cohort's elbow for one fingertip point in float arithmetic (``PointElbow``): the
closed loop asks for one point a frame, where ``recording.arm_posture``'s array calls cost
far more than their arithmetic. A module of its own, so that the recordings' generator does
not depend on it (a change here re-runs only the closed loop)."""

import math
from dataclasses import dataclass

import numpy as np

from synergy_elbow.cohort.params import CohortConfig
from synergy_elbow.cohort.recording import _rest_swivel
from synergy_elbow.cohort.traits import SubjectTraits
from synergy_elbow.kinematics import FloatArray


def _softplus(a: float) -> float:
    """``np.logaddexp(0.0, a)`` of one float, in the same two branches."""
    return a + math.log1p(math.exp(-a)) if a >= 0.0 else math.log1p(math.exp(a))


@dataclass(frozen=True)
class PointElbow:
    """``arm_posture``'s elbow (el_x, el_y), deg, at one fingertip point: the same formulas
    in float arithmetic, with what does not change per subject computed once. The closed
    loop asks for one point a frame, where array calls cost far more than their arithmetic;
    equal to ``arm_posture`` to float rounding (tests/test_closed_loop.py)."""

    shoulder: tuple[float, float, float]
    rest: tuple[float, float, float]
    gradient: tuple[float, float, float]
    distance_gain: float
    rest_swivel: float
    rest_reach: float
    upper_arm: float
    forearm_hand: float
    pronation_fraction: float
    pronation_offset: float
    pronation_limits: tuple[float, float]

    @classmethod
    def of(
        cls, cfg: CohortConfig, protocol: str, traits: SubjectTraits, rest_w: FloatArray
    ) -> "PointElbow":
        """The subject's resolution, as ``arm_posture(cfg, protocol, traits, rest_w, .)``."""
        seg = traits.segments
        shoulder = np.asarray(seg.shoulder, float)
        rest = np.asarray(rest_w, float)
        lo, hi = cfg.pronation_limits_deg
        return cls(
            shoulder=tuple(map(float, shoulder)),
            rest=tuple(map(float, rest)),
            gradient=tuple(map(float, traits.swivel_gradient_deg_per_m)),
            distance_gain=float(traits.swivel_distance_deg_per_m),
            rest_swivel=_rest_swivel(cfg, protocol, traits, rest),
            rest_reach=float(np.linalg.norm(rest - shoulder)),
            upper_arm=float(seg.upper_arm_m),
            forearm_hand=float(seg.forearm_m + seg.hand_m),
            pronation_fraction=float(traits.pronation_fraction),
            pronation_offset=float(traits.pronation_offset_deg),
            pronation_limits=(float(lo), float(hi)),
        )

    def __call__(self, tip_th: FloatArray) -> tuple[float, float]:
        """(el_x, el_y) with the fingertip at ``tip_th`` (3,), m, thorax frame: the swivel
        (``_style_swivel``), the elbow on its circle (``ik.elbow_position``), the flexion and
        palm-down pronation (``ik.humerus_and_flexion``, ``ik.palm_down_pronation``) and
        the subject's pronation (``_joint_angles``)."""
        tx, ty, tz = (float(v) for v in tip_th)
        sx, sy, sz = self.shoulder
        rx, ry, rz = self.rest
        gx, gy, gz = self.gradient
        vx, vy, vz = tx - sx, ty - sy, tz - sz
        norm = math.sqrt(vx * vx + vy * vy + vz * vz)
        swivel = (
            self.rest_swivel
            + ((tx - rx) * gx + (ty - ry) * gy + (tz - rz) * gz)
            + self.distance_gain * (norm - self.rest_reach)
        )
        # the elbow on its circle about the shoulder-fingertip axis
        l1, l2 = self.upper_arm, self.forearm_hand
        d = min(max(norm, abs(l1 - l2) + 1e-6), 0.999 * (l1 + l2))
        ax, ay, az = vx / norm, vy / norm, vz / norm
        cos_a = (l1 * l1 + d * d - l2 * l2) / (2.0 * l1 * d)
        sin_a = math.sqrt(min(max(1.0 - cos_a * cos_a, 0.0), 1.0))
        ex, ey, ez = ay * ax, -1.0 + ay * ay, ay * az  # gravity off the axis
        n = math.sqrt(ex * ex + ey * ey + ez * ez)
        ex, ey, ez = ex / n, ey / n, ez / n
        fx, fy, fz = ey * az - ez * ay, ez * ax - ex * az, ex * ay - ey * ax
        phi = math.radians(swivel)
        c, s = math.cos(phi), math.sin(phi)
        bx = sx + l1 * (cos_a * ax + sin_a * (c * ex + s * fx))
        by = sy + l1 * (cos_a * ay + sin_a * (c * ey + s * fy))
        bz = sz + l1 * (cos_a * az + sin_a * (c * ez + s * fz))
        # the humerus (its -Y to the elbow) and the flexion
        ux, uy, uz = bx - sx, by - sy, bz - sz
        n = math.sqrt(ux * ux + uy * uy + uz * uz)
        ux, uy, uz = ux / n, uy / n, uz / n
        wx, wy, wz = tx - bx, ty - by, tz - bz
        n = math.sqrt(wx * wx + wy * wy + wz * wz)
        wx, wy, wz = wx / n, wy / n, wz / n
        uw = ux * wx + uy * wy + uz * wz
        flexion = math.degrees(math.acos(min(max(uw, -1.0), 1.0)))
        px, py, pz = wx - uw * ux, wy - uw * uy, wz - uw * uz
        n = math.sqrt(px * px + py * py + pz * pz)
        px, py, pz = px / n, py / n, pz / n
        qy = px * uz - pz * ux  # the humerus Z axis (its X cross -u), Y component
        # palm-down pronation: the palm normal closest to thorax -Y
        fl = math.radians(flexion)
        palm = math.degrees(math.atan2(py * math.cos(fl) - uy * math.sin(fl), qy))
        el_x = self.pronation_fraction * palm + self.pronation_offset
        lo, hi = self.pronation_limits
        margin = 5.0
        el_x = (
            el_x
            - margin * _softplus((el_x - hi) / margin)
            + margin * _softplus((lo - el_x) / margin)
        )
        return el_x, flexion
