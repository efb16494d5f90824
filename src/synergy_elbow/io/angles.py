"""Segment rotations of a mocap skeleton -> SPEC §2 joint angles, through ``kinematics``.

The mapping (written out in ``docs/importing.md``):

* ``M`` maps BVH world axes (Axis Neuron: Y up, facing +Z, right = -X) onto the thorax
  frame of ``kinematics`` (X anterior, Y superior, Z right): ``X_th = +Z_bvh``,
  ``Y_th = +Y_bvh``, ``Z_th = -X_bvh``.
* In the BVH T-pose every local rotation is zero: the trunk is upright and facing forward
  (thorax = identity), the right arm is horizontal and lateral with the palm down, the elbow
  straight, the head looking ahead. In ``kinematics`` terms that is 90 deg of abduction from
  the zero posture and nothing else: ``C = shoulder_matrix(0, 0, 90)``.
* Anatomical frames are fixed to the segments as they are in the T-pose:
  thorax ``A_t = G_trunk M^T``, humerus ``A_h = G_arm M^T C``, forearm
  ``A_f = G_fore M^T C``, hand ``G_hand M^T C``, head ``A_hd = G_head M^T``. Hence

  ``R_hum  = M (G_trunk^T G_arm) M^T C``  -> ``shoulder_angles``
  ``R_el   = C^T M (G_arm^T G_fore) M^T C`` -> ``elbow_angles``
  ``R_head = M (G_trunk^T G_head) M^T``    -> ``head_angles``

Sources only need ``parent_of(name)`` and ``local_rotation(name)`` (a per-frame scipy
``Rotation``): the BVH reader and the Axis Neuron CSV reader both provide them.
"""

from typing import Protocol

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

from synergy_elbow.angles import ELBOW, HEAD, SHOULDER
from synergy_elbow.io.skeleton import JointNames
from synergy_elbow.kinematics import (
    FloatArray,
    elbow_angles,
    head_angles,
    shoulder_angles,
    shoulder_matrix,
)

BVH_TO_THORAX = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
"""``M``: thorax-frame coordinates of a BVH-frame vector (``v_th = M @ v_bvh``)."""

T_POSE = shoulder_matrix(0.0, 0.0, 90.0)
"""``C``: humerus (and forearm, hand) orientation of the BVH T-pose in ``kinematics`` terms."""

_M = Rotation.from_matrix(BVH_TO_THORAX)
_C = Rotation.from_matrix(T_POSE)


class RotationSource(Protocol):
    """What the angle computation needs from a skeleton recording."""

    def parent_of(self, name: str) -> str | None: ...

    def local_rotation(self, name: str) -> Rotation: ...


def _ancestors(source: RotationSource, name: str) -> list[str]:
    chain = [name]
    while (parent := source.parent_of(chain[-1])) is not None:
        chain.append(parent)
    return chain


def _down(source: RotationSource, ancestor: str, joint: str, n: int) -> Rotation:
    """Product of local rotations from ``ancestor`` (exclusive) down to ``joint``."""
    path = _ancestors(source, joint)
    out = Rotation.identity(n)
    for name in reversed(path[: path.index(ancestor)]):
        out = out * source.local_rotation(name)
    return out


def chain(source: RotationSource, reference: str, joint: str) -> list[str]:
    """Joints whose local rotations make ``G_reference^T G_joint`` (below the common
    ancestor of the two)."""
    up = _ancestors(source, reference)
    down = _ancestors(source, joint)
    common = next((a for a in down if a in up), None)
    if common is None:
        return up + down
    return up[: up.index(common)] + down[: down.index(common)]


def relative_rotation(source: RotationSource, reference: str, joint: str, n: int) -> Rotation:
    """``G_reference^T G_joint`` per frame, through their lowest common ancestor only (so a
    source without the root, like an arm-only CSV, still works)."""
    up = _ancestors(source, reference)
    common = next(a for a in _ancestors(source, joint) if a in up)
    return _down(source, common, reference, n).inv() * _down(source, common, joint, n)


def segment_rotations(source: RotationSource, names: JointNames, n: int) -> dict[str, Rotation]:
    """Anatomical joint rotations (``kinematics`` frames): shoulder, elbow and maybe head."""
    shoulder = relative_rotation(source, names.trunk, names.upper_arm, n)
    elbow = relative_rotation(source, names.upper_arm, names.forearm, n)
    out = {
        "shoulder": _M * shoulder * _M.inv() * _C,
        "elbow": _C.inv() * _M * elbow * _M.inv() * _C,
    }
    if names.head is not None:
        head = relative_rotation(source, names.trunk, names.head, n)
        out["head"] = _M * head * _M.inv()
    return out


def decompose(rotations: dict[str, Rotation]) -> pd.DataFrame:
    """SPEC §2 angle columns (deg) of the anatomical rotations, via ``kinematics``."""
    out: dict[str, FloatArray] = {}
    sh = shoulder_angles(rotations["shoulder"].as_matrix())
    out |= {c: sh[:, i] for i, c in enumerate(SHOULDER)}
    el = elbow_angles(rotations["elbow"].as_matrix())
    out |= {c: el[:, i] for i, c in enumerate(ELBOW)}
    if "head" in rotations:
        hd = head_angles(rotations["head"].as_matrix())
        out |= {c: hd[:, i] for i, c in enumerate(HEAD)}
    return pd.DataFrame(out)


def bvh_relative_rotations(
    r_hum: FloatArray, r_el: FloatArray, r_head: FloatArray | None = None
) -> dict[str, Rotation]:
    """The inverse mapping: BVH-frame relative rotations ``G_trunk^T G_arm``,
    ``G_arm^T G_fore`` (and ``G_trunk^T G_head``) of anatomical rotation matrices."""
    hum, el = Rotation.from_matrix(r_hum), Rotation.from_matrix(r_el)
    out = {
        "shoulder": _M.inv() * hum * _C.inv() * _M,
        "elbow": _M.inv() * _C * el * _C.inv() * _M,
    }
    if r_head is not None:
        out["head"] = _M.inv() * Rotation.from_matrix(r_head) * _M
    return out


def thorax_points(
    trunk_rotation: Rotation, trunk_position: FloatArray, points: FloatArray
) -> FloatArray:
    """World (BVH) points (frames, 3) in the thorax frame of the trunk joint, same unit."""
    local = trunk_rotation.inv().apply(np.asarray(points) - np.asarray(trunk_position))
    return local @ BVH_TO_THORAX.T
