"""IMU-like sensor errors: white noise and a slow, smooth random-walk drift."""

import numpy as np
from scipy.interpolate import CubicSpline

from synergy_elbow.kinematics import FloatArray


def drift(
    time_s: FloatArray,
    n_channels: int,
    *,
    deg_per_sqrt_min: float,
    knot_s: float,
    rng: np.random.Generator,
) -> FloatArray:
    """Random walk sampled every ``knot_s`` and splined (N, n_channels), deg; 0 at t = 0.

    Zero at the start because the suit is calibrated at the beginning of a recording.
    """
    n_knots = int(np.ceil(time_s[-1] / knot_s)) + 2
    knots = np.arange(n_knots) * knot_s
    step = deg_per_sqrt_min * np.sqrt(knot_s / 60.0)
    walk = np.cumsum(step * rng.standard_normal((n_knots, n_channels)), axis=0)
    walk -= walk[0]
    return CubicSpline(knots, walk, axis=0)(time_s)


def sensor_errors(
    time_s: FloatArray,
    n_channels: int,
    *,
    white_deg: float,
    deg_per_sqrt_min: float,
    knot_s: float,
    rng: np.random.Generator,
    parts: bool = False,
) -> FloatArray | tuple[FloatArray, FloatArray]:
    """White noise of SD ``white_deg`` plus drift, shape (N, n_channels), deg; with
    ``parts`` the two separately, ``(white, drift)``."""
    white = white_deg * rng.standard_normal((len(time_s), n_channels))
    slow = drift(time_s, n_channels, deg_per_sqrt_min=deg_per_sqrt_min, knot_s=knot_s, rng=rng)
    return (white, slow) if parts else white + slow
