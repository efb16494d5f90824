"""The angle columns of SPEC §2 and the events sidecar's columns, named once for every
layer (no numpy, no torch).

Degrees, in the recordings, the tables, the models' inputs and outputs and the live
protocol alike. ``sh_*`` the shoulder (humerus relative to the thorax), ``el_x`` elbow
pronation-supination and ``el_y`` flexion-extension, ``hd_*`` the head; the rotation order
of each is in ``synergy_elbow.kinematics``.
"""

SHOULDER = ("sh_x", "sh_y", "sh_z")
ELBOW = ("el_x", "el_y")
HEAD = ("hd_x", "hd_y", "hd_z")
ARM_ANGLES = SHOULDER + ELBOW
ANGLE_COLUMNS = SHOULDER + ELBOW + HEAD
EVENT_COLUMNS = ("cue_on_s", "cue_off_s", "target", "repetition")
"""A recording's events sidecar (``<session>.events.csv``): one row per cue (docs/importing.md)."""
