"""Optional numba kernels for the hot paths (``pip install 'shipdp[numba]'``).

Each kernel computes exactly the same equations as the readable NumPy code
it replaces (``shipdp.simulate.rk4_step`` with ``vessel_derivative``), one
vessel at a time in a compiled loop; the tests check that both agree to
round-off. Set the environment variable ``SHIPDP_NUMBA=0`` to force the
NumPy path. Results do not depend on the batch size on either path, since
every vessel is computed independently.
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ["HAVE_NUMBA", "enabled", "rk4_period"]

try:  # pragma: no cover - depends on the environment
    if os.environ.get("SHIPDP_NUMBA", "1") == "0":
        raise ImportError("disabled by SHIPDP_NUMBA=0")
    import numba
    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    numba = None
    HAVE_NUMBA = False


def enabled() -> bool:
    """True when the numba kernels are in use."""
    return HAVE_NUMBA


if HAVE_NUMBA:
    @numba.njit(cache=True, fastmath=False, inline="always")
    def _deriv(m, minv, dl, q, x, tau, b0, b1, b2, out):  # pragma: no cover - compiled
        psi, u, v, r = x[2], x[3], x[4], x[5]
        c, s = np.cos(psi), np.sin(psi)
        out[0] = c * u - s * v          # eta_dot = J(psi) nu
        out[1] = s * u + c * v
        out[2] = r
        p0 = m[0, 0] * u + m[0, 1] * v + m[0, 2] * r   # p = M nu
        p1 = m[1, 0] * u + m[1, 1] * v + m[1, 2] * r
        f0 = tau[0] - (dl[0, 0] * u + dl[0, 1] * v + dl[0, 2] * r) + q[0] * abs(u) * u
        f1 = tau[1] - (dl[1, 0] * u + dl[1, 1] * v + dl[1, 2] * r) + q[1] * abs(v) * v
        f2 = tau[2] - (dl[2, 0] * u + dl[2, 1] * v + dl[2, 2] * r) + q[2] * abs(r) * r
        f0 += c * b0 + s * b1               # + J^T b
        f1 += -s * b0 + c * b1
        f2 += b2
        f0 += p1 * r                        # - C(nu) nu
        f1 -= p0 * r
        f2 -= p1 * u - p0 * v
        out[3] = minv[0, 0] * f0 + minv[0, 1] * f1 + minv[0, 2] * f2
        out[4] = minv[1, 0] * f0 + minv[1, 1] * f1 + minv[1, 2] * f2
        out[5] = minv[2, 0] * f0 + minv[2, 1] * f1 + minv[2, 2] * f2

    @numba.njit(cache=True, fastmath=False)
    def _rk4_period(mass, minv, dl, q, x, tau, const, amp, freq, phase, bgm, t0, h, substeps):  # pragma: no cover
        n = x.shape[0]
        out = np.empty_like(x)
        k1 = np.empty(6)
        k2 = np.empty(6)
        k3 = np.empty(6)
        k4 = np.empty(6)
        xs = np.empty(6)
        xi = np.empty(6)
        for i in range(n):
            for j in range(6):
                xi[j] = x[i, j]
            for sidx in range(substeps):
                t = t0 + sidx * h
                th = t + 0.5 * h
                t1 = t + h
                # bias at the three stage times: constant + sinusoid + held Gauss-Markov
                ba0 = const[i, 0] + amp[i, 0] * np.sin(freq[i, 0] * t + phase[i, 0]) + bgm[i, 0]
                ba1 = const[i, 1] + amp[i, 1] * np.sin(freq[i, 1] * t + phase[i, 1]) + bgm[i, 1]
                ba2 = const[i, 2] + amp[i, 2] * np.sin(freq[i, 2] * t + phase[i, 2]) + bgm[i, 2]
                bh0 = const[i, 0] + amp[i, 0] * np.sin(freq[i, 0] * th + phase[i, 0]) + bgm[i, 0]
                bh1 = const[i, 1] + amp[i, 1] * np.sin(freq[i, 1] * th + phase[i, 1]) + bgm[i, 1]
                bh2 = const[i, 2] + amp[i, 2] * np.sin(freq[i, 2] * th + phase[i, 2]) + bgm[i, 2]
                bb0 = const[i, 0] + amp[i, 0] * np.sin(freq[i, 0] * t1 + phase[i, 0]) + bgm[i, 0]
                bb1 = const[i, 1] + amp[i, 1] * np.sin(freq[i, 1] * t1 + phase[i, 1]) + bgm[i, 1]
                bb2 = const[i, 2] + amp[i, 2] * np.sin(freq[i, 2] * t1 + phase[i, 2]) + bgm[i, 2]
                _deriv(mass[i], minv[i], dl[i], q[i], xi, tau[i], ba0, ba1, ba2, k1)
                for j in range(6):
                    xs[j] = xi[j] + 0.5 * h * k1[j]
                _deriv(mass[i], minv[i], dl[i], q[i], xs, tau[i], bh0, bh1, bh2, k2)
                for j in range(6):
                    xs[j] = xi[j] + 0.5 * h * k2[j]
                _deriv(mass[i], minv[i], dl[i], q[i], xs, tau[i], bh0, bh1, bh2, k3)
                for j in range(6):
                    xs[j] = xi[j] + h * k3[j]
                _deriv(mass[i], minv[i], dl[i], q[i], xs, tau[i], bb0, bb1, bb2, k4)
                for j in range(6):
                    xi[j] = xi[j] + (h / 6.0) * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j])
            for j in range(6):
                out[i, j] = xi[j]
        return out


def rk4_period(vessel, env, x: np.ndarray, tau: np.ndarray, b_gm, t0: float, h: float, substeps: int) -> np.ndarray:
    """``substeps`` RK4 steps of size ``h`` (s) from ``t0`` with ``tau`` held; compiled.

    Same arguments and result as repeated :func:`shipdp.simulate.rk4_step`
    with the environment's deterministic bias plus the held Gauss-Markov
    part ``b_gm`` (N, 3) or 0.
    """
    bgm = np.broadcast_to(np.asarray(b_gm, dtype=float), x.shape[:1] + (3,))
    return _rk4_period(vessel.mass, vessel.mass_inv, vessel.linear_damping, vessel.quadratic_damping,
                       np.ascontiguousarray(x), np.ascontiguousarray(tau, dtype=float), env.constant, env.amplitude,
                       env.frequency, env.phase, np.ascontiguousarray(bgm), float(t0), float(h), int(substeps))
