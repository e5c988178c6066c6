"""Thrust allocation: from a demanded generalized force to thruster commands, batched over vessels.

Two methods share one interface, ``init(n) -> state`` and
``allocate(state, tau, dt) -> (Allocation, state)``:

* :class:`PseudoInverseAllocation`: the weighted generalized inverse
  ``f = W^-1 T^T (T W^-1 T^T)^-1 tau`` (Fossen 2021, section 11.2.2, eq. 11.56)
  on the extended thrust configuration (an azimuth is two orthogonal forces,
  so T is constant), with saturation handled by fixing each saturated
  thruster at its limit and reallocating the rest among the others, until
  none saturates; azimuths then turn towards the result at their rate limit
  and deliver its projection on the angle reached.
* :class:`QPAllocation`: the constrained quadratic programme

      min  sum_i w_i (f_i / s_i)^2 + q_a sum_j dalpha_j^2 + q_s |(tau - T(alpha) f) / L|^2
      s.t. f_min <= f <= f_max,  |dalpha_j| <= rate_j dt,  alpha_j outside forbidden sectors,

  (Fossen 2021, section 11.2.3; Johansen, Fossen and Berge 2004) with ``s_i``
  the thrust range, ``L`` the per-axis limits and a heavily weighted slack on
  the force error (``q_s``, ``slack_weight``), so that an unattainable demand
  gives the nearest attainable force in that weighted sense. ``T(alpha)`` is
  linearised about the current angles and the problem re-solved about the new
  iterate (a few sequential-QP iterations when there are azimuths, warm-started
  from the previous period, as Johansen, Fossen and Berge 2004 do; exact in one
  without). A vessel stops iterating after the first iteration that leaves its
  azimuths' angles where they were linearised (to ``SQP_ANGLE_TOL``): the model
  is then exact at the iterate, and the thrusts are the optimum at those
  angles; ``iterations`` caps it. Each QP has only box constraints once the slack is
  eliminated, and is solved by a primal active-set method for bounds,
  warm-started from the previous period's active set and solution, per
  vessel in a compiled loop (numba).

Both report per period whether the demand was attainable: the allocated
force ``T(alpha) f`` equals the demand to 0.1 % of the per-axis limits (``ATTAIN_TOL``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .. import _accel
from .thrusters import ThrusterParams, configuration_derivative, configuration_matrix

__all__ = ["Allocation", "AllocationState", "PseudoInverseAllocation", "QPAllocation", "box_qp", "turn_bounds",
           "unit_weights"]

#: An allocated force within this fraction of the per-axis limits of the demand counts as attained.
ATTAIN_TOL = 1.0e-3

#: The sequential QP of a vessel stops after the first iteration that moves no azimuth by more than this
#: (rad) from the angles it was linearised about (``QPAllocation.iterations`` stays the cap). At unmoved
#: angles the force model ``T(alpha) f`` is exact (linear in ``f``), so that iteration's thrusts are the
#: exact optimum at those angles; the next iteration would differ only in the thrust ``f`` that scales
#: the turn columns ``dT/dalpha f``.
SQP_ANGLE_TOL = 1.0e-9

# Horner coefficients of the Taylor series of cos and sin (1/(n (n - 1)), n even for cos, odd for sin)
_C2, _C4, _C6, _C8, _C10, _C12, _C14 = (1.0 / 2, 1.0 / 12, 1.0 / 30, 1.0 / 56, 1.0 / 90, 1.0 / 132, 1.0 / 182)
_S3, _S5, _S7, _S9, _S11, _S13 = (1.0 / 6, 1.0 / 20, 1.0 / 42, 1.0 / 72, 1.0 / 110, 1.0 / 156)


class Allocation(NamedTuple):
    """One period's allocation for N vessels.

    ``thrust`` (N, m) commanded thrusts (N), ``angle`` (N, m) thrust directions
    (rad), ``force`` (N, 3) the generalized force ``T(angle) thrust`` they
    give (N, N, N m), ``attainable`` (N,) whether it equals the demand.
    """

    thrust: np.ndarray
    angle: np.ndarray
    force: np.ndarray
    attainable: np.ndarray


class AllocationState(NamedTuple):
    """Angles (N, m) rad and thrusts (N, m) N of the last period, and the QP's active set (N, nx) int8."""

    angle: np.ndarray
    thrust: np.ndarray
    active: np.ndarray | None


def turn_bounds(params: ThrusterParams, angle: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Smallest and largest turn (rad) of each thruster over ``dt`` (s), each (N, m).

    ``+-turn_rate dt`` for an azimuth, shrunk so that it stops at the edge of
    a forbidden sector; zero for a fixed thruster.
    """
    reach = np.where(params.azimuth, params.turn_rate * dt, 0.0)
    lo, hi = -reach, reach.copy()
    two_pi = 2.0 * np.pi
    for j in range(params.forbidden.shape[1]):
        a, b = params.forbidden[:, j, 0], params.forbidden[:, j, 1]
        ok = np.isfinite(a)
        if not ok.any():
            continue
        up = np.mod(np.where(ok, a, 0.0) - angle, two_pi)      # turning towards starboard reaches 'from'
        down = np.mod(angle - np.where(ok, b, 0.0), two_pi)   # turning towards port reaches 'to'
        hi = np.where(ok, np.minimum(hi, up), hi)
        lo = np.where(ok, np.maximum(lo, -down), lo)
    return lo, hi


def _wrap(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def unit_weights(params: ThrusterParams) -> np.ndarray:
    """The thrusters' allocation weights divided by their mean per vessel, (N, m).

    Only the ratios of the weights mean anything; normalised, the QP's
    balance between thrust and force error (``slack_weight``) and its
    conditioning do not depend on the weights' overall scale (every weight
    1e-9 allocates as every weight 1).
    """
    w = np.asarray(params.weight, dtype=float)
    return w / w.mean(axis=1, keepdims=True)


def _attained(tau, force, scale):
    return np.all(np.abs(tau - force) <= ATTAIN_TOL * scale, axis=1)


class PseudoInverseAllocation:
    """Weighted pseudo-inverse with saturation handling (module docstring).

    Parameters
    ----------
    params : ThrusterParams
        Layout, batch N.
    scale : ndarray, shape (N, 3)
        Per-axis force scale (N, N, N m), e.g. the attainable limits.
    """

    def __init__(self, params: ThrusterParams, scale: np.ndarray):
        self.params = params
        self.scale = np.broadcast_to(np.asarray(scale, float), (params.batch_size, 3))
        az = params.azimuth
        m = params.count
        # extended variables: one per fixed thruster, two (fx, fy) per azimuth
        self._owner = np.concatenate([np.arange(m), np.flatnonzero(az)])
        self._is_y = np.concatenate([np.zeros(m, bool), np.ones(int(az.sum()), bool)])

    def init(self, n: int) -> AllocationState:
        p = self.params.broadcast(n)
        return AllocationState(p.angle.copy(), np.zeros_like(p.angle), None)

    def _extended_matrix(self):
        p = self.params
        az = p.azimuth
        own, isy = self._owner, self._is_y
        ang = np.where(az, 0.0, p.angle)[:, own] + np.where(isy, np.pi / 2, 0.0)
        c, s = np.cos(ang), np.sin(ang)
        x, y = p.x[:, own], p.y[:, own]
        return np.stack([c, s, x * s - y * c], axis=1)  # (N, 3, nv)

    def allocate(self, state: AllocationState, tau: np.ndarray, dt: float) -> tuple[Allocation, AllocationState]:
        p = self.params
        n, m = tau.shape[0], p.count
        az = p.azimuth
        own, isy = self._owner, self._is_y
        sc = np.maximum(p.max_thrust, -p.min_thrust)[:, own]             # per-unit scale of each variable
        a = self._extended_matrix() * sc[:, None, :] / self.scale[:, :, None]
        winv = 1.0 / unit_weights(p)[:, own]
        b = tau / self.scale
        hi = np.where(az[own][None], 1.0, p.max_thrust[:, own] / sc)
        lo = np.where(az[own][None], -1.0, p.min_thrust[:, own] / sc)
        free = np.ones(a.shape[::2], bool)
        v = np.zeros_like(free, dtype=float)
        fixed_val = np.zeros_like(v)
        for _ in range(own.shape[0] + 1):
            wf = np.where(free, winv, 0.0)
            rem = b - np.einsum("nij,nj->ni", a, np.where(free, 0.0, fixed_val))
            g = np.einsum("nij,nj,nkj->nik", a, wf, a)
            # a tiny ridge keeps T W^-1 T^T invertible when the free thrusters lose rank
            ridge = 1e-12 * np.trace(g, axis1=1, axis2=2)[:, None, None] * np.eye(3) + 1e-300 * np.eye(3)
            lam = np.linalg.solve(g + ridge, rem[..., None])[..., 0]
            v = np.where(free, wf * np.einsum("nij,ni->nj", a, lam), fixed_val)
            # saturation: fixed thrusters by their range, azimuths by the length of (fx, fy)
            over = free & ((v > hi + 1e-12) | (v < lo - 1e-12))
            clipped = np.clip(v, lo, hi)
            vx = np.zeros((n, m))
            vy = np.zeros((n, m))
            vx[:, own[~isy]] = v[:, ~isy]
            vy[:, own[isy]] = v[:, isy]
            mag = np.hypot(vx, vy)
            az_over = az[None] & (mag > 1.0 + 1e-12)
            shrink = np.where(az_over, 1.0 / np.maximum(mag, 1e-300), 1.0)[:, own]
            over = over | (free & az_over[:, own])
            new_val = np.where(az[own][None], v * shrink, clipped)
            if not over.any():
                break
            fixed_val = np.where(over, new_val, fixed_val)
            free = free & ~over
        vx = np.zeros((n, m))
        vy = np.zeros((n, m))
        vx[:, own[~isy]] = v[:, ~isy]
        vy[:, own[isy]] = v[:, isy]
        scale_m = np.maximum(p.max_thrust, -p.min_thrust)
        # azimuths: turn towards the wanted direction (or its reverse, when it can reverse) at the rate limit
        want = np.arctan2(vy, vx)
        mag = np.hypot(vx, vy) * scale_m
        rev = (p.min_thrust < 0) & (np.abs(_wrap(want - state.angle)) > np.pi / 2)
        want = np.where(rev, want + np.pi, want)
        lo_t, hi_t = turn_bounds(p, state.angle, dt)
        turn = np.clip(_wrap(want - state.angle), lo_t, hi_t)
        turn = np.where(az[None] & (mag > 0), turn, 0.0)
        angle = np.where(az[None], state.angle + turn, p.angle)
        # fixed: the thrust itself; azimuth: the wanted force projected on the angle reached
        thrust_az = mag * np.cos(angle - np.arctan2(vy, vx))
        thrust = np.where(az[None], thrust_az, vx * scale_m)
        thrust = np.clip(thrust, p.min_thrust, p.max_thrust)
        force = np.einsum("nij,nj->ni", configuration_matrix(p, angle), thrust)
        return (Allocation(thrust, angle, force, _attained(tau, force, self.scale)),
                AllocationState(angle, thrust, None))


# ---------------------------------------------------------------------------
# Box-constrained QP, min 1/2 x^T H x + g^T x, lo <= x <= hi: a primal active-set method
# (Nocedal and Wright 2006, algorithm 16.3, for bounds), one problem at a time. It keeps x
# feasible and the objective non-increasing, so it ends in finitely many steps; warm-started
# from the previous active set.

def _box_qp_one(h, g, lo, hi, act, x, maxit, work, free):  # pragma: no cover - compiled when numba is present
    # work (k + 1, k) float and free (k,) int64: work space of the caller (allocating it per call
    # costs as much as solving these small problems)
    k = g.shape[0]
    gscale = 1.0
    for i in range(k):
        gscale = max(gscale, abs(g[i]))
    tol = 1e-11 * gscale
    for i in range(k):
        if lo[i] == hi[i]:
            act[i] = 1
        if act[i] > 0:
            x[i] = hi[i]
        elif act[i] < 0:
            x[i] = lo[i]
        else:
            x[i] = min(max(x[i], lo[i]), hi[i])
    for _it in range(maxit):
        nf = 0
        for i in range(k):
            if act[i] == 0:
                free[nf] = i
                nf += 1
        # subspace minimiser, H_FF y = -g_F - H_FA x_A: H_FF = L L^T by rows (work[a, b], b < a, with
        # 1 / L_aa in work[a, a]: a multiplication where a division was), the right-hand side
        # (work[k]) forward-substituted as each row of L is done, then back-substituted
        for a in range(nf):
            i = free[a]
            sm = -g[i]
            for j in range(k):
                if act[j] != 0:
                    sm -= h[i, j] * x[j]
            for b in range(a):
                ib = free[b]
                e = h[i, ib]
                for q in range(b):
                    e -= work[a, q] * work[b, q]
                e *= work[b, b]
                work[a, b] = e
                sm -= e * work[k, b]
            d = h[i, i]
            for q in range(a):
                d -= work[a, q] * work[a, q]
            inv = 1.0 / np.sqrt(max(d, 1e-300))
            work[a, a] = inv
            work[k, a] = sm * inv
        for a in range(nf - 1, -1, -1):
            sm = work[k, a]
            for q in range(a + 1, nf):
                sm -= work[q, a] * work[k, q]
            work[k, a] = sm * work[a, a]
        # longest feasible step towards it
        step, block, side = 1.0, -1, 0
        for a in range(nf):
            i = free[a]
            d = work[k, a] - x[i]
            if d > 0.0 and x[i] + d > hi[i]:
                r = (hi[i] - x[i]) / d
                if r < step:
                    step, block, side = r, i, 1
            elif d < 0.0 and x[i] + d < lo[i]:
                r = (lo[i] - x[i]) / d
                if r < step:
                    step, block, side = r, i, -1
        for a in range(nf):
            i = free[a]
            x[i] = min(max(x[i] + step * (work[k, a] - x[i]), lo[i]), hi[i])
        if block >= 0:
            act[block] = side
            x[block] = hi[block] if side > 0 else lo[block]
            continue
        # optimal on this face: release the bound whose multiplier has the wrong sign the most
        worst, jmax = tol, -1
        for j in range(k):
            if act[j] == 0 or lo[j] == hi[j]:
                continue
            gr = g[j]
            for q in range(k):
                gr += h[j, q] * x[q]
            viol = -gr if act[j] < 0 else gr
            if viol > worst:
                worst, jmax = viol, j
        if jmax < 0:
            break
        act[jmax] = 0


def _box_qp_loop(h, g, lo, hi, active, x0, maxit, x_out, act_out):  # pragma: no cover - compiled
    k = g.shape[1]
    work, free = np.empty((k + 1, k)), np.empty(k, np.int64)
    for v in range(g.shape[0]):
        act = active[v].copy()
        x = x0[v].copy()
        _box_qp_one(h[v], g[v], lo[v], hi[v], act, x, maxit, work, free)
        x_out[v] = x
        act_out[v] = act


if _accel.HAVE_NUMBA:
    import numba

    # inlined into its callers (and _sqp_one too): a compiled call with this many array arguments cost
    # about a tenth of the azimuth kernel's time
    _box_qp_one_c = numba.njit(cache=True, error_model="numpy", inline="always")(_box_qp_one)

    @numba.njit(cache=True)
    def _box_qp_kernel(h, g, lo, hi, active, x0, maxit, x_out, act_out):  # pragma: no cover - compiled
        k = g.shape[1]
        work, free = np.empty((k + 1, k)), np.empty(k, np.int64)
        for v in range(g.shape[0]):
            act = active[v].copy()
            x = x0[v].copy()
            _box_qp_one_c(h[v], g[v], lo[v], hi[v], act, x, maxit, work, free)
            x_out[v] = x
            act_out[v] = act

    # the kernels of actuation/system.py and sim/fused.py's _run compile these in: numba's cache would keep
    # a stale caller after an edit here, so shipdp._accel.clear_stale_kernels drops the cache on any change
    @numba.njit(cache=True)
    def _cos_sin_turn(t):  # pragma: no cover - compiled
        """``cos t``, ``sin t`` of a turn ``t`` (rad): their Taylor series to ``t^14`` (truncation below 1e-21)
        for ``|t| <= 0.25`` rad, a turn per period at a finite rate (a fifth of libm's cost), libm beyond."""
        if abs(t) > 0.25:
            return np.cos(t), np.sin(t)
        t2 = t * t
        c = 1.0 - t2 * _C2 * (1.0 - t2 * _C4 * (1.0 - t2 * _C6 * (1.0 - t2 * _C8 * (1.0 - t2 * _C10 * (
            1.0 - t2 * _C12 * (1.0 - t2 * _C14))))))
        s = t * (1.0 - t2 * _S3 * (1.0 - t2 * _S5 * (1.0 - t2 * _S7 * (1.0 - t2 * _S9 * (1.0 - t2 * _S11 * (
            1.0 - t2 * _S13))))))
        return c, s

    @numba.njit(cache=True, error_model="numpy", inline="always")
    def _sqp_one(v, px, py, s, fmax, weight, az, turn_weight, q, scale, tau, angle0, thrust0, lo, hi, act,
                 iterations, maxit, a, h, g, x, ang, thr, prev, trig, work, free):  # pragma: no cover - compiled
        """The sequential QP of :meth:`QPAllocation.allocate` for vessel ``v``.

        Leaves the thrusts ``thr`` (not yet clipped) and angles ``ang`` (m,), the active set ``act``,
        and in ``trig[2]``, ``trig[3]`` the cosines and sines of ``ang`` (``trig[0]``, ``trig[1]``: of
        ``angle0``, whose values ``trig[4]`` keeps, so that the next vessel's equal angles reuse them);
        ``lo``, ``hi`` (k,) are its bounds, the rest work space. Stops after the first
        iteration that leaves every azimuth's angle within :data:`SQP_ANGLE_TOL` of the angle it was
        linearised about, or after ``iterations``; returns the number of iterations done.

        The trigonometry is done once per period: ``cos``/``sin`` of ``angle0``, then each iterate's by
        rotating them through its turn (:func:`_cos_sin_turn`), the same numbers to round-off.
        """
        m = s.shape[1]
        na = az.shape[0]
        k = m + na
        il0, il1, il2 = 1.0 / scale[v, 0], 1.0 / scale[v, 1], 1.0 / scale[v, 2]
        for j in range(m):
            x[j] = min(max(thrust0[v, j] / s[v, j], lo[j]), hi[j])
            thr[j] = thrust0[v, j]
            if angle0[v, j] != trig[4, j]:  # else those of the last vessel's angle (a fixed thruster's): kept
                trig[0, j], trig[1, j], trig[4, j] = np.cos(angle0[v, j]), np.sin(angle0[v, j]), angle0[v, j]
            c, sn = trig[0, j], trig[1, j]
            trig[2, j] = c
            trig[3, j] = sn
            ang[j] = angle0[v, j]
            # the thrust columns per unit (A = L^-1 T(alpha) S); a fixed thruster's stays all period
            a[0, j] = c * s[v, j] * il0
            a[1, j] = sn * s[v, j] * il1
            a[2, j] = (px[v, j] * sn - py[v, j] * c) * s[v, j] * il2
        for r in range(na):
            x[m + r] = 0.0
        done = 0
        for it in range(iterations):
            b0, b1, b2 = tau[v, 0] * il0, tau[v, 1] * il1, tau[v, 2] * il2
            for r in range(na):
                j = az[r]
                c, sn = trig[2, j], trig[3, j]
                if it > 0:  # the azimuth's thrust column at the new iterate
                    a[0, j] = c * s[v, j] * il0
                    a[1, j] = sn * s[v, j] * il1
                    a[2, j] = (px[v, j] * sn - py[v, j] * c) * s[v, j] * il2
                # d T / d alpha times the thrust, linearised at 10 % thrust when idle so that it can turn
                fl = thr[j] if thr[j] > 0.01 * fmax[v, j] else 0.1 * fmax[v, j]
                d0 = -sn * fl * il0
                d1 = c * fl * il1
                d2 = (px[v, j] * c + py[v, j] * sn) * fl * il2
                a[0, m + r] = d0
                a[1, m + r] = d1
                a[2, m + r] = d2
                t = x[m + r]
                b0 += d0 * t
                b1 += d1 * t
                b2 += d2 * t
                prev[r] = t
            for r1 in range(k):
                g[r1] = -q * (a[0, r1] * b0 + a[1, r1] * b1 + a[2, r1] * b2)
                for r2 in range(r1, k):  # symmetric: the upper triangle, mirrored
                    h[r1, r2] = q * (a[0, r1] * a[0, r2] + a[1, r1] * a[1, r2] + a[2, r1] * a[2, r2])
                    h[r2, r1] = h[r1, r2]
                h[r1, r1] += weight[v, r1] if r1 < m else turn_weight
            _box_qp_one_c(h, g, lo, hi, act, x, maxit, work, free)
            done = it + 1
            for j in range(m):
                thr[j] = x[j] * s[v, j]
            step = 0.0
            for r in range(na):
                j = az[r]
                t = x[m + r]
                step = max(step, abs(t - prev[r]))
                ang[j] = angle0[v, j] + t
                ct, st = _cos_sin_turn(t)
                trig[2, j] = trig[0, j] * ct - trig[1, j] * st
                trig[3, j] = trig[1, j] * ct + trig[0, j] * st
            if step <= SQP_ANGLE_TOL:
                break
        return done

    @numba.njit(cache=True)
    def _sqp_work(m, k):  # pragma: no cover - compiled
        """Work space of :func:`_sqp_one` for m thrusters and k variables: a, h, g, x, ang, thr, prev, trig,
        work, free."""
        trig = np.empty((5, m))
        trig[4] = np.nan  # no angle's cosine and sine computed yet
        return (np.empty((3, k)), np.empty((k, k)), np.empty(k), np.empty(k), np.empty(m), np.empty(m),
                np.empty(max(k - m, 1)), trig, np.empty((k + 1, k)), np.empty(k, np.int64))

    @numba.njit(cache=True)
    def _sqp_kernel(px, py, s, fmin, fmax, weight, az, turn_weight, q, scale, tau, angle0, thrust0, lo, hi, active,
                    iterations, maxit, thrust_out, angle_out, act_out, iters_out):  # pragma: no cover - compiled
        """The sequential QP of :meth:`QPAllocation.allocate` with azimuths, one vessel at a time."""
        n, m = s.shape
        a, h, g, x, ang, thr, prev, trig, work, free = _sqp_work(m, m + az.shape[0])
        for v in range(n):
            act = act_out[v]  # solved in place
            for j in range(act.shape[0]):
                act[j] = active[v, j]
            iters_out[v] = _sqp_one(v, px, py, s, fmax, weight, az, turn_weight, q, scale, tau, angle0, thrust0,
                                    lo[v], hi[v], act, iterations, maxit, a, h, g, x, ang, thr, prev, trig, work,
                                    free)
            for j in range(m):
                thrust_out[v, j] = min(max(thr[j], fmin[v, j]), fmax[v, j])
                angle_out[v, j] = ang[j]


def box_qp(h: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray, active: np.ndarray | None = None,
           x0: np.ndarray | None = None, maxit: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Solve ``min 1/2 x^T H x + g^T x`` subject to ``lo <= x <= hi`` for each of N problems.

    Primal active-set method (Nocedal and Wright 2006, section 16.5) for
    bounds: feasible iterates and a non-increasing objective, so it stops in
    finitely many steps. Warm-started from ``active`` (N, k) int8 (-1 at the
    lower bound, +1 at the upper, 0 free) and ``x0``. Compiled per problem
    (numba); without numba the same code runs in Python (slow, same result).

    Parameters
    ----------
    h : ndarray, shape (N, k, k)
        Symmetric positive definite Hessians.
    g, lo, hi : ndarray, shape (N, k)

    Returns
    -------
    (x, active) : ndarray (N, k) and int8 (N, k)
    """
    n, k = g.shape
    active = np.zeros((n, k), np.int8) if active is None else np.ascontiguousarray(active, dtype=np.int8)
    x0 = np.zeros((n, k)) if x0 is None else np.ascontiguousarray(x0, dtype=float)
    maxit = 4 * k + 20 if maxit is None else int(maxit)
    x = np.empty((n, k))
    act = np.empty((n, k), np.int8)
    args = (np.ascontiguousarray(h, dtype=float), np.ascontiguousarray(g, dtype=float),
            np.ascontiguousarray(lo, dtype=float), np.ascontiguousarray(hi, dtype=float), active, x0, maxit, x, act)
    if _accel.enabled():
        _box_qp_kernel(*args)
    else:
        _box_qp_loop(*args)
    return x, act


class QPAllocation:
    """Constrained QP allocation (module docstring), warm-started between periods.

    Parameters
    ----------
    params : ThrusterParams
        Layout, batch N.
    scale : ndarray, shape (N, 3)
        Per-axis force scale ``L`` of the slack (N, N, N m), e.g. the attainable limits.
    slack_weight : float
        ``q_s``, weight of the squared per-unit force error (dimensionless).
    turn_weight : float
        ``q_a``, weight of the squared azimuth turn per period (1/rad^2).
    iterations : int
        Most sequential-QP iterations per period when there are azimuths (each vessel stops earlier
        once an iteration leaves its angles unmoved, :data:`SQP_ANGLE_TOL`).
    """

    def __init__(self, params: ThrusterParams, scale: np.ndarray, slack_weight: float = 1.0e8,
                 turn_weight: float = 1.0e-3, iterations: int = 3):
        self.params = params
        self.scale = np.broadcast_to(np.asarray(scale, float), (params.batch_size, 3))
        self.slack_weight = float(slack_weight)
        self.turn_weight = float(turn_weight)
        self._az = np.flatnonzero(params.azimuth)
        self.iterations = int(iterations) if self._az.size else 1
        self._fixed: tuple | None = None if self._az.size else self._fixed_problem()

    def _fixed_problem(self):
        """Without azimuths ``T`` is constant, and so is the Hessian: computed once."""
        p = self.params
        s = np.maximum(p.max_thrust, -p.min_thrust)
        t_full = configuration_matrix(p, p.angle)
        a = t_full * s[:, None, :] / self.scale[:, :, None]
        h = self.slack_weight * np.einsum("nik,nil->nkl", a, a)
        idx = np.arange(p.count)
        h[:, idx, idx] += unit_weights(p)
        return s, p.min_thrust / s, p.max_thrust / s, a, np.ascontiguousarray(h), t_full

    def init(self, n: int) -> AllocationState:
        p = self.params.broadcast(n)
        k = p.count + self._az.size
        return AllocationState(p.angle.copy(), np.zeros_like(p.angle), np.zeros((n, k), np.int8))

    def allocate(self, state: AllocationState, tau: np.ndarray, dt: float) -> tuple[Allocation, AllocationState]:
        if self._fixed is not None:
            s, lo, hi, a, h, t_full = self._fixed
            g = -self.slack_weight * np.einsum("nik,ni->nk", a, tau / self.scale)
            x, active = box_qp(h, g, lo, hi, state.active, np.clip(state.thrust / s, lo, hi))
            thrust = np.clip(x * s, self.params.min_thrust, self.params.max_thrust)
            force = np.einsum("nij,nj->ni", t_full, thrust)
            return (Allocation(thrust, state.angle, force, _attained(tau, force, self.scale)),
                    AllocationState(state.angle, thrust, active))
        thrust, angle, active, _ = self._solve(state, tau, dt)
        force = np.einsum("nij,nj->ni", configuration_matrix(self.params, angle), thrust)
        return (Allocation(thrust, angle, force, _attained(tau, force, self.scale)),
                AllocationState(angle, thrust, active))

    def _solve(self, state: AllocationState, tau: np.ndarray,
               dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The sequential QP with azimuths: thrusts (N, m) clipped to their range, angles (N, m), the
        active set (N, k) and the iterations each vessel took (N,) int.

        Each iteration linearises ``T(alpha) f`` about the iterate (Johansen, Fossen and Berge 2004,
        section III) and solves the box QP (:func:`box_qp`); a vessel stops after the first iteration
        that leaves its angles within :data:`SQP_ANGLE_TOL` of the iterate's, or at ``iterations``.
        Compiled per vessel (:func:`_sqp_one`) or in NumPy over the vessels still iterating: the same
        rule, so both give the same numbers to round-off and a vessel's result does not depend on the
        others in its batch.
        """
        n = tau.shape[0]
        p = self.params.broadcast(n)
        m, az = p.count, self._az
        k = m + az.size
        s = np.maximum(p.max_thrust, -p.min_thrust)                         # (N, m) per-unit thrust
        lo_t, hi_t = turn_bounds(p, state.angle, dt)
        lo = np.concatenate([p.min_thrust / s, lo_t[:, az]], axis=1)
        hi = np.concatenate([p.max_thrust / s, hi_t[:, az]], axis=1)
        scale = np.ascontiguousarray(np.broadcast_to(self.scale, (n, 3)))
        active = state.active if state.active is not None else np.zeros((n, k), np.int8)
        if _accel.enabled():
            thrust, angle, act = np.empty((n, m)), np.empty((n, m)), np.empty((n, k), np.int8)
            iters = np.empty(n, np.int64)
            _sqp_kernel(p.x, p.y, s, p.min_thrust, p.max_thrust, unit_weights(p), az.astype(np.int64),
                        self.turn_weight, self.slack_weight, scale, np.ascontiguousarray(tau, dtype=float),
                        np.ascontiguousarray(state.angle), np.ascontiguousarray(state.thrust), lo, hi,
                        np.ascontiguousarray(active), self.iterations, 4 * k + 20, thrust, angle, act, iters)
            return thrust, angle, act, iters
        wdiag = np.concatenate([unit_weights(p), np.full((n, az.size), self.turn_weight)], axis=1)
        inv_l = 1.0 / scale
        angle, thrust = state.angle, state.thrust
        turn = np.zeros((n, az.size))
        x = np.concatenate([np.clip(thrust / s, lo[:, :m], hi[:, :m]), turn], axis=1)
        iters = np.zeros(n, np.int64)
        go = np.arange(n)  # the vessels still iterating
        for _ in range(self.iterations):
            if not go.size:
                break
            pg = p.take(go)
            ang_g, thr_g, turn_g = angle[go], thrust[go], turn[go]
            # linearise about the iterate; an idle azimuth is linearised at 10 % thrust so it can turn
            fmax_az = pg.max_thrust[:, az]
            f_lin = np.where(thr_g[:, az] > 0.01 * fmax_az, thr_g[:, az], 0.1 * fmax_az)
            d_mat = configuration_derivative(pg, ang_g)[:, :, az] * f_lin[:, None, :]
            t_mat = np.concatenate([configuration_matrix(pg, ang_g) * s[go][:, None, :], d_mat], axis=2)
            a = t_mat * inv_l[go][:, :, None]
            b = (tau[go] + np.einsum("nij,nj->ni", d_mat, turn_g)) * inv_l[go]
            h = self.slack_weight * np.einsum("nik,nil->nkl", a, a)
            idx = np.arange(k)
            h[:, idx, idx] += wdiag[go]
            g = -self.slack_weight * np.einsum("nik,ni->nk", a, b)
            x_g, act_g = box_qp(h, g, lo[go], hi[go], active[go], x[go])
            x, active, thrust, turn, angle = x.copy(), active.copy(), thrust.copy(), turn.copy(), angle.copy()
            x[go], active[go], turn[go] = x_g, act_g, x_g[:, m:]
            thrust[go] = x_g[:, :m] * s[go]
            angle[go[:, None], az[None, :]] = state.angle[go][:, az] + x_g[:, m:]
            iters[go] += 1
            go = go[np.abs(x_g[:, m:] - turn_g).max(axis=1) > SQP_ANGLE_TOL]
        return np.clip(thrust, p.min_thrust, p.max_thrust), angle, active, iters
