"""Joint-angle conventions and forward kinematics of the 7-DOF right arm.

Every part of the pipeline (synthetic cohort, importers, simulated arm) goes through this
module, so a recorded ``sh_y`` means the same thing wherever it came from. The conventions
are written out in ``docs/conventions.md``; in short:

* Thorax frame (ISB): X anterior, Y superior, Z to the right. Metres.
* Zero posture: arm hanging along -Y, elbow extended, forearm in neutral (thumb forward,
  palm facing medially), wrist straight.
* Shoulder, humerus relative to thorax, intrinsic Z-X-Y Cardan sequence:
  ``R_hum = Rz(sh_y) @ Rx(-sh_z) @ Ry(sh_x)`` with ``sh_y`` flexion (+ forward),
  ``sh_z`` abduction (+ away from the body), ``sh_x`` internal rotation (+ inward).
* Elbow, forearm relative to humerus: ``R_el = Rz(el_y) @ Ry(el_x)`` with ``el_y``
  flexion (0 = straight) and ``el_x`` pronation (+ palm turning down when the forearm
  points forward, 0 = neutral).
* Wrist, hand relative to forearm: ``R_wr = Rz(wr_dev) @ Rx(wr_flex)``: with the forearm in
  neutral the flexion axis is anterior (X), the radial/ulnar deviation axis lateral (Z).
* Head relative to thorax: ``R_head = Ry(hd_y) @ Rz(hd_x) @ Rx(hd_z)`` with ``hd_y`` yaw
  (+ to the left), ``hd_x`` pitch (+ looking up), ``hd_z`` roll (+ ear to the right
  shoulder).

Angles are in degrees at the interfaces and radians inside.
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ArmSegments:
    """Segment lengths of one right arm, metres.

    ``shoulder`` is the glenohumeral centre in the thorax frame.
    """

    upper_arm_m: float
    forearm_m: float
    hand_m: float
    shoulder: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def reach_m(self) -> float:
        """Shoulder-to-fingertip length with the arm straight."""
        return self.upper_arm_m + self.forearm_m + self.hand_m


_AXES = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}


def _rot(axis: str, angle_rad: ArrayLike) -> FloatArray:
    """Right-handed rotation matrices about one axis; shape (..., 3, 3)."""
    angle = np.asarray(angle_rad, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    i, j = _AXES[axis]
    out = np.zeros((*angle.shape, 3, 3))
    out[..., "xyz".index(axis), "xyz".index(axis)] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    return out


def shoulder_matrix(sh_x: ArrayLike, sh_y: ArrayLike, sh_z: ArrayLike) -> FloatArray:
    """Humerus-to-thorax rotation from shoulder angles in degrees; shape (..., 3, 3)."""
    x, y, z = (np.deg2rad(np.asarray(a, dtype=float)) for a in (sh_x, sh_y, sh_z))
    return _rot("z", y) @ _rot("x", -z) @ _rot("y", x)


def shoulder_angles(r_hum: ArrayLike) -> FloatArray:
    """Inverse of :func:`shoulder_matrix`: columns sh_x, sh_y, sh_z in degrees."""
    zxy = Rotation.from_matrix(np.reshape(r_hum, (-1, 3, 3))).as_euler("ZXY", degrees=True)
    return np.column_stack([zxy[:, 2], zxy[:, 0], -zxy[:, 1]])


def elbow_matrix(el_x: ArrayLike, el_y: ArrayLike) -> FloatArray:
    """Forearm-to-humerus rotation from elbow angles in degrees; shape (..., 3, 3)."""
    x, y = (np.deg2rad(np.asarray(a, dtype=float)) for a in (el_x, el_y))
    return _rot("z", y) @ _rot("y", x)


def elbow_angles(r_rel: ArrayLike) -> FloatArray:
    """Inverse of :func:`elbow_matrix`: columns el_x, el_y in degrees.

    A real forearm rotation relative to the humerus has a small third component (carrying
    angle, sensor misalignment); the Z-Y-X decomposition keeps flexion and pronation and
    drops it.
    """
    zyx = Rotation.from_matrix(np.reshape(r_rel, (-1, 3, 3))).as_euler("ZYX", degrees=True)
    return np.column_stack([zyx[:, 1], zyx[:, 0]])


def wrist_matrix(wr_dev: ArrayLike, wr_flex: ArrayLike) -> FloatArray:
    """Hand-to-forearm rotation from wrist deviation (+ radial) and flexion (+ towards the
    palm) in degrees: ``Rz(wr_dev) @ Rx(wr_flex)``."""
    d, f = (np.deg2rad(np.asarray(a, dtype=float)) for a in (wr_dev, wr_flex))
    return _rot("z", d) @ _rot("x", f)


def head_matrix(hd_x: ArrayLike, hd_y: ArrayLike, hd_z: ArrayLike) -> FloatArray:
    """Head-to-thorax rotation from pitch, yaw and roll in degrees."""
    x, y, z = (np.deg2rad(np.asarray(a, dtype=float)) for a in (hd_x, hd_y, hd_z))
    return _rot("y", y) @ _rot("z", x) @ _rot("x", z)


def head_angles(r_head: ArrayLike) -> FloatArray:
    """Inverse of :func:`head_matrix`: columns hd_x, hd_y, hd_z in degrees."""
    yzx = Rotation.from_matrix(np.reshape(r_head, (-1, 3, 3))).as_euler("YZX", degrees=True)
    return np.column_stack([yzx[:, 1], yzx[:, 0], yzx[:, 2]])


_DOWN = np.array([0.0, -1.0, 0.0])


def arm_points(angles_deg: dict[str, ArrayLike], segments: ArmSegments) -> dict[str, FloatArray]:
    """Forward kinematics: shoulder, elbow, wrist and fingertip positions (..., 3), metres.

    ``angles_deg`` holds ``sh_x, sh_y, sh_z, el_x, el_y`` and optionally ``wr_dev`` and
    ``wr_flex`` (default 0, a straight wrist).
    """
    r_hum = shoulder_matrix(angles_deg["sh_x"], angles_deg["sh_y"], angles_deg["sh_z"])
    r_fore = r_hum @ elbow_matrix(angles_deg["el_x"], angles_deg["el_y"])
    zeros = np.zeros(np.shape(angles_deg["el_x"]))
    r_hand = r_fore @ wrist_matrix(
        angles_deg.get("wr_dev", zeros), angles_deg.get("wr_flex", zeros)
    )
    shoulder = np.broadcast_to(np.asarray(segments.shoulder, float), r_hum.shape[:-1])
    elbow = shoulder + r_hum @ _DOWN * segments.upper_arm_m
    wrist = elbow + r_fore @ _DOWN * segments.forearm_m
    fingertip = wrist + r_hand @ _DOWN * segments.hand_m
    return {"shoulder": shoulder, "elbow": elbow, "wrist": wrist, "fingertip": fingertip}


def fingertip(angles_deg: dict[str, ArrayLike], segments: ArmSegments) -> FloatArray:
    """Fingertip position (..., 3) in the thorax frame, metres."""
    return arm_points(angles_deg, segments)["fingertip"]
