"""Thrusters in the loop: :class:`ThrusterSystem` (part of the plant) and :class:`ThrusterActuation`.

:class:`ThrusterActuation` fills the loop's actuation slot
(:mod:`shipdp.sim.actuation`). Each period it

1. allocates the controller's command ``tau_c`` (N, 3) to thrust commands and
   azimuth angles (:mod:`shipdp.actuation.allocation`), giving the allocated
   force ``tau_a = T(alpha) f_c`` and the per-period attainability flag;
2. passes each thrust command through its thruster's dead-zone, saturation
   and first-order lag (:func:`~shipdp.actuation.thrusters.thruster_response`);
3. delivers ``tau = T(alpha) f``, with ``f`` the mean thrust over the period.

The controller is told per-axis limits derived from the attainable set
(:func:`~shipdp.actuation.thrusters.attainable_limits`); a controller with a
saturation-deficit term (the paper's ``du``) can read the allocated force
through :meth:`ThrusterActuation.allocated`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np

from .. import _accel
from .actuator import ActuatorParams
from .allocation import (
    ATTAIN_TOL,
    Allocation,
    AllocationState,
    PseudoInverseAllocation,
    QPAllocation,
    unit_weights,
)
from .power import PowerLimits, limit_power, power_limits, thruster_power
from .thrusters import (
    ThrusterParams,
    attainable_limits,
    configuration_matrix,
    from_entries,
    lag_factors,
    thruster_response,
)

__all__ = ["ThrusterActuation", "ThrusterState", "ThrusterSystem"]

_TWO_PI = 2.0 * np.pi
_INV_TWO_PI = 1.0 / _TWO_PI


if _accel.HAVE_NUMBA:
    import numba

    from .allocation import _box_qp_one_c, _sqp_one, _sqp_work

    @numba.njit(cache=True)
    def _mod_two_pi(a):  # pragma: no cover - compiled
        """``a`` modulo 2 pi in [0, 2 pi] (rad), as ``np.mod`` to round-off: by ``floor``, some six times
        cheaper than the compiled float ``%``."""
        return a - _TWO_PI * np.floor(a * _INV_TWO_PI)

    @numba.njit(cache=True)
    def _fixed_qp_period(a, h, s, lo, hi, t_full, scale, q, tau, active, thrust_prev, f_state, dzp, dzm, fmin, fmax,
                         decay, frac, tol, maxit, thrust_out, force_out, att_out, end_out, tau_out,
                         act_out):  # pragma: no cover
        """One period of QP allocation and thruster response for fixed-direction thrusters, all vessels.

        The same equations as :meth:`QPAllocation.allocate` (its constant-Hessian branch) followed by
        :func:`thruster_response` and ``T f``, fused into one compiled loop over the vessels.
        """
        n, _, m = a.shape
        g = np.empty(m)
        x = np.empty(m)
        work, free = np.empty((m + 1, m)), np.empty(m, np.int64)
        for v in range(n):
            for j in range(m):
                sm = 0.0
                for i in range(3):
                    sm += a[v, i, j] * (tau[v, i] / scale[v, i])
                g[j] = -q * sm
                x[j] = min(max(thrust_prev[v, j] / s[v, j], lo[v, j]), hi[v, j])
            act = act_out[v]  # solved in place: no copy per vessel
            act[:] = active[v]
            _box_qp_one_c(h[v], g, lo[v], hi[v], act, x, maxit, work, free)
            for i in range(3):
                force_out[v, i] = 0.0
                tau_out[v, i] = 0.0
            for j in range(m):
                f = min(max(x[j] * s[v, j], fmin[v, j]), fmax[v, j])
                thrust_out[v, j] = f
                dz = f - min(max(f, -dzm[v, j]), dzp[v, j])          # dead-zone (26)-(28)
                target = min(max(dz, fmin[v, j]), fmax[v, j])
                diff = f_state[v, j] - target
                mean = min(max(target + diff * frac[v, j], fmin[v, j]), fmax[v, j])
                end_out[v, j] = min(max(target + diff * decay[v, j], fmin[v, j]), fmax[v, j])
                for i in range(3):
                    force_out[v, i] += t_full[v, i, j] * f
                    tau_out[v, i] += t_full[v, i, j] * mean
            ok = True
            for i in range(3):
                if abs(tau[v, i] - force_out[v, i]) > tol * scale[v, i]:
                    ok = False
            att_out[v] = ok

    @numba.njit(cache=True, error_model="numpy")
    def _azimuth_qp_period(px, py, fmin, fmax, weight, az, rate, forbidden, turn_weight, q, scale, tau,
                           angle_prev, thrust_prev, active, f_state, dzp, dzm, decay, frac, dt, tol, iterations,
                           maxit, thrust_out, angle_out, force_out, att_out, end_out, tau_out,
                           act_out):  # pragma: no cover
        """One period of QP allocation with azimuths and thruster response, all vessels.

        The same equations as :meth:`QPAllocation.allocate` (its sequential QP, with the bounds of
        :func:`~shipdp.actuation.allocation.turn_bounds`), then :func:`thruster_response` and
        ``T(alpha) f``, fused into one compiled loop over the vessels.
        """
        n, m = fmax.shape
        na = az.shape[0]
        k = m + na
        a, h, g, x, ang, thr, prev, trig, work, free = _sqp_work(m, k)
        lo = np.empty(k)
        hi = np.empty(k)
        s = np.empty((n, m))
        for v in range(n):
            for j in range(m):
                s[v, j] = max(fmax[v, j], -fmin[v, j])
                lo[j] = fmin[v, j] / s[v, j]
                hi[j] = fmax[v, j] / s[v, j]
            for r in range(na):  # turn_bounds
                j = az[r]
                reach = rate[v, j] * dt
                tlo, thi = -reach, reach
                for sec in range(forbidden.shape[1]):
                    fa, fb = forbidden[j, sec, 0], forbidden[j, sec, 1]
                    if np.isfinite(fa):
                        thi = min(thi, _mod_two_pi(fa - angle_prev[v, j]))
                        tlo = max(tlo, -_mod_two_pi(angle_prev[v, j] - fb))
                lo[m + r], hi[m + r] = tlo, thi
            act = act_out[v]  # solved in place: no copy per vessel
            for j in range(k):
                act[j] = active[v, j]
            _sqp_one(v, px, py, s, fmax, weight, az, turn_weight, q, scale, tau, angle_prev, thrust_prev, lo, hi,
                     act, iterations, maxit, a, h, g, x, ang, thr, prev, trig, work, free)
            f0 = f1 = f2 = t0 = t1 = t2 = 0.0
            for j in range(m):
                f = min(max(thr[j], fmin[v, j]), fmax[v, j])
                thrust_out[v, j] = f
                angle_out[v, j] = ang[j]
                c, sn = trig[2, j], trig[3, j]   # cos, sin of ang[j]
                arm = px[v, j] * sn - py[v, j] * c
                dz = f - min(max(f, -dzm[v, j]), dzp[v, j])          # dead-zone (26)-(28)
                target = min(max(dz, fmin[v, j]), fmax[v, j])
                diff = f_state[v, j] - target
                mean = min(max(target + diff * frac[v, j], fmin[v, j]), fmax[v, j])
                end_out[v, j] = min(max(target + diff * decay[v, j], fmin[v, j]), fmax[v, j])
                f0 += c * f
                f1 += sn * f
                f2 += arm * f
                t0 += c * mean
                t1 += sn * mean
                t2 += arm * mean
            force_out[v, 0], force_out[v, 1], force_out[v, 2] = f0, f1, f2
            tau_out[v, 0], tau_out[v, 1], tau_out[v, 2] = t0, t1, t2
            att_out[v] = (abs(tau[v, 0] - f0) <= tol * scale[v, 0] and abs(tau[v, 1] - f1) <= tol * scale[v, 1]
                          and abs(tau[v, 2] - f2) <= tol * scale[v, 2])


@dataclass(frozen=True, eq=False)
class ThrusterSystem:
    """The thrusters of N vessels and how their commands are allocated.

    ``limit`` (N, 3) is derived: the attainable per-axis limits (N, N, N m).

    Parameters
    ----------
    params : ThrusterParams
        Layout (batch N or 1).
    method : {"qp", "pseudo-inverse"}
    slack_weight, turn_weight : float
        QP weights (see :class:`~shipdp.actuation.allocation.QPAllocation`).
    deadzone_enabled : bool
        When False the thrusters have no dead-zone (widths set to zero).
    """

    params: ThrusterParams
    method: str = "qp"
    slack_weight: float = 1.0e8
    turn_weight: float = 1.0e-3
    deadzone_enabled: bool = True
    power: PowerLimits | None = None   # power groups (shipdp.actuation.power); None: unlimited
    limit: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.method not in ("qp", "pseudo-inverse"):
            raise ValueError(f"method: unknown allocation method {self.method!r} (known: pseudo-inverse, qp)")
        lim = attainable_limits(self.params)
        lim.flags.writeable = False
        object.__setattr__(self, "limit", lim)

    @classmethod
    def from_tables(cls, entries, allocation, power_groups=()) -> ThrusterSystem:
        """From validated ``[[thruster]]`` tables, the ``[allocation]`` section and the ``[[power_group]]``
        tables (batch of one)."""
        return cls(from_entries(entries), allocation.method, allocation.slack_weight, allocation.turn_weight,
                   power=power_limits(power_groups, entries, allocation.power_reserve, allocation.power_limitation))

    @property
    def batch_size(self) -> int:
        return self.params.batch_size

    def _with(self, params: ThrusterParams) -> ThrusterSystem:
        return ThrusterSystem(params, self.method, self.slack_weight, self.turn_weight, self.deadzone_enabled,
                              self.power)

    def broadcast(self, n: int) -> ThrusterSystem:
        return self if self.batch_size == n else self._with(self.params.broadcast(n))

    def take(self, index) -> ThrusterSystem:
        return self._with(self.params.take(index))

    def without_deadzone(self) -> ThrusterSystem:
        return replace(self, deadzone_enabled=False)

    def box(self) -> ActuatorParams:
        """The generalized-force view: the derived limits, no dead-zone (for code that reads ``plant.actuator``)."""
        z = np.zeros_like(self.limit)
        return ActuatorParams(self.limit, z, z, deadzone_enabled=False)

    def actuation(self, n: int) -> ThrusterActuation:
        """The actuation-slot object for a batch of ``n`` vessels."""
        return ThrusterActuation(self.broadcast(n))


def _put(whole: np.ndarray, rows: np.ndarray, part: np.ndarray) -> np.ndarray:
    """A copy of ``whole`` with its ``rows`` replaced by ``part``."""
    out = np.array(whole, copy=True)
    out[rows] = part
    return out


class ThrusterState(NamedTuple):
    """Actuation state: the allocator's (angles, last commands, warm start), each thruster's
    thrust (N, m) N at the end of the last period, and that period's allocation. A fault schedule
    (:mod:`shipdp.sim.faults`) sets ``stopped`` (N, m) bool, the thrusters whose command is zero
    whatever is allocated (their thrust decays with their own lag), and ``known`` (N, m) bool, those
    the allocation leaves out; None: all work."""

    allocator: AllocationState
    thrust: np.ndarray
    last: Allocation | None
    stopped: np.ndarray | None = None
    known: np.ndarray | None = None


class ThrusterActuation:
    """Allocation, then per-thruster dead-zone, saturation and lag (module docstring)."""


    def __init__(self, system: ThrusterSystem):
        self.system = system
        p = system.params
        if not system.deadzone_enabled:
            z = np.zeros_like(p.deadzone_plus)
            p = replace(p, deadzone_plus=z, deadzone_minus=z)
        self.params = p
        if system.method == "qp":
            self.allocator: QPAllocation | PseudoInverseAllocation = QPAllocation(
                p, system.limit, system.slack_weight, system.turn_weight)
        else:
            self.allocator = PseudoInverseAllocation(p, system.limit)
        self._lag: tuple | None = None
        self._packed: tuple | None = None
        # fixed directions only: T is constant
        self._t_fixed = None if p.azimuth.any() else configuration_matrix(p, p.angle)
        # ... and with QP allocation the whole period is one compiled loop (with azimuths too)
        self._fused = _accel.enabled() and isinstance(self.allocator, QPAllocation)

    @property
    def limit(self) -> np.ndarray:
        """Per-axis limits told to the controller (N, 3): N, N, N m."""
        return self.system.limit

    def init(self, n: int) -> ThrusterState:
        return ThrusterState(self.allocator.init(n), np.zeros((n, self.params.count)), None)

    def step(self, state: ThrusterState, command: np.ndarray, dt: float) -> tuple[np.ndarray, ThrusterState]:
        """Delivered body-frame force (N, 3) over the next period of ``dt`` s, and the next state."""
        if self._lag is None or self._lag[0] != dt:
            self._lag = (dt, lag_factors(self.params, dt))
        if state.stopped is not None or self.system.power is not None:
            return self._step_guarded(state, command, dt)
        if self._fused:
            return self._step_fused(state, command, dt)
        alloc, astate = self.allocator.allocate(state.allocator, command, dt)
        resp = thruster_response(self.params, alloc.thrust, state.thrust, dt, self._lag[1])
        t_mat = self._t_fixed if self._t_fixed is not None else configuration_matrix(self.params, alloc.angle)
        tau = np.einsum("nij,nj->ni", t_mat, resp.mean)
        return tau, ThrusterState(astate, resp.end, alloc)

    def _step_guarded(self, state: ThrusterState, command: np.ndarray, dt: float) -> tuple[np.ndarray, ThrusterState]:
        """A period with stopped thrusters or power groups: allocate without the ``known`` failures, zero
        the ``stopped`` ones' commands, keep each power group within its limit
        (:func:`~shipdp.actuation.power.limit_power`), then the thrusters' response (NumPy path of :meth:`step`)."""
        assert self._lag is not None
        allocator = self._allocator_without(state.known)
        alloc, astate = allocator.allocate(state.allocator, command, dt)
        cmd = alloc.thrust if state.stopped is None else np.where(state.stopped, 0.0, alloc.thrust)
        if self.system.power is not None:
            alloc, astate, cmd = self._redistribute(allocator, state, command, dt, alloc, astate, cmd)
            cmd, _ = limit_power(cmd, self.system.power, self.params.max_thrust, self.params.min_thrust)
        resp = thruster_response(self.params, cmd, state.thrust, dt, self._lag[1])
        t_mat = self._t_fixed if self._t_fixed is not None else configuration_matrix(self.params, alloc.angle)
        tau = np.einsum("nij,nj->ni", t_mat, resp.mean)
        return tau, ThrusterState(astate, resp.end, alloc, state.stopped, state.known)

    def _redistribute(self, allocator, state: ThrusterState, command: np.ndarray, dt: float, alloc: Allocation,
                      astate: AllocationState, cmd: np.ndarray) -> tuple[Allocation, AllocationState, np.ndarray]:
        """Move what a power-limited group cannot give to the other groups, within the period.

        The vessels with a group over its limit are allocated once more, from the same previous state,
        with each thruster of such a group confined to a loading ``l`` (its range ahead and astern times
        ``l``, so it draws at most ``P_r l^(3/2)`` whichever way it pushes): the larger of the loading
        ``|T| / T_r`` that :func:`~shipdp.actuation.power.limit_power` leaves it and the even loading
        ``(P_max / sum P_r)^(2/3)`` at which all the group's thrusters together draw the limit (so an idle
        one, a tunnel that could balance the yaw of unequal mains, may still push). The other groups keep
        their full range and take what the limited one cannot give. The second allocation can still take
        a group over its limit (the larger of the two loadings is not a budget); the caller then scales
        that group as :func:`~shipdp.actuation.power.limit_power` does, not re-allocating again, so every
        group ends within its limit. Vessels without a group over its limit keep the first allocation.
        """
        pw, p = self.system.power, self.params
        assert pw is not None
        drawn = thruster_power(cmd, pw.rated, p.max_thrust, p.min_thrust) @ pw.member.T.astype(float)
        over = drawn > pw.limit[None, :] * (1 + 1e-12)                       # (N, G)
        rows = np.flatnonzero(over.any(axis=1))
        if not rows.size:
            return alloc, astate, cmd
        capped, _ = limit_power(cmd[rows], pw, p.max_thrust[rows], p.min_thrust[rows])
        full = np.where(cmd[rows] >= 0, p.max_thrust[rows], -p.min_thrust[rows])
        cut = (over[rows].astype(float) @ pw.member.astype(float)) > 0       # thrusters of a group over its limit
        # every member may reach the loading at which all of them together draw the limit (an idle one too)
        share = (pw.limit / np.maximum(pw.rated @ pw.member.T.astype(float), 1e-300)) ** (2.0 / 3.0)   # (G,)
        even = np.minimum(share, 1.0) @ pw.member.astype(float)                                          # (m,)
        load = np.maximum(np.abs(capped) / np.where(full > 0, full, 1.0), even[None, :])
        frac = np.where(cut, np.maximum(load, 1.0e-9), 1.0)
        base = allocator.params.broadcast(cmd.shape[0]).take(rows)
        q = replace(base, max_thrust=base.max_thrust * frac, min_thrust=base.min_thrust * frac)
        sysm = self.system
        again = (QPAllocation(q, sysm.limit[rows], sysm.slack_weight, sysm.turn_weight) if sysm.method == "qp"
                 else PseudoInverseAllocation(q, sysm.limit[rows]))
        prev = state.allocator
        sub = AllocationState(prev.angle[rows], prev.thrust[rows], None if prev.active is None else prev.active[rows])
        a2, s2 = again.allocate(sub, command[rows], dt)
        alloc = Allocation(*(_put(w, rows, v) for w, v in zip(alloc, a2)))
        active = (astate.active if astate.active is None or s2.active is None
                  else _put(astate.active, rows, s2.active))
        astate = AllocationState(_put(astate.angle, rows, s2.angle), _put(astate.thrust, rows, s2.thrust), active)
        cmd = alloc.thrust if state.stopped is None else np.where(state.stopped, 0.0, alloc.thrust)
        return alloc, astate, cmd

    def _allocator_without(self, known: np.ndarray | None) -> QPAllocation | PseudoInverseAllocation:
        """The allocator for the thrusters left after the ``known`` (N, m) failures: a failed thruster's
        range is shrunk by 1e-9 (not to zero, which the per-unit scaling divides by), so the allocation
        gives it no thrust to speak of. One allocator per failure pattern, kept."""
        if known is None or not known.any():
            return self.allocator
        key = known.tobytes()
        cache = self.__dict__.setdefault("_degraded", {})
        if key not in cache:
            p, sysm = self.params, self.system
            shrink = np.where(known, 1.0e-9, 1.0)
            q = replace(p, max_thrust=p.max_thrust * shrink, min_thrust=p.min_thrust * shrink)
            cache[key] = (QPAllocation(q, sysm.limit, sysm.slack_weight, sysm.turn_weight) if sysm.method == "qp"
                          else PseudoInverseAllocation(q, sysm.limit))
        return cache[key]

    def _step_fused(self, state: ThrusterState, command: np.ndarray, dt: float) -> tuple[np.ndarray, ThrusterState]:
        assert isinstance(self.allocator, QPAllocation)
        if self.allocator._fixed is None:
            return self._step_azimuths(state, command, dt)
        p, qa = self.params, self.allocator
        fixed, lag = qa._fixed, self._lag
        assert fixed is not None and lag is not None
        s, lo, hi, a, h, t_full = fixed
        n, m = command.shape[0], p.count
        thrust, force = np.empty((n, m)), np.empty((n, 3))
        att, end, tau = np.empty(n, bool), np.empty((n, m)), np.empty((n, 3))
        act = np.empty((n, m), np.int8)
        decay, frac = lag[1]
        prev = state.allocator
        _fixed_qp_period(a, h, s, lo, hi, t_full, np.ascontiguousarray(qa.scale), qa.slack_weight,
                         np.ascontiguousarray(command, dtype=float), prev.active, prev.thrust, state.thrust,
                         p.deadzone_plus, p.deadzone_minus, p.min_thrust, p.max_thrust, decay, frac, ATTAIN_TOL,
                         4 * m + 20, thrust, force, att, end, tau, act)
        alloc = Allocation(thrust, prev.angle, force, att)
        return tau, ThrusterState(AllocationState(prev.angle, thrust, act), end, alloc)

    def _step_azimuths(self, state: ThrusterState, command: np.ndarray, dt: float) -> tuple[np.ndarray, ThrusterState]:
        p, qa, lag = self.params, self.allocator, self._lag
        assert isinstance(qa, QPAllocation) and lag is not None
        if self._packed is None:  # the layout as the kernel takes it, once per run
            c = np.ascontiguousarray
            self._packed = (c(p.x, dtype=float), c(p.y, dtype=float), c(p.min_thrust, dtype=float),
                            c(p.max_thrust, dtype=float), c(unit_weights(p), dtype=float), qa._az.astype(np.int64),
                            c(p.turn_rate, dtype=float), c(p.forbidden, dtype=float), c(qa.scale, dtype=float),
                            c(p.deadzone_plus, dtype=float), c(p.deadzone_minus, dtype=float))
        px, py, fmin, fmax, weight, az, rate, forbidden, scale, dzp, dzm = self._packed
        n, m = command.shape[0], p.count
        prev = state.allocator
        act0 = prev.active if prev.active is not None else np.zeros((n, m + az.size), np.int8)
        thrust, angle, force = np.empty((n, m)), np.empty((n, m)), np.empty((n, 3))
        att, end, tau = np.empty(n, bool), np.empty((n, m)), np.empty((n, 3))
        act = np.empty((n, m + az.size), np.int8)
        decay, frac = lag[1]
        _azimuth_qp_period(px, py, fmin, fmax, weight, az, rate, forbidden, qa.turn_weight, qa.slack_weight,
                           scale, np.ascontiguousarray(command, dtype=float), np.ascontiguousarray(prev.angle),
                           np.ascontiguousarray(prev.thrust), np.ascontiguousarray(act0), state.thrust, dzp, dzm,
                           decay, frac, float(dt), ATTAIN_TOL, qa.iterations, 4 * (m + az.size) + 20, thrust, angle,
                           force, att, end, tau, act)
        alloc = Allocation(thrust, angle, force, att)
        return tau, ThrusterState(AllocationState(angle, thrust, act), end, alloc)

    @staticmethod
    def allocated(state: ThrusterState) -> np.ndarray:
        """The force the last allocation gave, ``T(alpha) f_c`` (N, 3), before the thrusters' own dynamics."""
        assert state.last is not None
        return state.last.force

    def signals(self, state: ThrusterState) -> dict[str, np.ndarray]:
        """Per-period signals worth recording: commanded thrusts (N, m), angles (N, m) and the attainable flag."""
        assert state.last is not None
        out = {"thrust_cmd": state.last.thrust, "thrust": state.thrust, "thruster_angle": state.last.angle,
               "attainable": state.last.attainable.astype(float)}
        pw = self.system.power
        if pw is not None:  # power each group's thrusters draw at the end of the period (N, G) W
            out["group_power"] = thruster_power(state.thrust, pw.rated, self.params.max_thrust,
                                                self.params.min_thrust) @ pw.member.T.astype(float)
        return out
