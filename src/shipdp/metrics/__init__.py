"""Performance metrics, computed by streaming over the samples of a run.

The simulator feeds :class:`MetricsAccumulator` as it goes, so a Monte Carlo
sweep gets its metrics without storing time series;
:func:`metrics_from_result` recomputes them from a recorded result and must
agree.

Definitions (per vessel and axis, SI inside):

* ``rms_error``, ``max_abs_error``: of ``e_k = eta_k - eta_ref_k`` (heading
  wrapped) over every sample ``k = 0..K``;
* ``final_error``: ``|eta_K - setpoint|`` at the last sample;
* ``control_energy``: ``sum_k |tau_k| dt`` over the K applied samples
  (N s, N s, N m s), ``tau`` the delivered force;
* ``control_total_variation``: ``sum_k |tau_k - tau_{k-1}|`` over the applied
  samples (N, N, N m);
* ``saturated_fraction``: share of applied samples whose command is at or
  beyond the actuator limit, ``|tau_cmd| >= limit (1 - 1e-9)``.

In JSON (``metrics.json``) every metric is keyed by the one axis vocabulary
``x``, ``y``, ``psi`` (:data:`AXIS_KEYS`, as the ``axis`` coordinate of the
NetCDF files); the units of each key are :data:`METRIC_UNITS`, which the
document states beside the values: the heading errors are in degrees (read
by people, compared with the paper's bounds in degrees), every force metric
SI (its ``psi`` component is the yaw moment's, N m based).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .. import _accel
from ..model.vessel import tracking_error

__all__ = ["Metrics", "MetricsAccumulator", "metrics_from_result", "METRIC_NAMES", "AXIS_KEYS", "METRIC_UNITS",
           "tracking_error"]

METRIC_NAMES = ("rms_error", "max_abs_error", "final_error", "control_energy",
                "control_total_variation", "saturated_fraction")
#: JSON keys of every metric, in axis order: north / surge, east / sway, heading / yaw.
AXIS_KEYS = ("x", "y", "psi")
_ANGLE_METRICS = ("rms_error", "max_abs_error", "final_error")
#: Units of each metric's keys in ``metrics.json`` (UDUNITS spelling; heading errors in degrees).
METRIC_UNITS: dict[str, dict[str, str]] = {
    **{name: dict(zip(AXIS_KEYS, ("m", "m", "deg"))) for name in _ANGLE_METRICS},
    "control_energy": dict(zip(AXIS_KEYS, ("N s", "N s", "N m s"))),
    "control_total_variation": dict(zip(AXIS_KEYS, ("N", "N", "N m"))),
    "saturated_fraction": dict(zip(AXIS_KEYS, ("1", "1", "1"))),
}


@dataclass(frozen=True, eq=False)
class Metrics:
    """Metrics of ``N`` vessels; each field has shape (N, 3), SI units."""

    rms_error: np.ndarray
    max_abs_error: np.ndarray
    final_error: np.ndarray
    control_energy: np.ndarray
    control_total_variation: np.ndarray
    saturated_fraction: np.ndarray

    def to_dict(self, vessel: int = 0) -> dict:
        """JSON-ready nested dict for one vessel: ``{metric: {x, y, psi}}`` in :data:`METRIC_UNITS`."""
        out = {}
        for name in METRIC_NAMES:
            v = np.array(getattr(self, name)[vessel], dtype=float)
            if name in _ANGLE_METRICS:
                v[2] = np.degrees(v[2])
            out[name] = {k: (None if not np.isfinite(x) else float(x)) for k, x in zip(AXIS_KEYS, v)}
        return out

    def masked(self, diverged: np.ndarray) -> "Metrics":
        """A copy with NaN for every metric of the vessels flagged in ``diverged`` (N,)."""
        if not np.any(diverged):
            return self
        return Metrics(**{f.name: np.where(diverged[:, None], np.nan, getattr(self, f.name)) for f in fields(self)})

    def take(self, index) -> "Metrics":
        return Metrics(**{f.name: getattr(self, f.name)[index] for f in fields(self)})

    @staticmethod
    def concatenate(items: list["Metrics"]) -> "Metrics":
        return Metrics(**{f.name: np.concatenate([getattr(m, f.name) for m in items]) for f in fields(Metrics)})


if _accel.HAVE_NUMBA:
    import numba

    from .._accel import _wrap

    @numba.njit(cache=True, fastmath=False, error_model="numpy")
    def _reduce_track_block(eta, ref, sumsq, maxabs):  # pragma: no cover - compiled
        # MetricsAccumulator._reduce_track of the block eta, ref (K, N, 3) in one pass, the same operations:
        # the block's sum of e^2 and largest |e| over its samples in turn, then into the running ones (a NaN
        # anywhere gives NaN, as numpy.max and numpy.maximum do); sample-major, the arrays read in memory order
        n = eta.shape[1]
        s, m = np.empty((n, 3)), np.empty((n, 3))
        for k in range(eta.shape[0]):
            for i in range(n):
                for a in range(3):
                    e = eta[k, i, a] - ref[k, i, a]
                    if a == 2:
                        e = _wrap(e)
                    v = abs(e)
                    if k == 0:
                        s[i, a], m[i, a] = e * e, v
                    else:
                        s[i, a] += e * e
                        if (v > m[i, a] or np.isnan(v)) and not np.isnan(m[i, a]):
                            m[i, a] = v
        for i in range(n):
            for a in range(3):
                sumsq[i, a] += s[i, a]
                if (m[i, a] > maxabs[i, a] or np.isnan(m[i, a])) and not np.isnan(maxabs[i, a]):
                    maxabs[i, a] = m[i, a]

    @numba.njit(cache=True, fastmath=False, error_model="numpy")
    def _reduce_force_block(tau, cmd, prev, has_prev, limit, dt, energy, tv, nsat):  # pragma: no cover - compiled
        # MetricsAccumulator._reduce_force of the block tau, cmd (K, N, 3) in one pass, the same operations:
        # the block's sums over its samples in turn (numpy's order along the first axis), then into the
        # running ones; sample-major, the arrays read in memory order
        n = tau.shape[1]
        se, sd = np.empty((n, 3)), np.zeros((n, 3))
        count = np.zeros((n, 3), np.int64)
        for k in range(tau.shape[0]):
            for i in range(n):
                for a in range(3):
                    t = tau[k, i, a]
                    if k == 0:
                        se[i, a] = abs(t)
                    else:
                        se[i, a] += abs(t)
                        d = abs(t - tau[k - 1, i, a])
                        sd[i, a] = d if k == 1 else sd[i, a] + d
                    if abs(cmd[k, i, a]) >= limit[i, a]:
                        count[i, a] += 1
        for i in range(n):
            for a in range(3):
                energy[i, a] += se[i, a] * dt
                if has_prev:
                    tv[i, a] += abs(tau[0, i, a] - prev[i, a])
                tv[i, a] += sd[i, a]
                nsat[i, a] += count[i, a]


class MetricsAccumulator:
    """Streaming accumulator of :class:`Metrics` for a batch of ``N`` vessels.

    Call :meth:`track` at every sample ``k = 0..K``, :meth:`force` at every
    applied sample ``k = 0..K-1``, then :meth:`result`. The samples are
    buffered and reduced ``block`` at a time: for a few vessels one NumPy call
    per sample costs more than the arithmetic. With numba a block is one
    compiled pass with the same sums in the same order (the same bytes;
    ``SHIPDP_NUMBA=0`` runs the NumPy code).
    """

    def __init__(self, n: int, limit: np.ndarray, dt: float, block: int | None = None):
        self._limit = np.broadcast_to(limit, (n, 3)) * (1.0 - 1e-9)
        self._dt = dt
        self._block = int(block) if block is not None else max(1, min(256, 2**16 // max(n, 1)))
        self._eta, self._ref = np.empty((2, self._block, n, 3))  # tracked samples not yet reduced
        self._tau, self._cmd = np.empty((2, self._block, n, 3))  # applied samples not yet reduced
        self._nt = self._nf = 0
        self._sumsq = np.zeros((n, 3))
        self._maxabs = np.zeros((n, 3))
        self._ntrack = 0
        self._energy = np.zeros((n, 3))
        self._tv = np.zeros((n, 3))
        self._nsat = np.zeros((n, 3))
        self._nforce = 0
        self._prev: np.ndarray | None = None
        self._last_eta: np.ndarray | None = None

    def track(self, eta: np.ndarray, eta_ref: np.ndarray) -> None:
        self._eta[self._nt], self._ref[self._nt] = eta, eta_ref
        self._nt += 1
        if self._nt == self._block:
            self._reduce_track()

    def force(self, tau: np.ndarray, tau_cmd: np.ndarray) -> None:
        self._tau[self._nf], self._cmd[self._nf] = tau, tau_cmd
        self._nf += 1
        if self._nf == self._block:
            self._reduce_force()

    def track_many(self, eta: np.ndarray, eta_ref: np.ndarray) -> None:
        """:meth:`track` of the samples ``eta[j]``, ``eta_ref[j]`` (K, N, 3) in turn, the same blocks reduced."""
        self._many(eta, eta_ref, self._eta, self._ref, True)

    def force_many(self, tau: np.ndarray, tau_cmd: np.ndarray) -> None:
        """:meth:`force` of the samples ``tau[j]``, ``tau_cmd[j]`` (K, N, 3) in turn."""
        self._many(tau, tau_cmd, self._tau, self._cmd, False)

    def _many(self, a: np.ndarray, b: np.ndarray, buf_a: np.ndarray, buf_b: np.ndarray, track: bool) -> None:
        i = 0
        while i < a.shape[0]:
            at = self._nt if track else self._nf
            m = min(a.shape[0] - i, self._block - at)
            buf_a[at:at + m], buf_b[at:at + m] = a[i:i + m], b[i:i + m]
            i += m
            if track:
                self._nt += m
                if self._nt == self._block:
                    self._reduce_track()
            else:
                self._nf += m
                if self._nf == self._block:
                    self._reduce_force()

    def _reduce_track(self) -> None:
        if self._nt == 0:
            return
        if _accel.enabled():  # one compiled pass
            _reduce_track_block(self._eta[: self._nt], self._ref[: self._nt], self._sumsq, self._maxabs)
        else:
            e = tracking_error(self._eta[: self._nt], self._ref[: self._nt])
            self._sumsq += (e * e).sum(axis=0)
            np.maximum(self._maxabs, np.abs(e).max(axis=0), out=self._maxabs)
        self._last_eta = self._eta[self._nt - 1].copy()
        self._ntrack += self._nt
        self._nt = 0

    def _reduce_force(self) -> None:
        if self._nf == 0:
            return
        tau = self._tau[: self._nf]
        if _accel.enabled():  # one compiled pass
            _reduce_force_block(tau, self._cmd[: self._nf], self._prev if self._prev is not None else tau[0],
                                self._prev is not None, self._limit, self._dt, self._energy, self._tv, self._nsat)
        else:
            self._energy += np.abs(tau).sum(axis=0) * self._dt
            if self._prev is not None:
                self._tv += np.abs(tau[0] - self._prev)
            self._tv += np.abs(np.diff(tau, axis=0)).sum(axis=0)
            self._nsat += (np.abs(self._cmd[: self._nf]) >= self._limit).sum(axis=0)
        self._prev = tau[-1].copy()
        self._nforce += self._nf
        self._nf = 0

    def result(self, setpoint: np.ndarray) -> Metrics:
        """The metrics of what was tracked; NaN throughout when nothing was (a run that diverged at
        its first sample, such as one that starts beyond the divergence bounds)."""
        self._reduce_track()
        self._reduce_force()
        if self._last_eta is None:
            nan = np.full(np.shape(setpoint), np.nan)
            return Metrics(**{name: nan.copy() for name in METRIC_NAMES})
        final = np.abs(tracking_error(self._last_eta, setpoint))
        return Metrics(
            rms_error=np.sqrt(self._sumsq / max(self._ntrack, 1)),
            max_abs_error=self._maxabs.copy(),
            final_error=final,
            control_energy=self._energy.copy(),
            control_total_variation=self._tv.copy(),
            saturated_fraction=self._nsat / max(self._nforce, 1),
        )


def metrics_from_result(result) -> Metrics:
    """Recompute :class:`Metrics` from a recorded :class:`~shipdp.sim.SimulationResult`.

    Requires a result recorded at every controller sample.
    """
    n = result.eta.shape[0]
    acc = MetricsAccumulator(n, result.limit, result.controller_period)
    kmax = result.t.shape[0] - 1
    for k in range(kmax + 1):
        acc.track(result.eta[:, k], result.eta_ref[:, k])
    for k in range(kmax):
        acc.force(result.tau[:, k], result.tau_cmd[:, k])
    return acc.result(result.setpoint)
