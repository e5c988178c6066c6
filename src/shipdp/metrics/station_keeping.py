"""Station-keeping metrics: how well the vessel holds its set-point in a sea.

Per vessel, over every controller sample ``k = 0..K`` (SI inside; degrees for
headings in JSON, as :data:`STATION_KEEPING_UNITS` states):

* ``radial_p50``, ``radial_p95``, ``radial_max`` (m): percentiles (linear
  interpolation, :func:`numpy.percentile`) and maximum of the radial error
  ``sqrt((x - x_s)^2 + (y - y_s)^2)`` of the *low-frequency* pose (the plant
  state, without the wave-frequency motion) about the set-point ``eta_s``;
* ``heading_std_deg``: standard deviation of the low-frequency heading error
  about the set-point (wrapped);
* ``estimation_rms`` (``x``, ``y``, ``psi``): RMS of the pose the
  controller was given minus the low-frequency truth (0 when it reads the
  true state).

The radial errors are kept (float64, N x (K+1)) for the percentiles; the
other sums stream. With numba a block of samples is one compiled pass
(the same sums in the same order: the same bytes as the NumPy code).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _accel
from ..model.vessel import wrap_angle

__all__ = ["StationKeeping", "StationKeepingAccumulator", "station_keeping_arrays", "STATION_KEEPING_VARIABLES",
           "STATION_KEEPING_UNITS"]

#: Variables of a Monte Carlo sweep's ``runs.nc`` (dims, CF attributes), SI.
STATION_KEEPING_VARIABLES: dict[str, tuple[tuple[str, ...], dict[str, Any]]] = {
    "radial_p50": (("run", "controller"), {"long_name": "median radial error of the low-frequency pose", "units": "m"}),
    "radial_p95": (("run", "controller"), {"long_name": "95th percentile of the radial error", "units": "m"}),
    "radial_max": (("run", "controller"), {"long_name": "largest radial error", "units": "m"}),
    "heading_std": (("run", "controller"), {"long_name": "standard deviation of the heading error",
                                            "units": "rad"}),
    "estimation_rms": (("run", "controller", "axis"), {"long_name": "RMS of the estimate against the "
                                                       "low-frequency truth", "units": "m, m, rad",
                                                       "units_by_axis": ["m", "m", "rad"]}),
}


#: Units of the keys of :meth:`StationKeeping.to_dict` (``metrics.json``; heading in degrees).
STATION_KEEPING_UNITS: dict[str, Any] = {"radial_p50": "m", "radial_p95": "m", "radial_max": "m",
                                         "heading_std_deg": "deg",
                                         "estimation_rms": {"x": "m", "y": "m", "psi": "deg"}}


def station_keeping_arrays(sk: "StationKeeping") -> dict[str, np.ndarray]:
    """The metrics as plain arrays (N,) or (N, 3), SI, keyed as :data:`STATION_KEEPING_VARIABLES`."""
    return {k: getattr(sk, k) for k in STATION_KEEPING_VARIABLES}


@dataclass(frozen=True, eq=False)
class StationKeeping:
    """Station-keeping metrics of N vessels: (N,) arrays, ``estimation_rms`` (N, 3); SI."""

    radial_p50: np.ndarray
    radial_p95: np.ndarray
    radial_max: np.ndarray
    heading_std: np.ndarray
    estimation_rms: np.ndarray

    def to_dict(self, vessel: int = 0) -> dict:
        """JSON-ready dict for one vessel (heading in degrees; None where not finite)."""
        def num(v):
            return float(v) if np.isfinite(v) else None
        e = self.estimation_rms[vessel]
        return {"radial_p50": num(self.radial_p50[vessel]), "radial_p95": num(self.radial_p95[vessel]),
                "radial_max": num(self.radial_max[vessel]),
                "heading_std_deg": num(np.degrees(self.heading_std[vessel])),
                "estimation_rms": {"x": num(e[0]), "y": num(e[1]), "psi": num(np.degrees(e[2]))}}

    def masked(self, diverged: np.ndarray) -> "StationKeeping":
        """NaN for the diverged vessels."""
        d = np.asarray(diverged, dtype=bool)
        return StationKeeping(*(np.where(d if v.ndim == 1 else d[:, None], np.nan, v) for v in
                                (self.radial_p50, self.radial_p95, self.radial_max, self.heading_std,
                                 self.estimation_rms)))


if _accel.HAVE_NUMBA:
    import numba

    from .._accel import _wrap

    @numba.njit(cache=True, fastmath=False, error_model="numpy")
    def _track_block(eta, estimate, setpoint, radial, k0, h1, h2, e2):  # pragma: no cover - compiled
        # StationKeepingAccumulator.track of the samples eta[j], estimate[j], setpoint[j] (K, N, 3) in turn, in
        # one pass: the same operations, each vessel's sums taken sample after sample; setpoint (K, 1, 3) is
        # one row for all vessels
        shared = setpoint.shape[1] == 1
        for k in range(eta.shape[0]):  # sample-major: the arrays read in memory order
            for i in range(eta.shape[1]):
                si = 0 if shared else i
                x0, x1, x2 = eta[k, i, 0], eta[k, i, 1], eta[k, i, 2]
                radial[i, k0 + k] = np.hypot(x0 - setpoint[k, si, 0], x1 - setpoint[k, si, 1])
                h = _wrap(x2 - setpoint[k, si, 2])
                h1[i] += h
                h2[i] += h * h
                d0, d1, d2 = estimate[k, i, 0] - x0, estimate[k, i, 1] - x1, _wrap(estimate[k, i, 2] - x2)
                e2[i, 0] += d0 * d0
                e2[i, 1] += d1 * d1
                e2[i, 2] += d2 * d2


class StationKeepingAccumulator:
    """Feed :meth:`track` at every sample ``k = 0..K``, then :meth:`result`."""

    def __init__(self, n: int, kmax: int):
        self._radial = np.full((n, kmax + 1), np.nan)
        self._k = 0
        self._h1 = np.zeros(n)
        self._h2 = np.zeros(n)
        self._e2 = np.zeros((n, 3))

    def track(self, eta: np.ndarray, estimate: np.ndarray, setpoint: np.ndarray) -> None:
        """Low-frequency pose ``eta``, the pose given to the controller and the set-point, each (N, 3)."""
        if _accel.enabled():
            self.track_many(np.asarray(eta)[None], np.asarray(estimate)[None], np.asarray(setpoint)[None])
            return
        d = eta - setpoint
        self._radial[:, self._k] = np.hypot(d[:, 0], d[:, 1])
        h = wrap_angle(d[:, 2])
        self._h1 += h
        self._h2 += h * h
        e = estimate - eta
        e[:, 2] = wrap_angle(e[:, 2])
        self._e2 += e * e
        self._k += 1

    def track_many(self, eta: np.ndarray, estimate: np.ndarray, setpoint: np.ndarray) -> None:
        """:meth:`track` of the samples ``[j]`` of each (K, N, 3) in turn; the sums taken in the same order
        (``setpoint`` may have one row for all vessels, (K, 1, 3))."""
        kk = eta.shape[0]
        if _accel.enabled():  # one compiled pass
            c = np.ascontiguousarray
            sp = np.asarray(setpoint, dtype=float)
            sp = sp.reshape(kk, -1, 3) if sp.ndim == 3 else np.broadcast_to(sp, (kk, eta.shape[1], 3))
            _track_block(c(eta, dtype=float), c(estimate, dtype=float), c(sp), self._radial, self._k, self._h1,
                         self._h2, self._e2)
            self._k += kk
            return
        d = eta - setpoint
        self._radial[:, self._k:self._k + kk] = np.hypot(d[:, :, 0], d[:, :, 1]).T
        h = wrap_angle(d[:, :, 2])
        e = estimate - eta
        e[:, :, 2] = wrap_angle(e[:, :, 2])
        # add.accumulate adds one sample after the other, as the running sums of track do
        self._h1 = np.add.accumulate(np.concatenate([self._h1[None], h]), axis=0)[-1]
        self._h2 = np.add.accumulate(np.concatenate([self._h2[None], h * h]), axis=0)[-1]
        self._e2 = np.add.accumulate(np.concatenate([self._e2[None], e * e]), axis=0)[-1]
        self._k += kk

    def result(self) -> StationKeeping:
        k = max(self._k, 1)
        r = self._radial[:, : self._k] if self._k else np.zeros((self._radial.shape[0], 1))
        p50, p95 = np.percentile(r, [50, 95], axis=1)
        mean = self._h1 / k
        var = np.maximum(self._h2 / k - mean * mean, 0.0)
        return StationKeeping(p50, p95, r.max(axis=1), np.sqrt(var), np.sqrt(self._e2 / k))
