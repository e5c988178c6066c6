"""Wind sensor: the measured wind speed and direction a DP system feeds forward.

A DP vessel carries anemometers; its control system turns their reading into
the wind load through its wind model and feeds that forward (Fossen 2021,
Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed., wind
feed-forward; Sorensen 2011, A survey of dynamic positioning control systems,
Annual Reviews in Control 35). The reading at each controller sample is the true
wind at 10 m (mean plus gust, :mod:`shipdp.environment.wind`) with white
noise on its speed and direction::

    s_m = max(V + s_V n_1, 0),   beta_m = beta_w + s_beta n_2,   n ~ N(0, I)

then low-pass filtered as a vector (so that directions near +-pi average
correctly): ``w <- a w + (1 - a) s_m [cos beta_m, sin beta_m]`` with
``a = exp(-dt / T)`` (``T = 0``: no filter; the first reading starts the
filter). The reading is ``|w|`` and the direction of ``w``, where the wind
comes from (earth frame, rad), as the environment's ``beta_w``.

The noise is handed in by the caller (standard normals from one seeded
generator per vessel), so the sensor is a pure function of its state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .. import _accel

__all__ = ["WindReading", "WindSensor", "WindSensorParams"]


class WindReading(NamedTuple):
    """Measured wind: ``speed`` (N,) m/s at 10 m and ``direction`` (N,) rad, where it comes from (earth frame)."""

    speed: np.ndarray
    direction: np.ndarray


@dataclass(frozen=True)
class WindSensorParams:
    """Wind sensor parameters.

    Parameters
    ----------
    speed_noise_std : float
        Standard deviation of the speed noise (m/s).
    direction_noise_std : float
        Standard deviation of the direction noise (rad).
    time_constant : float
        Time constant ``T`` of the low-pass filter (s); 0: none.
    """

    speed_noise_std: float = 0.0
    direction_noise_std: float = 0.0
    time_constant: float = 0.0

    def __post_init__(self) -> None:
        for name in ("speed_noise_std", "direction_noise_std", "time_constant"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: must be >= 0, got {v!r}")



if _accel.HAVE_NUMBA:
    import numba

    @numba.njit(cache=True, error_model="numpy")
    def _wind_reading(speed, direction, noise, state, filtered, speed_std, direction_std, a):  # pragma: no cover
        """:meth:`WindSensor.step` for N vessels: the filtered vector (N, 2), the speed (N,) and direction (N,);
        ``state`` is read only when ``filtered``. One kernel for the loop and the compiled periods
        (:mod:`shipdp.sim.fused`), so both give the same bytes."""
        n = noise.shape[0]
        w = np.empty((n, 2))
        sp = np.empty(n)
        dr = np.empty(n)
        for i in range(n):
            s = speed[i] + speed_std * noise[i, 0]
            s = s if s > 0.0 or s != s else 0.0  # np.maximum(., 0): NaN passes
            b = direction[i] + direction_std * noise[i, 1]
            w0, w1 = s * np.cos(b), s * np.sin(b)
            if filtered:
                w0 = a * state[i, 0] + (1.0 - a) * w0
                w1 = a * state[i, 1] + (1.0 - a) * w1
            w[i, 0], w[i, 1] = w0, w1
            sp[i] = np.hypot(w0, w1)
            dr[i] = np.arctan2(w1, w0)
        return w, sp, dr


class WindSensor:
    """The wind sensor of the module docstring: ``step(state, dt, speed, direction, noise) -> (reading, state)``,
    the state the filtered wind vector (N, 2) m/s (None before the first reading)."""

    def __init__(self, params: WindSensorParams):
        self.params = params

    def init(self) -> np.ndarray | None:
        return None

    def step(self, state: np.ndarray | None, dt: float, speed: np.ndarray, direction: np.ndarray,
             noise: np.ndarray) -> tuple[WindReading, np.ndarray]:
        """The reading at a sample from the true wind ``speed`` (N,) m/s and ``direction`` (N,) rad, with
        standard normals ``noise`` (N, 2); ``dt`` (s) since the last reading."""
        p = self.params
        filtered = state is not None and p.time_constant > 0
        a = math.exp(-dt / p.time_constant) if filtered else 0.0
        if _accel.enabled():
            w, sp, dr = _wind_reading(np.ascontiguousarray(speed, dtype=float),
                                      np.ascontiguousarray(direction, dtype=float),
                                      np.ascontiguousarray(noise, dtype=float),
                                      state if filtered else np.zeros((0, 2)), filtered, float(p.speed_noise_std),
                                      float(p.direction_noise_std), a)
            return WindReading(sp, dr), w
        s = np.maximum(speed + p.speed_noise_std * noise[:, 0], 0.0)
        b = direction + p.direction_noise_std * noise[:, 1]
        w = np.empty((s.shape[0], 2))  # the vector's two columns (np.stack costs more than the arithmetic)
        w[:, 0], w[:, 1] = s * np.cos(b), s * np.sin(b)
        if state is not None and filtered:
            w = a * state + (1.0 - a) * w
        return WindReading(np.hypot(w[:, 0], w[:, 1]), np.arctan2(w[:, 1], w[:, 0])), w
