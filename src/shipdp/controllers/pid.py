"""DP PID baseline (DIGEST section 4).

``tau = sat(J^T(psi) (-Kp e - Kd e_dot - Ki int e))`` on the earth-frame error
``e = eta - eta_ref`` (heading wrapped), ``e_dot = J nu - eta_ref_dot``.

Gain rule (pole placement on the nominal model): per axis, the decoupled
plant ``m x'' + d x' = u`` with ``m = M_ii``, ``d = D_l,ii`` under PID has the
characteristic polynomial ``m s^3 + (d + Kd) s^2 + Kp s + Ki``; placing a
triple pole at ``-w`` (w the closed-loop bandwidth, rad/s) gives

    Kp = 3 m w^2,   Kd = max(3 m w - d, 0),   Ki = m w^3.

Anti-windup by back-calculation: ``int_dot = e - J (tau - tau_unsat) / (Ki Tt)``
with tracking time ``Tt = 1 / w``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..actuator import saturate
from ..metrics import tracking_error
from .base import ControllerContext, Measurement, Reference

__all__ = ["PID", "PIDState", "PIDOptions", "pid_gains"]


def pid_gains(mass_diag: np.ndarray, damping_diag: np.ndarray, bandwidth: np.ndarray):
    """Pole-placement PID gains (see module docstring); arrays (N, 3)."""
    w = np.asarray(bandwidth, dtype=float)
    kp = 3.0 * mass_diag * w**2
    kd = np.maximum(3.0 * mass_diag * w - damping_diag, 0.0)
    ki = mass_diag * w**3
    return kp, kd, ki


class PIDState(NamedTuple):
    integral: np.ndarray  # (N, 3) int e dt (m s, m s, rad s)
    kp: np.ndarray
    kd: np.ndarray
    ki: np.ndarray
    tt: np.ndarray  # anti-windup tracking time (s)
    limit: np.ndarray
    dt: float


@dataclass(frozen=True)
class PID:
    """PID with pole-placement default gains.

    Parameters
    ----------
    bandwidth : sequence of 3 float
        Closed-loop bandwidth w per axis (rad/s) for the gain rule.
    kp, kd, ki : sequence of 3 float, optional
        Gains that override the rule, per axis (N/m, N s/m, N/(m s); yaw per rad).
    """

    bandwidth: tuple = (0.1, 0.1, 0.1)
    kp: tuple | None = None
    kd: tuple | None = None
    ki: tuple | None = None

    def init(self, context: ControllerContext, measurement: Measurement, reference: Reference) -> PIDState:
        nom = context.nominal
        m = nom.inertia_scale()
        d = np.diagonal(nom.linear_damping, axis1=1, axis2=2)
        w = np.broadcast_to(np.asarray(self.bandwidth, dtype=float), m.shape)
        kp, kd, ki = pid_gains(m, d, w)
        kp = kp if self.kp is None else np.broadcast_to(np.asarray(self.kp, float), m.shape).copy()
        kd = kd if self.kd is None else np.broadcast_to(np.asarray(self.kd, float), m.shape).copy()
        ki = ki if self.ki is None else np.broadcast_to(np.asarray(self.ki, float), m.shape).copy()
        return PIDState(np.zeros_like(m), kp, kd, ki, 1.0 / w, context.limit, context.dt)

    def step(self, state: PIDState, measurement: Measurement, reference: Reference):
        psi = measurement.eta[:, 2]
        c, s = np.cos(psi), np.sin(psi)
        nu = measurement.nu
        e = tracking_error(measurement.eta, reference.eta)
        eta_dot = np.stack([c * nu[:, 0] - s * nu[:, 1], s * nu[:, 0] + c * nu[:, 1], nu[:, 2]], axis=1)
        e_dot = eta_dot - reference.eta_dot
        ue = -state.kp * e - state.kd * e_dot - state.ki * state.integral
        tau_u = np.stack([c * ue[:, 0] + s * ue[:, 1], -s * ue[:, 0] + c * ue[:, 1], ue[:, 2]], axis=1)
        tau = saturate(tau_u, state.limit)
        d = tau - tau_u
        d_e = np.stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            back = np.where(state.ki > 0, d_e / (state.ki * state.tt), 0.0)
        integral = state.integral + state.dt * (e - back)
        return tau, state._replace(integral=integral)


class PIDOptions(BaseModel):
    """Scenario options of ``type = "pid"``."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)

    bandwidth: float | Annotated[list[float], Field(min_length=3, max_length=3)] = Field(
        0.1, description="closed-loop bandwidth w per axis for the gain rule (rad/s)")
    kp: Annotated[list[float], Field(min_length=3, max_length=3)] | None = Field(None, description="proportional gains override (N/m, N/m, N m/rad)")
    kd: Annotated[list[float], Field(min_length=3, max_length=3)] | None = Field(None, description="derivative gains override (N s/m, N s/m, N m s/rad)")
    ki: Annotated[list[float], Field(min_length=3, max_length=3)] | None = Field(None, description="integral gains override (N/(m s), ..., N m/(rad s))")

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
        return PID(bandwidth=tuple(bw), kp=_tup(self.kp), kd=_tup(self.kd), ki=_tup(self.ki))


def _tup(v):
    return None if v is None else tuple(v)
