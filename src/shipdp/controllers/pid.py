"""DP PID baseline, with and without reference feed-forward and wind feed-forward.

``tau = sat(J^T(psi) (-Kp e - Kd e_dot - Ki int e) + tau_ff)`` on the
earth-frame error ``e = eta - eta_ref`` (heading wrapped),
``e_dot = J nu - eta_ref_dot``; ``tau_ff = 0`` for ``pid``.

Gain rule (pole placement on the nominal model). Per axis, the decoupled
plant ``m x'' + d x' = u`` with ``m = M_ii``, ``d = D_l,ii`` under PID has the
characteristic polynomial ``m s^3 + (d + Kd) s^2 + Kp s + Ki``. The rule puts
the dominant closed-loop poles at ``-w`` (``w`` the bandwidth, rad/s):

* ``d <= 3 m w`` (the usual case): a triple pole, ``(s + w)^3``::

      Kp = 3 m w^2,   Kd = 3 m w - d,   Ki = m w^3;

* ``d > 3 m w`` (the hull's own damping exceeds what the triple pole needs,
  as in the yaw of the Xia et al. (2013) vessel, ``d / m = 1.17 /s``):
  ``Kd = 0`` and the poles ``(s + p)(s + w)^2`` with ``p = d / m - 2 w``
  (``p >= w``, a faster third pole)::

      Kp = m (2 p w + w^2),   Kd = 0,   Ki = m p w^2.

  Clipping ``Kd`` at zero while keeping the triple-pole ``Kp`` and ``Ki``
  would leave the dominant poles far slower than ``w``.

The two branches meet at ``d = 3 m w`` (``p = w``).

``pid-feedforward`` adds the nominal model's inverse dynamics along the
reference (Fossen 2021, Handbook, sec. 12.2, reference feed-forward)::

    tau_ff = J^T (M_eta eta_r_ddot + D_eta eta_r_dot)
           = M J^T eta_r_ddot + D(nu_r) nu_r,   nu_r = J^T eta_r_dot

with ``M`` and ``D(nu) = D_l + D_n(nu)`` of the nominal model (the ``J_dot``
and Coriolis terms, second order in the slow DP speeds, are left out).

Wind feed-forward (``wind_feedforward``; Fossen 2021, Handbook, wind feed-forward; Sorensen 2011,
A survey of dynamic positioning control systems): the wind load the controller's wind model
(:attr:`~shipdp.controllers.base.ControllerContext.windage`, Fossen 2021 section 10.1,
:func:`shipdp.environment.wind.wind_load`) gives for the measured wind speed ``V_m`` and
direction ``beta_m`` (:mod:`shipdp.estimation.wind_sensor`) on the vessel at rest at the measured
heading is cancelled::

    tau = sat(J^T (-Kp e - Kd e_dot - Ki int e) + tau_ff - tau_wind_hat(V_m, beta_m, psi))

so the integral action no longer has to build up the mean wind load, and the wind's slow
variation is countered as it is measured rather than after it has moved the vessel. With a wind
model equal to the plant's and a noiseless constant wind the feed-forward cancels the wind load
exactly: at rest at the set-point ``e = 0`` and ``int e`` stays zero.

Anti-windup by back-calculation: ``int_dot = e - J (tau - tau_unsat) / (Ki Tt)``
with tracking time ``Tt = 1 / w``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Annotated, NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from .. import _accel
from ..actuation.actuator import saturate
from ..environment.wind import AIR_DENSITY as _AIR_DENSITY
from ..environment.wind import WindParams, wind_load
from ..model.vessel import VesselParams, damping_matrix, to_body, to_earth, tracking_error
from .base import ControllerContext, Measurement, Reference

__all__ = ["PID", "PIDFeedforwardOptions", "PIDOptions", "PIDState", "pid_gains"]


def pid_gains(mass_diag: np.ndarray, damping_diag: np.ndarray, bandwidth: np.ndarray):
    """Pole-placement PID gains ``(Kp, Kd, Ki)`` of the module docstring.

    Parameters
    ----------
    mass_diag : ndarray (N, 3)
        Inertia per axis ``m`` (kg, kg, kg m^2).
    damping_diag : ndarray (N, 3)
        Linear damping per axis ``d`` (N s/m, N s/m, N m s/rad).
    bandwidth : ndarray (N, 3)
        ``w`` (rad/s), where the dominant closed-loop poles go.

    Returns
    -------
    kp, kd, ki : ndarray (N, 3)
        (N/m, N s/m, N/(m s); yaw per rad).
    """
    m = np.asarray(mass_diag, dtype=float)
    d = np.asarray(damping_diag, dtype=float)
    w = np.asarray(bandwidth, dtype=float)
    overdamped = d > 3.0 * m * w
    p = d / m - 2.0 * w  # third pole of (s + p)(s + w)^2 when Kd = 0
    kp = np.where(overdamped, m * (2.0 * p * w + w * w), 3.0 * m * w**2)
    kd = np.where(overdamped, 0.0, 3.0 * m * w - d)
    ki = np.where(overdamped, m * p * w * w, m * w**3)
    return kp, kd, ki


class PIDState(NamedTuple):
    integral: np.ndarray  # (N, 3) int e dt (m s, m s, rad s)
    kp: np.ndarray
    kd: np.ndarray
    ki: np.ndarray
    tt: np.ndarray  # anti-windup tracking time (s)
    limit: np.ndarray
    dt: float
    nominal: VesselParams | None = None  # the feed-forward's model (None: no feed-forward)
    windage: WindParams | None = None  # the wind feed-forward's wind model (None: no wind feed-forward)
    # (N, 5, 3): kp, kd, ki, tt, limit in one array for the compiled step; the five fields are views of it
    kernel_gains: np.ndarray | None = None
    # the feed-forwards' models as the compiled step takes them (_pack_feedforward; None: no feed-forward)
    kernel_ff: tuple | None = None


@dataclass(frozen=True)
class PID:
    """PID with pole-placement default gains, optionally with reference feed-forward.

    Parameters
    ----------
    bandwidth : sequence of 3 float, or ndarray (N, 3)
        Closed-loop bandwidth w per axis (rad/s) for the gain rule; an (N, 3)
        array gives every vessel of the batch its own (``shipdp tune`` does).
    kp, kd, ki : sequence of 3 float, or ndarray (N, 3), optional
        Gains that override the rule, per axis (N/m, N s/m, N/(m s); yaw per rad).
    feedforward : bool
        Add the nominal model's reference feed-forward ``tau_ff`` (module docstring).
    wind_feedforward : bool
        Cancel the measured wind's load (module docstring); the loop needs a wind sensor.
    """

    bandwidth: tuple = (0.1, 0.1, 0.1)
    kp: tuple | None = None
    kd: tuple | None = None
    ki: tuple | None = None
    feedforward: bool = False
    wind_feedforward: bool = False

    def init(self, context: ControllerContext, measurement: Measurement, reference: Reference) -> PIDState:
        nom = context.nominal
        m = nom.inertia_scale()
        d = np.diagonal(nom.linear_damping, axis1=1, axis2=2)
        w = np.broadcast_to(np.asarray(self.bandwidth, dtype=float), m.shape)
        kp, kd, ki = pid_gains(m, d, w)
        kp = kp if self.kp is None else np.broadcast_to(np.asarray(self.kp, float), m.shape).copy()
        kd = kd if self.kd is None else np.broadcast_to(np.asarray(self.kd, float), m.shape).copy()
        ki = ki if self.ki is None else np.broadcast_to(np.asarray(self.ki, float), m.shape).copy()
        nominal = nom.broadcast(m.shape[0]) if self.feedforward else None
        windage = None
        if self.wind_feedforward:
            if measurement.wind is None:
                raise ValueError("wind_feedforward: the loop has no wind sensor to read the wind from")
            windage = context.windage  # None: no wind model, so no wind load to cancel
        return _packed(PIDState(np.zeros_like(m), kp, kd, ki, 1.0 / w, context.limit, context.dt, nominal, windage))

    def gains(self, state: PIDState) -> dict[str, np.ndarray]:
        """The gains in use, each (N, 3): ``kp`` (N/m, N/m, N m/rad), ``kd`` (N s/m, ..., N m s/rad),
        ``ki`` (N/(m s), ..., N m/(rad s)) and ``anti_windup_time`` Tt (s)."""
        return {"kp": state.kp, "kd": state.kd, "ki": state.ki, "anti_windup_time": state.tt}

    def step(self, state: PIDState, measurement: Measurement, reference: Reference):
        """The control law of the module docstring; one compiled pass (:func:`shipdp._accel.pid_step`)
        when numba is in use, equal to round-off."""
        if _accel.enabled():
            p = state.kernel_gains
            if p is None or not (state.kp.base is p and state.kd.base is p and state.ki.base is p
                                 and state.tt.base is p and state.limit.base is p):
                state = _packed(state)  # a gain was replaced: pack again
            ff = _NO_FEEDFORWARD
            if state.kernel_ff is not None:  # both feed-forwards in one compiled pass
                wind = measurement.wind
                ff = _feedforward_kernel(*_accel.kernel_args((  # the model is packed once, as the kernel takes it
                    measurement.eta, reference.eta_dot, reference.eta_ddot, wind.speed if wind is not None else _NONE,
                    wind.direction if wind is not None else _NONE)), *state.kernel_ff)
            tau, integral = _accel.pid_step(measurement.eta, measurement.nu, reference.eta, reference.eta_dot, ff,
                                            state.integral, state.kernel_gains, state.dt)
            return tau, state._replace(integral=integral)
        psi = measurement.eta[:, 2]
        c, s = np.cos(psi), np.sin(psi)
        nu = measurement.nu
        e = tracking_error(measurement.eta, reference.eta)
        eta_dot = to_earth(c, s, nu)
        e_dot = eta_dot - reference.eta_dot
        ue = -state.kp * e - state.kd * e_dot - state.ki * state.integral
        tau_u = to_body(c, s, ue)
        if state.nominal is not None:
            tau_u = tau_u + _feedforward(state.nominal, c, s, reference)
        if state.windage is not None:
            tau_u = tau_u - _wind_load_measured(state.windage, measurement)
        tau = saturate(tau_u, state.limit)
        d = tau - tau_u
        d_e = to_earth(c, s, d)
        with np.errstate(divide="ignore", invalid="ignore"):
            back = np.where(state.ki > 0, d_e / (state.ki * state.tt), 0.0)
        integral = state.integral + state.dt * (e - back)
        return tau, state._replace(integral=integral)


#: the compiled step's feed-forward when there is none: one row of zeros, shared by every vessel
_NO_FEEDFORWARD = np.zeros((1, 3))


_NONE = np.zeros(0)


def _packed(state: PIDState) -> PIDState:
    """``state`` with its gains and limit as views of one packed array (for the compiled step), and its
    feed-forwards' models packed."""
    if not _accel.enabled():
        return state
    p = _accel.pack_rows(state.kp, state.kd, state.ki, state.tt, state.limit, n=state.integral.shape[0])
    ff = _pack_feedforward(state.nominal, state.windage, state.integral.shape[0]) \
        if state.nominal is not None or state.windage is not None else None
    return state._replace(kp=p[:, 0], kd=p[:, 1], ki=p[:, 2], tt=p[:, 3], limit=p[:, 4], kernel_gains=p,
                          kernel_ff=ff)


def _pack_feedforward(nominal: VesselParams | None, windage: WindParams | None, n: int) -> tuple:
    """:func:`_feedforward_kernel`'s model arguments: the nominal vessel's M, D_l, quadratic, cubic and cross
    damping, the wind model's coefficients and its ``(A_F, A_L, L)`` rows, and the three switches."""
    c = np.ascontiguousarray
    if nominal is not None:
        v = nominal.broadcast(n)
        cross = v.cross_damping if v.has_cross else np.zeros((n, 3, 3, 3))
        nom = (c(v.mass, dtype=float), c(v.linear_damping, dtype=float), c(v.quadratic_damping, dtype=float),
               c(v.cubic_damping, dtype=float), c(cross, dtype=float))
    else:
        nom = (np.zeros((0, 3, 3)), np.zeros((0, 3, 3)), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3, 3, 3)))
    if windage is not None:
        w = windage.broadcast(n)
        geo = np.stack([np.broadcast_to(np.asarray(v, dtype=float), (n,))
                        for v in (w.frontal_area, w.lateral_area, w.length)], axis=-1)
        wnd = (c(np.broadcast_to(w.coefficients, (n, 3)), dtype=float), c(geo))
    else:
        wnd = (np.zeros((0, 3)), np.zeros((0, 3)))
    # fresh contiguous arrays once here, so the per-period call copies none of them (_accel.kernel_args)
    return _accel.kernel_args((*nom, *wnd, nominal is not None, bool(nominal is not None and nominal.has_cross),
                               windage is not None))


if _accel.HAVE_NUMBA:
    import numba

    @numba.njit(cache=True, error_model="numpy")
    def _feedforward_kernel(eta, r_dot, r_ddot, wind_speed, wind_dir, mass, lin, quad, cubic, cross, co, geo,
                            has_nominal, has_cross, has_wind):  # pragma: no cover - compiled
        """``tau_ff - tau_wind_hat`` (N, 3) of the module docstring (:func:`_feedforward`,
        :func:`_wind_load_measured`), one vessel at a time; reference rows one each or one for all."""
        n = eta.shape[0]
        ff = np.zeros((n, 3))
        nu = np.empty(3)
        acc = np.empty(3)
        for i in range(n):
            psi = eta[i, 2]
            if has_nominal:
                ri = 0 if r_dot.shape[0] == 1 else i
                c, s = np.cos(psi), np.sin(psi)
                nu[0] = c * r_dot[ri, 0] + s * r_dot[ri, 1]      # nu_r = J^T eta_r_dot
                nu[1] = -s * r_dot[ri, 0] + c * r_dot[ri, 1]
                nu[2] = r_dot[ri, 2]
                acc[0] = c * r_ddot[ri, 0] + s * r_ddot[ri, 1]
                acc[1] = -s * r_ddot[ri, 0] + c * r_ddot[ri, 1]
                acc[2] = r_ddot[ri, 2]
                for a in range(3):  # M acc_r + D(nu_r) nu_r, D = D_l - diag(q |nu| + c nu^2) - sum_k H_k |nu_k|
                    f = 0.0
                    for j in range(3):
                        d = lin[i, a, j]
                        if a == j:
                            d -= quad[i, a] * abs(nu[a]) + cubic[i, a] * nu[a] * nu[a]
                        if has_cross:
                            for k in range(3):
                                d -= cross[i, a, j, k] * abs(nu[k])
                        f += mass[i, a, j] * acc[j] + d * nu[j]
                    ff[i, a] = f
            if has_wind:  # wind_load of the measured wind on the vessel at rest at the measured heading
                to = wind_dir[i] + np.pi - psi
                urw = 0.0 - wind_speed[i] * np.cos(to)   # u - V cos, v - V sin at rest (0 - a: +0, not -0)
                vrw = 0.0 - wind_speed[i] * np.sin(to)
                q = 0.5 * _AIR_DENSITY * (urw * urw + vrw * vrw)
                g = -np.arctan2(vrw, urw)
                ff[i, 0] -= -q * co[i, 0] * np.cos(g) * geo[i, 0]
                ff[i, 1] -= q * co[i, 1] * np.sin(g) * geo[i, 1]
                ff[i, 2] -= q * co[i, 2] * np.sin(2.0 * g) * geo[i, 1] * geo[i, 2]
        return ff


def _feedforward(nominal: VesselParams, c, s, reference: Reference) -> np.ndarray:
    """``M J^T eta_r_ddot + D(nu_r) nu_r`` with ``nu_r = J^T eta_r_dot``; (N, 3) N, N, N m."""
    nu_r = to_body(c, s, reference.eta_dot)
    acc_r = to_body(c, s, reference.eta_ddot)
    return (np.einsum("nij,nj->ni", nominal.mass, acc_r)
            + np.einsum("nij,nj->ni", damping_matrix(nominal, nu_r), nu_r))


def _wind_load_measured(windage: WindParams, measurement: Measurement) -> np.ndarray:
    """``tau_wind_hat``: the wind model's load (N, 3) N, N, N m for the measured wind on the vessel at rest
    at the measured heading."""
    x = np.zeros((measurement.eta.shape[0], 6))
    x[:, 2] = measurement.eta[:, 2]
    return wind_load(windage, measurement.wind.speed, x, measurement.wind.direction)


class PIDOptions(BaseModel):
    """Scenario options of ``type = "pid"``."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)

    bandwidth: float | Annotated[list[float], Field(min_length=3, max_length=3)] = Field(
        0.1, description="closed-loop bandwidth w per axis for the gain rule (rad/s)")
    kp: Annotated[list[float], Field(min_length=3, max_length=3)] | None = Field(
        None, description="proportional gains override (N/m, N/m, N m/rad)")
    kd: Annotated[list[float], Field(min_length=3, max_length=3)] | None = Field(
        None, description="derivative gains override (N s/m, N s/m, N m s/rad)")
    ki: Annotated[list[float], Field(min_length=3, max_length=3)] | None = Field(
        None, description="integral gains override (N/(m s), ..., N m/(rad s))")
    wind_feedforward: bool = Field(
        False, description="cancel the wind load of the measured wind (needs a [wind_sensor] table)")

    @model_validator(mode="after")
    def _check(self):
        bw = self.bandwidth if isinstance(self.bandwidth, list) else (self.bandwidth,)
        if any(b <= 0 for b in bw):
            raise ValueError("bandwidth: must be > 0")
        for name in ("kp", "kd", "ki"):
            v = getattr(self, name)
            if v is not None and any(g < 0 for g in v):
                raise ValueError(f"{name}: gains must be >= 0")
        return self

    def build(self) -> PID:
        bw = self.bandwidth if isinstance(self.bandwidth, list) else (self.bandwidth,) * 3
        return PID(bandwidth=tuple(bw), kp=_tup(self.kp), kd=_tup(self.kd), ki=_tup(self.ki),
                   wind_feedforward=self.wind_feedforward)


class PIDFeedforwardOptions(PIDOptions):
    """Scenario options of ``type = "pid-feedforward"``: those of ``pid``; the feed-forward is always on."""

    def build(self) -> PID:
        return dataclasses.replace(super().build(), feedforward=True)


def _tup(v):
    return None if v is None else tuple(v)
