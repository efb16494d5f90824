"""synergy-elbow: synergy-based prosthetic elbow control, from recordings to statistics."""

import os

__version__ = "0.1.0"

# MuJoCo picks its GL backend when it is first imported, whichever module imports it first:
# headless EGL (the animation's offscreen rendering) unless the user chose one.
os.environ.setdefault("MUJOCO_GL", "egl")
