"""State observers: what the controller is told about the vessel.

An observer follows the controller protocol's shape (explicit state, batched,
parameters apart from state):

* ``init(context, reading) -> state``
* ``step(state, reading, tau) -> (Measurement, state)``

``reading`` is a :class:`~shipdp.estimation.sensors.Reading` (time, measured
pose, valid flag), ``tau`` the body-frame force delivered over the period that
just ended, and the :class:`~shipdp.controllers.base.Measurement` returned is
the estimated low-frequency pose and velocity at ``reading.t``. A user's own
observer (an EKF, say) plugs in by implementing the same two methods.

:class:`PassiveObserver` is the nonlinear passive observer of Fossen & Strand
(1999), *Automatica* 35(1):3-16, with wave filtering::

    xi_hat_dot  = A_w xi_hat + K1 y_tilde                        wave-frequency motion
    eta_hat_dot = R(y_psi) nu_hat + K2 y_tilde                   low-frequency pose
    b_hat_dot   = -T^-1 b_hat + K3 y_tilde                       earth-fixed bias
    M nu_hat_dot = -D nu_hat + R(y_psi)^T b_hat + tau + R(y_psi)^T K4 y_tilde
    y_tilde = y - (eta_hat + C_w xi_hat)   (heading wrapped)

per degree of freedom ``A_w = [[0, 1], [-omega_0^2, -2 lambda omega_0]]``,
``C_w = [0, 1]``. Gains (Fossen & Strand 1999)::

    K1 = [-2 (zeta_n - lambda) omega_c / omega_0,  2 omega_0 (zeta_n - lambda)]^T,   K2 = omega_c

with the notch ``zeta_n > lambda`` and cut-off ``omega_c > omega_0``, and
``1/T << K3/K4 < omega_0 < omega_c`` for passivity. Defaults (documented in
docs/real-sea.md): ``omega_0`` and ``lambda`` of the sea state's wave filter,
``zeta_n = 1``, ``omega_c = 1.2 omega_0``, ``T = 10^4`` s (``T = inf`` is allowed: no leak), and
``K4 = 2 omega_c omega_b diag(M)``, ``K3 = omega_c omega_b^2 diag(M)`` with the
bias bandwidth ``omega_b = 0.1 omega_0`` (the low-frequency error then has a
critically damped slow pair at ``omega_b``; ``K3/K4 = omega_b / 2 < omega_0``).
``M`` and ``D`` are the nominal model's inertia and linear damping.
``zeta_n = 1`` and ``omega_c`` near ``1.2 omega_0`` follow Fossen's own tuning
(the MSS toolbox's ``ExPassiveObs.m``: ``zeta_n = 1``, ``lambda = 0.1``,
``omega_c = 1.1`` rad/s for ``omega_0 = 0.898`` rad/s). For a DP controller
far below the waves a wider notch and a slower bias loop (``zeta_n = 3``,
``omega_b = 0.05 omega_0``) pass less of the waves and the sensor noise to the
thrust (about half the thrust total variation in the North Sea example), at
the price of phase lag of the estimate near ``omega_0 / 5`` (measured in
docs/real-sea.md, "Tuning the observer for DP"); they are options, not the
default.

Without wave filtering the ``xi`` states are left out (``y_tilde = y - eta_hat``),
so the estimate follows the wave-frequency motion up to ``omega_c``.
While a reading is invalid (a dropout) ``y_tilde = 0`` and ``R(psi_hat)``
replaces ``R(y_psi)``: the observer dead-reckons on its model and reacquires
at the next valid fix. The observer is integrated by classical RK4 over each
period with the reading and ``tau`` held; with numba the whole RK4 step of a
batch is one compiled call (``_observer_rk4``: the same equations as
:meth:`PassiveObserver._derivative`, the parameters packed once per run in
:class:`ObserverSetup`; ``SHIPDP_NUMBA=0`` runs the NumPy code).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _accel
from ..controllers.base import ControllerContext, Measurement
from ..model.vessel import wrap_angle
from .sensors import Reading

__all__ = ["ObserverSetup", "PassiveObserver", "PassiveObserverGains", "PassiveObserverState", "default_gains"]


def freeze_per_dof(params: Any) -> None:
    """Make every field of a frozen parameter dataclass a read-only ``(1 or N, 3)`` float array.

    A scalar or a length-3 value is one vessel's per-degree-of-freedom value; a 2-D value is already batched.
    """
    for f in params.__dataclass_fields__:
        v = getattr(params, f)
        a = np.atleast_2d(np.broadcast_to(np.asarray(v, dtype=float), (3,)) if np.ndim(v) < 2
                          else np.asarray(v, dtype=float)).copy()
        a.flags.writeable = False
        object.__setattr__(params, f, a)


@dataclass(frozen=True, eq=False)
class PassiveObserverGains:
    """Gains per degree of freedom, each (3,) or (N, 3).

    Parameters
    ----------
    omega0 : rad/s, wave-filter peak frequency
    wave_damping : relative damping ``lambda`` of the wave filter
    notch : ``zeta_n``
    cutoff : ``omega_c`` rad/s (also ``K2``)
    k3 : N/m, N/m, N m/rad per second (bias injection)
    k4 : N/m, N/m, N m/rad (velocity injection)
    bias_time_constant : ``T`` s
    """

    # array-like in; read-only (1 or N, 3) ndarrays after construction
    omega0: Any
    wave_damping: Any
    notch: Any
    cutoff: Any
    k3: Any
    k4: Any
    bias_time_constant: Any

    def __post_init__(self) -> None:
        freeze_per_dof(self)

    @property
    def k1(self) -> np.ndarray:
        """``K1`` (N, 3, 2): columns ``[k1_1, k1_2]`` per degree of freedom (Fossen & Strand 1999)."""
        d = self.notch - self.wave_damping
        return np.stack([-2.0 * d * self.cutoff / self.omega0, 2.0 * self.omega0 * d], axis=-1)


def default_gains(nominal_mass_diag: np.ndarray, omega0: float | np.ndarray, wave_damping: float | np.ndarray,
                  *, notch: float = 1.0, cutoff_ratio: float = 1.2, bias_ratio: float = 0.1,
                  bias_time_constant: float = 1.0e4) -> PassiveObserverGains:
    """The default gain rule (module docstring) for the diagonal of M, (N, 3) kg, kg, kg m^2."""
    w0 = np.broadcast_to(np.asarray(omega0, dtype=float), (3,)) if np.ndim(omega0) < 2 else np.asarray(omega0)
    wc = cutoff_ratio * w0
    wb = bias_ratio * w0
    m = np.atleast_2d(nominal_mass_diag)
    return PassiveObserverGains(omega0=w0, wave_damping=wave_damping, notch=notch, cutoff=wc,
                                k3=wc * wb**2 * m, k4=2.0 * wc * wb * m, bias_time_constant=bias_time_constant)


@dataclass(frozen=True, eq=False)
class ObserverSetup:
    """What :meth:`PassiveObserver.init` fixes for a run: the gains, ``K1`` (N, 3, 2) and the
    nominal model's ``M^-1`` and linear damping ``D`` (N, 3, 3); with numba also ``packed``, all of
    them as the compiled step takes them (:func:`_pack`)."""

    gains: PassiveObserverGains
    k1: np.ndarray
    mass_inv: np.ndarray
    damping: np.ndarray
    packed: np.ndarray | None = None


#: Rows of the packed (N, 14, 3) parameters of the compiled step: per axis ``omega0``, ``lambda``,
#: ``omega_c``, ``K3``, ``K4``, ``T``, the two ``K1`` columns; then the rows of ``M^-1`` and of ``D``.
_OMEGA0, _LAMBDA, _CUTOFF, _K3, _K4, _T, _K1A, _K1B, _MINV, _D = 0, 1, 2, 3, 4, 5, 6, 7, 8, 11


def _pack(g: PassiveObserverGains, k1: np.ndarray, mass_inv: np.ndarray, damping: np.ndarray) -> np.ndarray:
    n = k1.shape[0]
    rows = [np.broadcast_to(a, (n, 3)) for a in (g.omega0, g.wave_damping, g.cutoff, g.k3, g.k4,
                                                  g.bias_time_constant, k1[:, :, 0], k1[:, :, 1])]
    return np.ascontiguousarray(np.concatenate([np.stack(rows, axis=1), np.broadcast_to(mass_inv, (n, 3, 3)),
                                                np.broadcast_to(damping, (n, 3, 3))], axis=1), dtype=float)


if _accel.HAVE_NUMBA:
    import numba

    from .._accel import _wrap

    @numba.njit(cache=True, fastmath=False, error_model="numpy", inline="always")
    def _axis(p, a, xa, xb, e, b, wf):  # pragma: no cover - compiled
        # one degree of freedom a of PassiveObserver._derivative: xi_dot (both states), b_dot and the
        # earth-frame injection b + K4 e
        if wf:
            w0 = p[_OMEGA0, a]
            dxa = xb + p[_K1A, a] * e
            dxb = -(w0 ** 2) * xa - 2.0 * p[_LAMBDA, a] * w0 * xb + p[_K1B, a] * e
        else:
            dxa = dxb = 0.0
        return dxa, dxb, -b / p[_T, a] + p[_K3, a] * e, b + p[_K4, a] * e

    @numba.njit(cache=True, fastmath=False, error_model="numpy", inline="always")
    def _observer_deriv(p, xa, xb, eta, nu, b, y, valid, tau, wf, cy, sy):  # pragma: no cover - compiled
        # PassiveObserver._derivative for one vessel; p the (14, 3) packed rows; the states and the result
        # (xi_dot's two states, eta_dot, nu_dot, b_dot) 3-tuples over the axes, in registers; cy, sy the cosine
        # and sine of the measured heading y[2], the same at every stage
        if wf:
            e0, e1, e2 = y[0] - (eta[0] + xb[0]), y[1] - (eta[1] + xb[1]), y[2] - (eta[2] + xb[2])
        else:
            e0, e1, e2 = y[0] - eta[0], y[1] - eta[1], y[2] - eta[2]
        e2 = _wrap(e2)
        if valid:
            c, s = cy, sy
        else:
            e0 = e1 = e2 = 0.0
            c, s = np.cos(eta[2]), np.sin(eta[2])
        xa0, xb0, db0, f0 = _axis(p, 0, xa[0], xb[0], e0, b[0], wf)
        xa1, xb1, db1, f1 = _axis(p, 1, xa[1], xb[1], e1, b[1], wf)
        xa2, xb2, db2, f2 = _axis(p, 2, xa[2], xb[2], e2, b[2], wf)
        deta = ((c * nu[0] - s * nu[1]) + p[_CUTOFF, 0] * e0, (s * nu[0] + c * nu[1]) + p[_CUTOFF, 1] * e1,
                nu[2] + p[_CUTOFF, 2] * e2)
        r0 = tau[0] - (p[_D, 0] * nu[0] + p[_D, 1] * nu[1] + p[_D, 2] * nu[2]) + (c * f0 + s * f1)
        r1 = tau[1] - (p[_D + 1, 0] * nu[0] + p[_D + 1, 1] * nu[1] + p[_D + 1, 2] * nu[2]) + (-s * f0 + c * f1)
        r2 = tau[2] - (p[_D + 2, 0] * nu[0] + p[_D + 2, 1] * nu[1] + p[_D + 2, 2] * nu[2]) + f2
        dnu = (p[_MINV, 0] * r0 + p[_MINV, 1] * r1 + p[_MINV, 2] * r2,
               p[_MINV + 1, 0] * r0 + p[_MINV + 1, 1] * r1 + p[_MINV + 1, 2] * r2,
               p[_MINV + 2, 0] * r0 + p[_MINV + 2, 1] * r1 + p[_MINV + 2, 2] * r2)
        return (xa0, xa1, xa2), (xb0, xb1, xb2), deta, dnu, (db0, db1, db2)

    @numba.njit(cache=True, fastmath=False, inline="always")
    def _ax(s, c, k):  # pragma: no cover - compiled
        # the stage state s + c k of a 3-tuple
        return s[0] + c * k[0], s[1] + c * k[1], s[2] + c * k[2]

    @numba.njit(cache=True, fastmath=False, inline="always")
    def _rk(s, h, k1, k2, k3, k4):  # pragma: no cover - compiled
        # the RK4 update of a 3-tuple, as PassiveObserver.step writes it
        return (s[0] + (h / 6.0) * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0]),
                s[1] + (h / 6.0) * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1]),
                s[2] + (h / 6.0) * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2]))

    @numba.njit(cache=True, fastmath=False, error_model="numpy")
    def _observer_rk4(p, xi, eta, nu, b, y, valid, tau, h, wf):  # pragma: no cover - compiled
        # one classical RK4 step of h (s) of every vessel, as PassiveObserver.step
        n = eta.shape[0]
        xo, eo, no, bo = np.empty_like(xi), np.empty_like(eta), np.empty_like(nu), np.empty_like(b)
        hh = 0.5 * h
        for i in range(n):
            pi, vi = p[i], valid[i]
            yi = (y[i, 0], y[i, 1], y[i, 2])
            ti = (tau[i, 0], tau[i, 1], tau[i, 2])
            cy, sy = (np.cos(yi[2]), np.sin(yi[2])) if vi else (0.0, 0.0)
            xa = (xi[i, 0, 0], xi[i, 1, 0], xi[i, 2, 0])
            xb = (xi[i, 0, 1], xi[i, 1, 1], xi[i, 2, 1])
            e = (eta[i, 0], eta[i, 1], eta[i, 2])
            v = (nu[i, 0], nu[i, 1], nu[i, 2])
            bb = (b[i, 0], b[i, 1], b[i, 2])
            a1, c1, e1, n1, b1 = _observer_deriv(pi, xa, xb, e, v, bb, yi, vi, ti, wf, cy, sy)
            a2, c2, e2, n2, b2 = _observer_deriv(pi, _ax(xa, hh, a1), _ax(xb, hh, c1), _ax(e, hh, e1),
                                                 _ax(v, hh, n1), _ax(bb, hh, b1), yi, vi, ti, wf, cy, sy)
            a3, c3, e3, n3, b3 = _observer_deriv(pi, _ax(xa, hh, a2), _ax(xb, hh, c2), _ax(e, hh, e2),
                                                 _ax(v, hh, n2), _ax(bb, hh, b2), yi, vi, ti, wf, cy, sy)
            a4, c4, e4, n4, b4 = _observer_deriv(pi, _ax(xa, h, a3), _ax(xb, h, c3), _ax(e, h, e3),
                                                 _ax(v, h, n3), _ax(bb, h, b3), yi, vi, ti, wf, cy, sy)
            xa, xb = _rk(xa, h, a1, a2, a3, a4), _rk(xb, h, c1, c2, c3, c4)
            e, v, bb = _rk(e, h, e1, e2, e3, e4), _rk(v, h, n1, n2, n3, n4), _rk(bb, h, b1, b2, b3, b4)
            for a in range(3):
                xo[i, a, 0], xo[i, a, 1] = xa[a], xb[a]
                eo[i, a], no[i, a], bo[i, a] = e[a], v[a], bb[a]
        return xo, eo, no, bo


class PassiveObserverState:
    """Observer state: ``xi`` (N, 3, 2), ``eta`` (N, 3), ``nu`` (N, 3), ``b`` (N, 3), time ``t`` (s),
    and the run's :class:`ObserverSetup`. Never modified in place."""

    __slots__ = ("b", "eta", "nu", "setup", "t", "xi")

    def __init__(self, xi: np.ndarray, eta: np.ndarray, nu: np.ndarray, b: np.ndarray, t: float,
                 setup: ObserverSetup):
        self.xi, self.eta, self.nu, self.b, self.t, self.setup = xi, eta, nu, b, t, setup


class PassiveObserver:
    """Fossen & Strand (1999) nonlinear passive observer (see the module docstring).

    Parameters
    ----------
    gains : PassiveObserverGains, optional
        Default: :func:`default_gains` from the context's nominal model and
        ``omega0``/``wave_damping``.
    wave_filtering : bool
        Estimate and remove the wave-frequency motion.
    omega0, wave_damping : float
        Wave-filter model used by the default gains (rad/s, 1).
    """

    def __init__(self, gains: PassiveObserverGains | None = None, *, wave_filtering: bool = True,
                 omega0: float = 0.7, wave_damping: float = 0.1):
        self.gains = gains
        self.wave_filtering = bool(wave_filtering)
        self.omega0 = float(omega0)
        self.wave_damping = float(wave_damping)

    def init(self, context: ControllerContext, reading: Reading) -> PassiveObserverState:
        """Start at the first reading (zero velocity, bias and wave motion)."""
        nominal = context.nominal
        n = context.batch_size
        g = self.gains or default_gains(nominal.inertia_scale(), self.omega0, self.wave_damping)
        k1 = np.broadcast_to(g.k1, (n, 3, 2)).copy()
        packed = _pack(g, k1, nominal.mass_inv, nominal.linear_damping) if _accel.enabled() else None
        setup = ObserverSetup(g, k1, nominal.mass_inv, nominal.linear_damping, packed)
        eta = np.where(reading.valid[:, None], reading.eta, 0.0)
        return PassiveObserverState(np.zeros((n, 3, 2)), eta.copy(), np.zeros((n, 3)), np.zeros((n, 3)),
                                    float(reading.t), setup)

    def _derivative(self, m: ObserverSetup, xi, eta, nu, b, y, valid, tau):
        g = m.gains
        if self.wave_filtering:
            yhat = eta + xi[:, :, 1]
        else:
            yhat = eta
        e = y - yhat
        e[:, 2] = wrap_angle(e[:, 2])
        e = np.where(valid[:, None], e, 0.0)
        psi = np.where(valid, y[:, 2], eta[:, 2])
        c, s = np.cos(psi), np.sin(psi)
        # xi_dot = A_w xi + K1 e
        if self.wave_filtering:
            w0, lam = g.omega0, g.wave_damping
            dxi = np.empty_like(xi)
            dxi[:, :, 0] = xi[:, :, 1] + m.k1[:, :, 0] * e
            dxi[:, :, 1] = -(w0**2) * xi[:, :, 0] - 2.0 * lam * w0 * xi[:, :, 1] + m.k1[:, :, 1] * e
        else:
            dxi = np.zeros_like(xi)
        deta = np.stack([c * nu[:, 0] - s * nu[:, 1], s * nu[:, 0] + c * nu[:, 1], nu[:, 2]], axis=-1) + g.cutoff * e
        db = -b / g.bias_time_constant + g.k3 * e
        f = b + g.k4 * e  # earth frame: bias plus velocity injection, rotated to the body below
        rhs = tau - np.einsum("nij,nj->ni", m.damping, nu)
        rhs[:, 0] += c * f[:, 0] + s * f[:, 1]
        rhs[:, 1] += -s * f[:, 0] + c * f[:, 1]
        rhs[:, 2] += f[:, 2]
        dnu = np.einsum("nij,nj->ni", m.mass_inv, rhs)
        return dxi, deta, dnu, db

    def step(self, state: PassiveObserverState, reading: Reading,
             tau: np.ndarray) -> tuple[Measurement, PassiveObserverState]:
        """Propagate to ``reading.t`` with ``tau`` (N, 3) held, injecting the reading; the estimate there."""
        h = float(reading.t) - state.t
        xi, eta, nu, b = state.xi, state.eta, state.nu, state.b
        if h > 0:
            y, valid = reading.eta, reading.valid
            tau = np.asarray(tau, dtype=float)
            p = state.setup.packed
            if p is not None and p.shape[0] == eta.shape[0]:  # one compiled pass
                c = np.ascontiguousarray
                xi, eta, nu, b = _observer_rk4(p, c(xi, dtype=float), c(eta, dtype=float), c(nu, dtype=float),
                                               c(b, dtype=float), c(y, dtype=float), c(valid, dtype=np.bool_),
                                               c(tau if tau.shape == eta.shape else np.broadcast_to(tau, eta.shape),
                                                 dtype=float), h,
                                               self.wave_filtering)
                new = PassiveObserverState(xi, eta, nu, b, float(reading.t), state.setup)
                return Measurement(float(reading.t), eta.copy(), nu.copy()), new
            s0 = (xi, eta, nu, b)

            def stage(k, c):
                return self._derivative(state.setup, *(a + c * d for a, d in zip(s0, k)), y, valid, tau)

            k1 = self._derivative(state.setup, xi, eta, nu, b, y, valid, tau)
            k2 = stage(k1, 0.5 * h)
            k3 = stage(k2, 0.5 * h)
            k4 = stage(k3, h)
            xi, eta, nu, b = (a + (h / 6.0) * (d1 + 2.0 * (d2 + d3) + d4)
                              for a, d1, d2, d3, d4 in zip((xi, eta, nu, b), k1, k2, k3, k4))
        new = PassiveObserverState(xi, eta, nu, b, float(reading.t), state.setup)
        return Measurement(float(reading.t), eta.copy(), nu.copy()), new

    def wave_estimate(self, state: PassiveObserverState) -> np.ndarray:
        """Estimated wave-frequency pose ``C_w xi_hat`` (N, 3) m, m, rad."""
        return state.xi[:, :, 1].copy()
