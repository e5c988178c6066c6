"""Numba kernels for the hot paths (numba is a core dependency; ``SHIPDP_NUMBA=0`` forces NumPy).

Each kernel computes exactly the same equations as the readable NumPy code
it replaces (``shipdp.sim.rk4_step`` with ``vessel_derivative``, the RBF
network's output and adaptive law, and one whole period of ``RBFNNBackstepping``
(``Backstepping.step`` with the network), in ``shipdp.controllers.backstepping``),
one vessel at a time in a compiled loop; the tests check that both agree to
round-off. Where an equivalent form saves transcendental calls the kernel uses
it and says so (the wind's and the waves' angles by the difference formulas
from cosines packed once, the wind's angle of attack eliminated
algebraically), and no kernel is compiled with ``fastmath``: the same inputs
give the same bytes on every call. Set the environment variable ``SHIPDP_NUMBA=0`` to force the
NumPy path. Results do not depend on the batch size on either path, since
every vessel is computed independently.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np

__all__ = ["HAVE_NUMBA", "enabled", "rk4_period", "rk4_packed", "pack_vessel", "pack_bias", "pack_sea",
           "rbf_output_adapt", "reference_block",
           "BACKSTEPPING_GAINS", "pack_backstepping_gains", "backstepping_step", "pack_rows", "pid_step",
           "box_actuator", "within", "kernel_args"]

try:  # pragma: no cover - depends on the environment
    if os.environ.get("SHIPDP_NUMBA", "1") == "0":
        raise ImportError("disabled by SHIPDP_NUMBA=0")
    import numba
    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    numba = None  # type: ignore[assignment]  # no numba: the kernels below are left undefined
    HAVE_NUMBA = False


def enabled() -> bool:
    """True when the numba kernels are in use."""
    return HAVE_NUMBA


def kernel_args(a):
    """``a`` with every read-only or non-contiguous array in it (recursively through tuples) replaced by a
    C-contiguous writable copy; other values as they are.

    numba compiles one version of a kernel per argument type, and a read-only array (a frozen parameter) or a
    strided view is another type than a fresh array: without this a kernel compiles again for every mix (the
    multi-period ``_run`` some 13 s each). Only for inputs: an output buffer must be passed itself.
    """
    if isinstance(a, np.ndarray):
        return a if a.flags.writeable and a.flags.c_contiguous else np.array(a, order="C")
    if isinstance(a, tuple):
        return tuple(kernel_args(b) for b in a)
    return a


#: Where :func:`clear_stale_kernels` keeps the digest of the sources the cached kernels were compiled from.
STAMP = "numba-sources.sha256"


def clear_stale_kernels(root: Path | None = None) -> bool:
    """Remove the package's cached compiled kernels when any of its source files changed since they were cached.

    numba's on-disk cache (``cache=True``) checks each kernel against the time stamp of its own file only,
    but many kernels are compiled with other files' code inlined (``sim/fused.py``'s ``_run`` takes the
    kernels of six modules), so after an edit or an update of only those files a stale kernel would be
    loaded. The cache is therefore tied to one SHA-256 digest of every ``.py`` file under ``root`` (default:
    this package), kept in ``__pycache__/`` as :data:`STAMP`: when the digest differs, every ``.nbi`` and
    ``.nbc`` file under ``root`` is removed and numba compiles afresh (some 15 s, once). A cache kept
    elsewhere (``NUMBA_CACHE_DIR``) is not checked. Returns True when it removed something; a read-only
    installation is left as it is.
    """
    root = Path(__file__).resolve().parent if root is None else Path(root)
    digest = hashlib.sha256()
    for f in sorted(root.rglob("*.py")):
        if "__pycache__" not in f.parts:
            digest.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    stamp = root / "__pycache__" / STAMP
    try:
        if stamp.is_file() and stamp.read_text() == digest.hexdigest():
            return False
        removed = False
        for f in root.rglob("*.nb[ic]"):
            if "__pycache__" in f.parts:
                f.unlink(missing_ok=True)
                removed = True
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_name(f"{STAMP}.{os.getpid()}.tmp")
        tmp.write_text(digest.hexdigest())
        os.replace(tmp, stamp)
        return removed
    except OSError:
        return False


if HAVE_NUMBA:
    clear_stale_kernels()


if HAVE_NUMBA:
    @numba.njit(cache=True, fastmath=False, inline="always")
    def _cross_row(vp, k, au, av, ar, u, v, r):  # pragma: no cover - compiled
        # sum_j (H[i, j, :] . |nu|) nu_j for the rows k, k + 1, k + 2 of H[i] (pack_vessel)
        return ((vp[k, 0] * au + vp[k, 1] * av + vp[k, 2] * ar) * u
                + (vp[k + 1, 0] * au + vp[k + 1, 1] * av + vp[k + 1, 2] * ar) * v
                + (vp[k + 2, 0] * au + vp[k + 2, 1] * av + vp[k + 2, 2] * ar) * r)

    @numba.njit(cache=True, fastmath=False, inline="always")
    def _kinetics(vp, ur, vr, r, t0, t1, t2, c, s, b0, b1, b2):  # pragma: no cover - compiled
        # nu_r_dot of eq. (1) for the force (t0, t1, t2) and bias b, on the relative velocity;
        # vp (21, 3): rows M, M^-1, D_l, q, cubic, [Coriolis on, cross terms present, 0], cross H[i, j, :]
        # (pack_vessel)
        cor = vp[11, 0]
        p0 = cor * (vp[0, 0] * ur + vp[0, 1] * vr + vp[0, 2] * r)   # p = M nu_r (0 without C(nu))
        p1 = cor * (vp[1, 0] * ur + vp[1, 1] * vr + vp[1, 2] * r)
        f0 = t0 - (vp[6, 0] * ur + vp[6, 1] * vr + vp[6, 2] * r) + (vp[9, 0] * abs(ur) + vp[10, 0] * ur * ur) * ur
        f1 = t1 - (vp[7, 0] * ur + vp[7, 1] * vr + vp[7, 2] * r) + (vp[9, 1] * abs(vr) + vp[10, 1] * vr * vr) * vr
        f2 = t2 - (vp[8, 0] * ur + vp[8, 1] * vr + vp[8, 2] * r) + (vp[9, 2] * abs(r) + vp[10, 2] * r * r) * r
        if vp[11, 1] != 0.0:                # cross modulus terms: + sum_jk H[i, j, k] |nu_k| nu_j
            au, av, ar = abs(ur), abs(vr), abs(r)
            f0 += _cross_row(vp, 12, au, av, ar, ur, vr, r)
            f1 += _cross_row(vp, 15, au, av, ar, ur, vr, r)
            f2 += _cross_row(vp, 18, au, av, ar, ur, vr, r)
        f0 += c * b0 + s * b1               # + J^T b
        f1 += -s * b0 + c * b1
        f2 += b2
        f0 += p1 * r                        # - C(nu_r) nu_r
        f1 -= p0 * r
        f2 -= p1 * ur - p0 * vr
        return (vp[3, 0] * f0 + vp[3, 1] * f1 + vp[3, 2] * f2,
                vp[4, 0] * f0 + vp[4, 1] * f1 + vp[4, 2] * f2,
                vp[5, 0] * f0 + vp[5, 1] * f1 + vp[5, 2] * f2)

    @numba.njit(cache=True, fastmath=False, inline="always")
    def _deriv(vp, x, tau, b0, b1, b2, out):  # pragma: no cover - compiled
        # vessel_derivative
        psi, u, v, r = x[2], x[3], x[4], x[5]
        c, s = np.cos(psi), np.sin(psi)
        out[0] = c * u - s * v          # eta_dot = J(psi) nu
        out[1] = s * u + c * v
        out[2] = r
        out[3], out[4], out[5] = _kinetics(vp, u, v, r, tau[0], tau[1], tau[2], c, s, b0, b1, b2)

    @numba.njit(cache=True, fastmath=False, inline="always")
    def _deriv_sea(vp, x0, x1, x2, x3, x4, x5, t0, t1, t2, b0, b1, b2, wind, wk):  # pragma: no cover - compiled
        # vessel_derivative with a current (on the relative velocity) plus wind_load on the stage state,
        # as a 6-tuple; wk the vessel's sea row of pack_sea
        c, s = np.cos(x2), np.sin(x2)
        if wind:
            # the direction the wind blows towards relative to the bow, to = beta + pi - psi: its cosine and
            # sine by the difference formulas from those of beta + pi (packed once) and of psi
            ct = wk[3] * c + wk[4] * s
            st = wk[4] * c - wk[3] * s
            urw = x3 - wk[2] * ct
            vrw = x4 - wk[2] * st
            # wind_load with q = rho V^2 / 2 and the angle of attack g = -atan2(v_rw, u_rw) taken out:
            # q cos g = rho V u_rw / 2, q sin g = -rho V v_rw / 2, q sin 2g = -rho u_rw v_rw
            vr = np.sqrt(urw * urw + vrw * vrw)
            t0 += wk[5] * vr * urw
            t1 += wk[6] * vr * vrw
            t2 += wk[7] * urw * vrw
        uc = c * wk[0] + s * wk[1]      # nu_c = J^T v_c
        vc = -s * wk[0] + c * wk[1]
        d3, d4, d5 = _kinetics(vp, x3 - uc, x4 - vc, x5, t0, t1, t2, c, s, b0, b1, b2)
        return (c * x3 - s * x4, s * x3 + c * x4, x5,
                d3 + x5 * vc, d4 - x5 * uc, d5)      # + nu_c_dot

    @numba.njit(cache=True, fastmath=False, inline="always")
    def _stage_bias(ep, bgm, i, bi, t, h, bb):  # pragma: no cover - compiled
        # the bias at the three RK4 stage times t, t + h/2, t + h: constant + sinusoid + held Gauss-Markov
        # (no sine evaluated for an axis without a sinusoid: it would add a zero)
        for a in range(3):
            amp = ep[i, 1, a]
            for st in range(3):
                if amp != 0.0:
                    bb[st, a] = ep[i, 0, a] + amp * np.sin(ep[i, 2, a] * (t + 0.5 * h * st) + ep[i, 3, a]) \
                        + bgm[bi, a]
                else:
                    bb[st, a] = ep[i, 0, a] + bgm[bi, a]

    @numba.njit(cache=True, fastmath=False, error_model="numpy")
    def _rk4_plain(vp, ep, x, tau, bgm, t0, h, substeps):  # pragma: no cover - compiled
        n = x.shape[0]
        shared_b = bgm.shape[0] == 1
        out = np.empty_like(x)
        k1, k2, k3, k4 = np.empty(6), np.empty(6), np.empty(6), np.empty(6)
        xs = np.empty(6)
        xi = np.empty(6)
        bb = np.empty((3, 3))
        for i in range(n):
            v, ti, bi = vp[i], tau[i], 0 if shared_b else i
            for j in range(6):
                xi[j] = x[i, j]
            for sidx in range(substeps):
                _stage_bias(ep, bgm, i, bi, t0 + sidx * h, h, bb)
                _deriv(v, xi, ti, bb[0, 0], bb[0, 1], bb[0, 2], k1)
                for j in range(6):
                    xs[j] = xi[j] + 0.5 * h * k1[j]
                _deriv(v, xs, ti, bb[1, 0], bb[1, 1], bb[1, 2], k2)
                for j in range(6):
                    xs[j] = xi[j] + 0.5 * h * k2[j]
                _deriv(v, xs, ti, bb[1, 0], bb[1, 1], bb[1, 2], k3)
                for j in range(6):
                    xs[j] = xi[j] + h * k3[j]
                _deriv(v, xs, ti, bb[2, 0], bb[2, 1], bb[2, 2], k4)
                for j in range(6):
                    xi[j] = xi[j] + (h / 6.0) * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j])
            for j in range(6):
                out[i, j] = xi[j]
        return out

    @numba.njit(cache=True, fastmath=False, error_model="numpy")
    def _rk4_sea(vp, ep, x, tau, bgm, t0, h, substeps, wind, wp):  # pragma: no cover - compiled
        # _rk4_plain with _deriv_sea (a run-time switch inside one derivative halves the speed); the stage
        # states and slopes are tuples (registers), not arrays the compiler must assume alias the parameters
        n = x.shape[0]
        shared_b = bgm.shape[0] == 1
        shared_w = wp.shape[0] == 1
        out = np.empty_like(x)
        bb = np.empty((3, 3))
        hh = 0.5 * h
        h6 = h / 6.0
        for i in range(n):
            v, bi, wk = vp[i], 0 if shared_b else i, wp[0] if shared_w else wp[i]
            ta, tb, tc = tau[i, 0], tau[i, 1], tau[i, 2]
            x0, x1, x2, x3, x4, x5 = x[i, 0], x[i, 1], x[i, 2], x[i, 3], x[i, 4], x[i, 5]
            for sidx in range(substeps):
                _stage_bias(ep, bgm, i, bi, t0 + sidx * h, h, bb)
                k1 = _deriv_sea(v, x0, x1, x2, x3, x4, x5, ta, tb, tc, bb[0, 0], bb[0, 1], bb[0, 2], wind, wk)
                k2 = _deriv_sea(v, x0 + hh * k1[0], x1 + hh * k1[1], x2 + hh * k1[2], x3 + hh * k1[3],
                                x4 + hh * k1[4], x5 + hh * k1[5], ta, tb, tc, bb[1, 0], bb[1, 1], bb[1, 2], wind, wk)
                k3 = _deriv_sea(v, x0 + hh * k2[0], x1 + hh * k2[1], x2 + hh * k2[2], x3 + hh * k2[3],
                                x4 + hh * k2[4], x5 + hh * k2[5], ta, tb, tc, bb[1, 0], bb[1, 1], bb[1, 2], wind, wk)
                k4 = _deriv_sea(v, x0 + h * k3[0], x1 + h * k3[1], x2 + h * k3[2], x3 + h * k3[3],
                                x4 + h * k3[4], x5 + h * k3[5], ta, tb, tc, bb[2, 0], bb[2, 1], bb[2, 2], wind, wk)
                x0 = x0 + h6 * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0])
                x1 = x1 + h6 * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1])
                x2 = x2 + h6 * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2])
                x3 = x3 + h6 * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3])
                x4 = x4 + h6 * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4])
                x5 = x5 + h6 * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5])
            out[i, 0], out[i, 1], out[i, 2], out[i, 3], out[i, 4], out[i, 5] = x0, x1, x2, x3, x4, x5
        return out


#: Rows of :func:`pack_vessel`.
VESSEL_ROWS = 21

#: ``shipdp.environment.wind.AIR_DENSITY`` (kg/m^3), which this layer cannot import (a test checks they agree).
_AIR_DENSITY = 1.224


def pack_vessel(vessel, n: int | None = None) -> np.ndarray:
    """The plant kernel's vessel parameters, (n, 21, 3): rows M, M^-1, D_l, the quadratic and the cubic
    damping, ``[Coriolis on, cross terms present, 0]`` and the cross damping ``H[i, j, :]`` (row
    ``12 + 3 i + j``) (a batch of one spread to ``n`` vessels; default: the vessel's own batch)."""
    m = vessel.mass.shape[0]
    cross = np.asarray(vessel.cross_damping, dtype=float).reshape(m, 9, 3)
    flags = np.zeros((m, 1, 3))
    flags[:, 0, 0] = vessel.coriolis
    flags[:, 0, 1] = np.any(cross != 0.0, axis=(1, 2))
    rows = np.concatenate([vessel.mass, vessel.mass_inv, vessel.linear_damping,
                           np.asarray(vessel.quadratic_damping).reshape(m, 1, 3),
                           np.asarray(vessel.cubic_damping).reshape(m, 1, 3), flags, cross], axis=1)
    return np.ascontiguousarray(np.broadcast_to(rows, (m if n is None else n, VESSEL_ROWS, 3)))


def pack_bias(env, n: int | None = None) -> np.ndarray:
    """The plant kernel's deterministic bias, (n, 4, 3): constant, amplitude, frequency, phase
    (a batch of one spread to ``n`` vessels; default: the environment's own batch)."""
    return pack_rows(env.constant_bias, env.bias_amplitude, env.bias_frequency, env.bias_phase,
                     n=np.shape(env.constant_bias)[0] if n is None else n)


def pack_sea(env, wind_speed, n: int) -> np.ndarray:
    """The plant kernel's sea rows, (N, 8): current north, east (m/s), held wind speed (m/s), the cosine
    and sine of the wind direction plus pi (where the wind blows towards), and the wind load factors
    ``-rho A_F C_X / 2``, ``-rho A_L C_Y / 2``, ``-rho A_L L C_N`` (kg/m, kg/m, kg) of
    :func:`shipdp.environment.wind.wind_load` (zeros without wind)."""
    out = np.zeros((n, 8))
    if env.current is not None:
        out[:, :2] = env.current
    w = env.wind
    if w is not None and wind_speed is not None:
        to = np.asarray(w.direction, dtype=float) + np.pi
        c = np.asarray(w.coefficients, dtype=float)
        out[:, 2], out[:, 3], out[:, 4] = wind_speed, np.cos(to), np.sin(to)
        out[:, 5] = -0.5 * _AIR_DENSITY * c[:, 0] * w.frontal_area
        out[:, 6] = -0.5 * _AIR_DENSITY * c[:, 1] * w.lateral_area
        out[:, 7] = -_AIR_DENSITY * c[:, 2] * w.lateral_area * w.length
    return out


_ZERO_ROW = np.zeros((1, 3))
_ZERO_ROW.flags.writeable = False


def _bias_rows(b_gm, n: int) -> np.ndarray:
    """The held Gauss-Markov bias as the kernel takes it: (N, 3), or one (1, 3) row for all."""
    if type(b_gm) is np.ndarray and b_gm.shape == (n, 3) and b_gm.dtype == _F64:
        return np.ascontiguousarray(b_gm)
    if isinstance(b_gm, float | int) and b_gm == 0:  # no Gauss-Markov part (np.broadcast_to costs 3 us)
        return _ZERO_ROW
    b = np.asarray(b_gm, dtype=float)
    return np.ascontiguousarray(b) if b.shape == (n, 3) else np.full((1, 3), b) if b.ndim == 0 else b.reshape(1, 3)


def rk4_packed(vp: np.ndarray, ep: np.ndarray, x: np.ndarray, tau: np.ndarray, b_gm, t0: float, h: float,
               substeps: int, sea: np.ndarray | None = None, wind: bool = False) -> np.ndarray:
    """:func:`rk4_period` with the parameters packed once (:func:`pack_vessel`, :func:`pack_bias`,
    :func:`pack_sea`; ``sea`` None: no current and no wind), as the loop's stepper calls it."""
    n = x.shape[0]
    if vp.shape[0] != n or ep.shape[0] != n:  # the kernel reads row i of each: a short one is out of bounds
        raise ValueError(f"plant kernel: {n} states but parameters for {vp.shape[0]} vessels and the bias of "
                         f"{ep.shape[0]}")
    args = (vp, ep, np.ascontiguousarray(x), _rows(tau, n), _bias_rows(b_gm, n), float(t0), float(h), int(substeps))
    return _rk4_plain(*args) if sea is None else _rk4_sea(*args, bool(wind), sea)


def rk4_period(vessel, env, x: np.ndarray, tau: np.ndarray, b_gm, t0: float, h: float, substeps: int,
               wind_speed: np.ndarray | None = None) -> np.ndarray:
    """``substeps`` RK4 steps of size ``h`` (s) from ``t0`` with ``tau`` held; compiled.

    Same arguments and result as repeated :func:`shipdp.sim.rk4_step`
    with the environment's deterministic bias plus the held Gauss-Markov
    part ``b_gm`` (N, 3) or 0, and, when ``env`` has them, its current and
    the wind load of :func:`shipdp.environment.wind.wind_load` at the held
    wind speed ``wind_speed`` (N,) m/s.
    """
    n = x.shape[0]
    current, wind = getattr(env, "current", None), getattr(env, "wind", None)
    has_wind = wind is not None and wind_speed is not None
    sea = pack_sea(env, wind_speed, n) if current is not None or has_wind else None
    return rk4_packed(pack_vessel(vessel, n), pack_bias(env, n), x, tau, b_gm, t0, h, substeps, sea, has_wind)


if HAVE_NUMBA:
    @numba.njit(cache=True, fastmath=False, error_model="numpy")
    def _rbf_output_adapt(theta, x, centres, scale, coef, decay):  # pragma: no cover - compiled
        n, na, nn = theta.shape
        nd = x.shape[2]
        nc = centres.shape[0]
        nr = nn // nc  # nodes of the first nd - 1 inputs
        step = centres[1] - centres[0] if nc > 1 else 0.0
        q2 = np.exp(2.0 * scale * step * step)
        fhat = np.empty((n, na))
        sq = np.empty((n, na))
        out = np.empty_like(theta)
        g = np.empty((nd, nc))
        r = np.empty(nr)
        acc = np.empty(nr)
        accq = np.empty(nr)
        for i in range(n):
            for k in range(na):
                for d in range(nd):
                    t0 = x[i, k, d] - centres[0]
                    if nc > 1 and t0 * t0 * scale > -600.0:
                        # uniform grid: g_(j+1) = g_j R Q^j, two exponentials instead of nc
                        g[d, 0] = np.exp(t0 * t0 * scale)
                        ratio = np.exp(scale * step * (step - 2.0 * t0))
                        for j in range(1, nc):
                            g[d, j] = g[d, j - 1] * ratio
                            ratio *= q2
                    else:  # far outside the grid, where the recurrence could under- or overflow
                        for j in range(nc):
                            t = x[i, k, d] - centres[j]
                            g[d, j] = np.exp(t * t * scale)
                # H(X) (40) = g_last[j] * r[q], node j * nr + q: r is the outer product of the
                # first nd - 1 inputs (first input fastest), built in place from block nc-1 down
                r[0] = 1.0
                size = 1
                for d in range(nd - 1):
                    for j in range(nc - 1, -1, -1):
                        gj = g[d, j]
                        for q in range(size):
                            r[j * size + q] = gj * r[q]
                    size *= nc
                if nd == 1:
                    r[0] = 1.0
                a = decay[i, k]
                c = coef[i, k]
                for q in range(nr):
                    acc[q] = 0.0
                    accq[q] = 0.0
                for j in range(nc):
                    gj = g[nd - 1, j]
                    base = j * nr
                    for q in range(nr):
                        hm = gj * r[q]
                        th = theta[i, k, base + q]
                        o = a * th + c * hm  # (47)
                        out[i, k, base + q] = o
                        acc[q] += hm * th  # f_hat = H^T theta with the old weights
                        accq[q] += o * o
                f = 0.0
                fq = 0.0
                for q in range(nr):
                    f += acc[q]
                    fq += accq[q]
                fhat[i, k] = f
                sq[i, k] = fq
        return fhat, out, sq


def rbf_output_adapt(theta: np.ndarray, x: np.ndarray, centres_1d: np.ndarray, basis_width: float,
                     coef: np.ndarray, decay: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Network output ``H^T theta``, the next weights ``decay theta + coef H`` and their
    squared norm per network, in one pass.

    Same result as :meth:`shipdp.controllers.rbf.GaussianGrid.basis`, ``output``
    and the adaptive law (47) of ``RBFNNBackstepping``; ``theta`` (N, A, n^D)
    is not modified. ``x`` (N, A, D) are normalised inputs, ``coef`` and
    ``decay`` (N, A) the law's ``dt r z2`` and ``exp(-2 kappa dt)``.
    """
    return _rbf_output_adapt(np.ascontiguousarray(theta), np.ascontiguousarray(x), np.ascontiguousarray(centres_1d),
                             -0.5 / float(basis_width) ** 2, np.ascontiguousarray(coef), np.ascontiguousarray(decay))


if HAVE_NUMBA:
    @numba.njit(cache=True)
    def _reference_block(p, v, a, tg, w, zt, vmax, nsub, dt, block):  # pragma: no cover - compiled
        rows = p.shape[0]
        out = np.empty((4, block, rows, 3))
        for i in range(rows):
            for ax in range(3):
                pi, vi, ai = p[i, ax], v[i, ax], a[i, ax]
                wi, ki, target, vm = w[i, ax], 2.0 * zt[i, ax] + 1.0, tg[i, ax], vmax[i, ax]
                ns = int(nsub[i, ax])
                h = dt / nsub[i, ax]
                c = h / 6.0
                w3, kw2, kw = wi**3, ki * wi * wi, ki * wi
                for j in range(block):
                    out[0, j, i, ax], out[1, j, i, ax], out[2, j, i, ax], out[3, j, i, ax] = pi, vi, ai, target
                    for _ in range(ns):
                        j1 = w3 * (target - pi) - kw2 * vi - kw * ai
                        p2, v2, a2 = pi + 0.5 * h * vi, vi + 0.5 * h * ai, ai + 0.5 * h * j1
                        j2 = w3 * (target - p2) - kw2 * v2 - kw * a2
                        p3, v3, a3 = pi + 0.5 * h * v2, vi + 0.5 * h * a2, ai + 0.5 * h * j2
                        j3 = w3 * (target - p3) - kw2 * v3 - kw * a3
                        p4, v4, a4 = pi + h * v3, vi + h * a3, ai + h * j3
                        j4 = w3 * (target - p4) - kw2 * v4 - kw * a4
                        pn = pi + c * (vi + 2 * v2 + 2 * v3 + v4)
                        vn = vi + c * (ai + 2 * a2 + 2 * a3 + a4)
                        an = ai + c * (j1 + 2 * j2 + 2 * j3 + j4)
                        if abs(vn) > vm:
                            vn = min(max(vn, -vm), vm)
                            if an * vn > 0:
                                an = 0.0
                        pi, vi, ai = pn, vn, an
                p[i, ax], v[i, ax], a[i, ax] = pi, vi, ai
        return out


def reference_block(params, state, dt: float, nsub: np.ndarray, block: int):
    """``block`` samples of the reference model from ``state``; compiled.

    The same equations as repeated :func:`shipdp.model.reference.reference_step`.
    Returns the four fields of :class:`~shipdp.model.reference.Reference`, each
    (block, N, 3), and the state after the block.
    """
    from .model.reference import Reference
    p, v, a = (np.array(f, dtype=float) for f in state[:3])
    tg = np.ascontiguousarray(state.setpoint, dtype=float)
    w, zt, vmax = (np.ascontiguousarray(np.broadcast_to(getattr(params, f), p.shape), dtype=float)
                   for f in ("natural_frequency", "damping_ratio", "max_velocity"))
    out = _reference_block(p, v, a, tg, w, zt, vmax,
                           np.ascontiguousarray(np.broadcast_to(nsub, p.shape), dtype=float), float(dt), int(block))
    return (out[0], out[1], out[2], out[3]), Reference(p, v, a, tg)


#: Order of the gains in the packed (N, 17, 3) array of :func:`backstepping_step`, then the two
#: per-period leak factors ``exp(-2 kappa dt)`` of (47) and ``exp(-chi dt / 2)`` of (39).
BACKSTEPPING_GAINS = ("lambda1", "lambda2", "z1_weight", "k1", "adaptation_rate", "kappa", "gamma", "chi", "b_m",
                      "robust_width", "membership_width", "deadzone_max", "aux_weight", "velocity_scale", "limit")
(_L1, _L2, _P, _K1, _R, _KAPPA, _GAMMA, _CHI, _BM, _RW, _MW, _DMAX, _W, _VE, _LIM, _DECAY, _LEAK) = range(17)


def pack_backstepping_gains(gains, n: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The gains of ``BacksteppingGains`` as the (N, 17, 3) array and ``mu`` (N,) of :func:`backstepping_step`."""
    rows = [np.broadcast_to(getattr(gains, f), (n, 3)) for f in BACKSTEPPING_GAINS]
    # the leaks as the NumPy step computes them
    rows += [np.broadcast_to(np.exp(-2.0 * dt * gains.kappa), (n, 3)),
             np.broadcast_to(np.exp(-0.5 * gains.chi * dt), (n, 3))]
    return (np.ascontiguousarray(np.stack(rows, axis=1), dtype=float),
            np.ascontiguousarray(np.broadcast_to(gains.mu, (n,)), dtype=float))


if HAVE_NUMBA:
    @numba.njit(cache=True, inline="always")
    def _clip(v, lo, hi):  # pragma: no cover - compiled
        # as np.clip: NaN stays NaN, so the divergence monitor still sees it
        if v < lo:
            return lo
        if v > hi:
            return hi
        return v

    @numba.njit(cache=True, fastmath=False, error_model="numpy")
    def _backstepping_step(eta, nu, r_eta, r_dot, r_ddot, theta, dhat_p, dhat_m, zeta, gk, mu, input_scale,
                           inputs, centres, basis_scale, dt, tanh_robust, smooth, compensate,
                           auxiliary):  # pragma: no cover - compiled
        n = eta.shape[0]
        nd = inputs.shape[0]
        # one array for the (N, 3) results: a single object to hand back to Python
        out = np.zeros((9, n, 3))
        tau0, dp, dm, zeta_new, fhat, theta_sq, z2, u, cs = (out[0], out[1], out[2], out[3], out[4], out[5], out[6],
                                                             out[7], out[8])
        c = cs[:, 0]
        s = cs[:, 1]
        z1 = np.empty((n, 3))
        x = np.empty((n, 3, nd))
        coef = np.empty((n, 3))
        decay = np.empty((n, 3))
        sig = np.empty(8)  # one axis of the signals, in the order of NETWORK_SIGNALS
        ed = np.empty(3)
        for i in range(n):
            ci, si = np.cos(eta[i, 2]), np.sin(eta[i, 2])
            c[i], s[i] = ci, si
            ed[0] = ci * nu[i, 0] - si * nu[i, 1]  # eta_dot = J nu
            ed[1] = si * nu[i, 0] + ci * nu[i, 1]
            ed[2] = nu[i, 2]
            for k in range(3):
                e1 = eta[i, k] - r_eta[i, k]  # (9)
                if k == 2:
                    e1 = (e1 + np.pi) % (2.0 * np.pi) - np.pi
                l1 = gk[i, _L1, k]
                a1 = r_dot[i, k] - l1 * e1  # (13)
                e2 = ed[k] - a1  # (16)
                z1[i, k], z2[i, k] = e1, e2
                sig[0], sig[1], sig[2] = ed[k], a1, r_ddot[i, k] - l1 * (ed[k] - r_dot[i, k])
                sig[3], sig[4], sig[5], sig[6], sig[7] = e1, e2, nu[i, k], r_dot[i, k], r_ddot[i, k]
                for j in range(nd):
                    x[i, k, j] = sig[inputs[j]] / input_scale[i, k, j]  # (42)
                decay[i, k] = gk[i, _DECAY, k]  # (47)
                coef[i, k] = dt * gk[i, _R, k] * e2
        f, theta_new, sq = _rbf_output_adapt(theta, x, centres, basis_scale, coef, decay)  # (43), (47)
        fhat[:] = f
        theta_sq[:] = sq
        dp[:] = dhat_p
        dm[:] = dhat_m
        zeta_new[:] = zeta
        u0 = np.empty(3)
        w = np.empty(3)
        xp = np.empty(3)
        for i in range(n):
            ci, si = c[i], s[i]
            for k in range(3):
                e2 = z2[i, k]
                if tanh_robust:  # (38)
                    rk = -gk[i, _BM, k] * np.tanh(e2 / gk[i, _RW, k])
                else:
                    rk = -gk[i, _BM, k] * np.sign(e2)
                u0[k] = rk - gk[i, _L2, k] * (e2 - zeta[i, k]) - gk[i, _P, k] * z1[i, k] - fhat[i, k]  # (25)
            w[0] = ci * u0[0] + si * u0[1]  # J^T u0
            w[1] = -si * u0[0] + ci * u0[1]
            w[2] = u0[2]
            for k in range(3):
                uk = w[k]
                if compensate:  # (33), (35)
                    if smooth:
                        xp[k] = 0.5 + 0.5 * np.tanh(w[k] / gk[i, _MW, k])
                    else:
                        xp[k] = 1.0 if w[k] >= 0.0 else 0.0
                    uk = w[k] + dhat_p[i, k] * xp[k] - dhat_m[i, k] * (1.0 - xp[k])
                u[i, k] = uk
                tau0[i, k] = _clip(uk, -gk[i, _LIM, k], gk[i, _LIM, k])  # (5)
            if compensate:  # (39) on e_b = J^T z2, with projection
                eb0 = ci * z2[i, 0] + si * z2[i, 1]
                eb1 = -si * z2[i, 0] + ci * z2[i, 1]
                eb2 = z2[i, 2]
                for k in range(3):
                    eb = eb0 if k == 0 else (eb1 if k == 1 else eb2)
                    leak = gk[i, _LEAK, k]
                    ge = (dt * gk[i, _GAMMA, k]) * eb
                    dp[i, k] = _clip(leak * dhat_p[i, k] - ge * xp[k], 0.0, gk[i, _DMAX, k])
                    dm[i, k] = _clip(leak * dhat_m[i, k] + ge * (1.0 - xp[k]), 0.0, gk[i, _DMAX, k])
            if auxiliary:  # (19) with du = J (tau0 - u), fixes 2-4 of the backstepping module
                d0, d1 = tau0[i, 0] - u[i, 0], tau0[i, 1] - u[i, 1]
                du0, du1, du2 = ci * d0 - si * d1, si * d0 + ci * d1, tau0[i, 2] - u[i, 2]
                zn = 0.0
                energy = 0.0
                dz = 0.0
                dq = 0.0
                for k in range(3):
                    duk = du0 if k == 0 else (du1 if k == 1 else du2)
                    zk = zeta[i, k]
                    zv = zk / gk[i, _VE, k]
                    zn += zv * zv
                    energy += gk[i, _W, k] * zk * zk
                    dz += z2[i, k] * duk
                    dq += duk * duk / (2.0 * gk[i, _K1, k] * gk[i, _W, k])
                gain = (abs(dz) + dq) / energy if zn >= mu[i] * mu[i] else 0.0
                for k in range(3):
                    duk = du0 if k == 0 else (du1 if k == 1 else du2)
                    zeta_new[i, k] = (zeta[i, k] + dt * duk / gk[i, _W, k]) / (1.0 + dt * (gk[i, _K1, k] + gain))
        return out, theta_new


def backstepping_step(theta, dhat_plus, dhat_minus, zeta, gains_packed, mu, input_scale, inputs, centres_1d,
                      basis_width: float, dt: float, eta, nu, ref_eta, ref_eta_dot, ref_eta_ddot, *,
                      robust_tanh: bool, smooth: bool, compensate: bool, auxiliary: bool) -> tuple:
    """One period of ``RBFNNBackstepping`` for N vessels in one compiled pass.

    The same equations as ``Backstepping.step`` with the network estimate of
    ``RBFNNBackstepping._estimate``. ``gains_packed`` (N, 17, 3) and ``mu`` (N,) are
    from :func:`pack_backstepping_gains` with the same ``dt``; ``inputs`` (D,) int the
    network signals as indices into ``NETWORK_SIGNALS``. Returns ``tau0, theta,
    theta_sq, dhat_plus, dhat_minus, zeta, fhat, z2, u, cos psi, sin psi`` (the (N, 3)
    ones rows of one array); no argument is modified.
    """
    c = np.ascontiguousarray
    out, theta = _backstepping_step(c(eta, dtype=float), c(nu, dtype=float), c(ref_eta, dtype=float),
                                    c(ref_eta_dot, dtype=float), c(ref_eta_ddot, dtype=float), theta, dhat_plus,
                                    dhat_minus, zeta, gains_packed, mu, input_scale, inputs, centres_1d,
                                    -0.5 / float(basis_width) ** 2, float(dt), robust_tanh, smooth, compensate,
                                    auxiliary)
    tau0, dp, dm, zeta, fhat, theta_sq, z2, u, cs = out
    return tau0, theta, theta_sq, dp, dm, zeta, fhat, z2, u, cs[:, 0], cs[:, 1]


# -- small per-period operations of the loop -------------------------------------------------------

if HAVE_NUMBA:
    @numba.njit(cache=True, inline="always")
    def _wrap(a):  # pragma: no cover - compiled
        # wrap_angle, (a + pi) mod 2 pi - pi, with Python's (and numpy's) remainder, from fmod, taken only
        # beyond (-2 pi, 4 pi) (an fmod costs some 10 ns, and the compiler evaluates it whatever the branch);
        # within, the remainder is w itself, w - 2 pi (exact: Sterbenz) or, fmod(w) being w < 0, w + 2 pi
        w = a + np.pi
        tp = 2.0 * np.pi
        if 0.0 <= w < tp:
            pass
        elif tp <= w < 2.0 * tp:
            w = w - tp
        elif -tp < w < 0.0:
            w = w + tp
        else:
            w = w % tp
        return w - np.pi

    @numba.njit(cache=True, fastmath=False, error_model="numpy")
    def _pid_step(eta, nu, r_eta, r_dot, ff, integral, gk, dt):  # pragma: no cover - compiled
        # gk (N, 5, 3): kp, kd, ki, tt, limit (see pack_rows); ff (N, 3), or (1, 3) shared; per vessel in
        # scalars (registers)
        n = eta.shape[0]
        shared_ff = ff.shape[0] == 1
        tau = np.empty((n, 3))
        new = np.empty((n, 3))
        for i in range(n):
            g = gk[i]
            c, s = np.cos(eta[i, 2]), np.sin(eta[i, 2])
            e0 = eta[i, 0] - r_eta[i, 0]
            e1 = eta[i, 1] - r_eta[i, 1]
            e2 = _wrap(eta[i, 2] - r_eta[i, 2])
            ed0 = c * nu[i, 0] - s * nu[i, 1] - r_dot[i, 0]   # J nu - eta_ref_dot
            ed1 = s * nu[i, 0] + c * nu[i, 1] - r_dot[i, 1]
            ed2 = nu[i, 2] - r_dot[i, 2]
            u0 = -g[0, 0] * e0 - g[1, 0] * ed0 - g[2, 0] * integral[i, 0]
            u1 = -g[0, 1] * e1 - g[1, 1] * ed1 - g[2, 1] * integral[i, 1]
            u2 = -g[0, 2] * e2 - g[1, 2] * ed2 - g[2, 2] * integral[i, 2]
            f = 0 if shared_ff else i
            v0 = c * u0 + s * u1 + ff[f, 0]                   # J^T ue + tau_ff
            v1 = -s * u0 + c * u1 + ff[f, 1]
            v2 = u2 + ff[f, 2]
            t0, t1, t2 = _clip(v0, -g[4, 0], g[4, 0]), _clip(v1, -g[4, 1], g[4, 1]), _clip(v2, -g[4, 2], g[4, 2])
            tau[i, 0], tau[i, 1], tau[i, 2] = t0, t1, t2
            d0, d1, d2 = t0 - v0, t1 - v1, t2 - v2
            d0, d1 = c * d0 - s * d1, s * d0 + c * d1         # J (tau - tau_unsat)
            new[i, 0] = integral[i, 0] + dt * (e0 - (d0 / (g[2, 0] * g[3, 0]) if g[2, 0] > 0 else 0.0))
            new[i, 1] = integral[i, 1] + dt * (e1 - (d1 / (g[2, 1] * g[3, 1]) if g[2, 1] > 0 else 0.0))
            new[i, 2] = integral[i, 2] + dt * (e2 - (d2 / (g[2, 2] * g[3, 2]) if g[2, 2] > 0 else 0.0))
        return tau, new

    @numba.njit(cache=True, fastmath=False, error_model="numpy")
    def _box_actuator(cmd, packed, deadzone_on):  # pragma: no cover - compiled
        # packed (N, 3, 3): d_plus, d_minus, limit
        n = cmd.shape[0]
        out = np.empty((n, 3))
        for i in range(n):
            for k in range(3):
                v = cmd[i, k]
                if deadzone_on:
                    v = v - _clip(v, -packed[i, 1, k], packed[i, 0, k])
                out[i, k] = _clip(v, -packed[i, 2, k], packed[i, 2, k])
        return out

    @numba.njit(cache=True)
    def _within(x, bounds, cmd, diags):  # pragma: no cover - compiled
        for i in range(x.shape[0]):
            for j in range(x.shape[1]):
                if not abs(x[i, j]) <= bounds[j]:
                    return False
        total = 0.0  # finite only if every term is
        for v in cmd.flat:
            total += v
        for d in diags:
            for v in d.flat:
                total += v
        return np.isfinite(total)


_F64 = np.dtype(np.float64)


def _rows(a, n: int) -> np.ndarray:
    """``a`` as a float (n, 3) array: as it is when it is one (of any memory layout, such as the
    reference shared by a batch, broadcast with a zero stride), else broadcast and copied (one row
    or a 3-vector; the kernels index every row, so a shared row must be spread before they see it)."""
    if type(a) is np.ndarray and a.shape == (n, 3) and a.dtype == _F64:
        return a
    return np.ascontiguousarray(np.broadcast_to(np.asarray(a, dtype=float), (n, 3)))


def pack_rows(*arrays, n: int) -> np.ndarray:
    """Stack per-axis parameters, each (n, 3) or one row, into one C-contiguous (n, k, 3) array: a
    kernel's every argument costs a type dispatch, so its fixed parameters travel as one."""
    return np.ascontiguousarray(np.stack([np.broadcast_to(np.asarray(a, dtype=float), (n, 3)) for a in arrays],
                                         axis=1))


def pid_step(eta, nu, ref_eta, ref_eta_dot, feedforward, integral, gains_packed, dt: float):
    """One period of :class:`shipdp.controllers.pid.PID` for N vessels, compiled.

    The same equations as ``PID.step``, with ``gains_packed = pack_rows(kp, kd, ki, tt, limit, n=N)``
    and the feed-forward ``tau_ff`` passed in, (N, 3) or one (1, 3) row for all (zeros without
    it). Returns the saturated command and the new integral state, each (N, 3).
    """
    n = gains_packed.shape[0]
    ff = feedforward if type(feedforward) is np.ndarray and feedforward.shape == (1, 3) else _rows(feedforward, n)
    return _pid_step(_rows(eta, n), _rows(nu, n), _rows(ref_eta, n), _rows(ref_eta_dot, n), ff,
                     _rows(integral, n), gains_packed, float(dt))


def box_actuator(cmd, packed: np.ndarray, deadzone_on: bool) -> np.ndarray:
    """:func:`shipdp.actuation.actuator.actuator_output` (dead-zone (26)-(28), then saturation (5)), compiled, with
    ``packed = pack_rows(deadzone_plus, deadzone_minus, limit, n=N)``; (N, 3)."""
    return _box_actuator(_rows(cmd, packed.shape[0]), packed, bool(deadzone_on))


def within(x: np.ndarray, bounds: np.ndarray, cmd: np.ndarray, diags: tuple) -> bool:
    """True when every ``|x[:, j]| <= bounds[j]`` and every entry of ``cmd`` and of the arrays of
    ``diags`` is finite; compiled. ``diags`` must be a tuple of arrays of one type (dtype,
    dimensions and layout); numba's TypingError otherwise."""
    return bool(_within(x, bounds, np.ascontiguousarray(cmd, dtype=float), diags))


# -- the sea's random processes, one period (shipdp.sim.disturbance) ----------------------------------

def pack_waves(waves) -> np.ndarray:
    """The sea kernels' wave rows, (N, 11): peak frequency (rad/s), direction (rad), Hs (m), the
    response gains (m/m, m/m, rad/m), the drift coefficients (N/m^2, N/m^2, N m/m^2), and the cosine and
    sine of the direction."""
    d = np.asarray(waves.direction, dtype=float)[:, None]
    return np.ascontiguousarray(np.concatenate(
        [waves.peak_frequency[:, None], d, waves.significant_height[:, None],
         waves.response_gain, waves.drift_coefficient, np.cos(d), np.sin(d)], axis=1), dtype=float)


if HAVE_NUMBA:
    @numba.njit(cache=True, fastmath=False, error_model="numpy")
    def _sea_sample(b, x, xi, wp, gust, mean, waves, gusts):  # pragma: no cover - compiled
        # EnvironmentProcess.sample: bias + wave_drift, wave_pose, wind_speed
        n = x.shape[0]
        shared_b = b.shape[0] == 1
        bias = np.empty((n, 3))
        eta = np.zeros((n, 3))
        speed = np.empty(mean.shape[0])
        body = np.empty(3)
        dirf = np.empty(3)
        for i in range(n):
            bi = 0 if shared_b else i
            for a in range(3):
                bias[i, a] = b[bi, a]
            if waves:
                psi = x[i, 2]
                c, s = np.cos(psi), np.sin(psi)
                # the angle of encounter br = direction - psi: its cosine and sine by the difference formulas
                # from those of the direction (packed once) and of psi, and sin 2 br = 2 sin br cos br
                cb = wp[i, 9] * c + wp[i, 10] * s
                sb = wp[i, 10] * c - wp[i, 9] * s
                dirf[0], dirf[1], dirf[2] = cb, sb, 2.0 * sb * cb
                hs = wp[i, 2]
                m0 = hs * hs / 16.0
                for a in range(3):  # wave_drift: the squared envelope over its mean
                    env = xi[i, a, 1] ** 2 + (wp[i, 0] * xi[i, a, 0]) ** 2
                    e = env / (2.0 * m0) if m0 > 0 else 0.0
                    body[a] = -wp[i, 6 + a] * dirf[a] * (hs * hs) * e
                bias[i, 0] += c * body[0] - s * body[1]
                bias[i, 1] += s * body[0] + c * body[1]
                bias[i, 2] += body[2]
                for a in range(3):  # wave_pose
                    body[a] = wp[i, 3 + a] * abs(dirf[a]) * xi[i, a, 1]
                eta[i, 0] = c * body[0] - s * body[1]
                eta[i, 1] = s * body[0] + c * body[1]
                eta[i, 2] = body[2]
        for i in range(speed.shape[0]):
            g = 0.0
            if gusts:
                for k in range(gust.shape[1]):
                    g += gust[i, k]
            speed[i] = max(mean[i] + g, 0.0)
        return bias, eta, speed

    @numba.njit(cache=True, fastmath=False, error_model="numpy")
    def _sea_advance(b, ga, gq, gn, xi, phi, chol, wn, g, ka, kq, kn):  # pragma: no cover - compiled
        # EnvironmentProcess.advance: gauss_markov_step, wave_step, gust_step (each skipped when empty)
        bo = np.empty_like(b)
        for i in range(b.shape[0]):
            for a in range(b.shape[1]):
                bo[i, a] = ga[i, a] * b[i, a] + gq[i, a] * gn[i, a]
        xo = np.empty_like(xi)
        for i in range(xi.shape[0]):
            for a in range(3):
                for r in range(2):
                    xo[i, a, r] = (phi[i, r, 0] * xi[i, a, 0] + phi[i, r, 1] * xi[i, a, 1]) \
                        + (chol[i, r, 0] * wn[i, 2 * a] + chol[i, r, 1] * wn[i, 2 * a + 1])
        go = np.empty_like(g)
        for i in range(g.shape[0]):
            for k in range(g.shape[1]):
                go[i, k] = ka[i, k] * g[i, k] + kq[i, k] * kn[i, k]
        return bo, xo, go


def sea_sample(b, x, xi, wave_rows, gust, mean_speed):
    """:meth:`shipdp.sim.disturbance.EnvironmentProcess.sample` in one compiled pass: the bias
    ``b`` (N or 1, 3) plus the wave drift, the wave pose and the wind speed (``xi`` None: no waves;
    ``gust`` None: no gusts; ``mean_speed`` None: no wind). Returns (bias, eta_wave, speed)."""
    n = x.shape[0]
    waves = xi is not None
    gusts = gust is not None
    bias, eta, speed = _sea_sample(
        _bias_rows(b, n), np.ascontiguousarray(x, dtype=float), xi if waves else _EMPTY3,
        wave_rows if waves else _EMPTY2, gust if gusts else _EMPTY2,
        mean_speed if mean_speed is not None else _EMPTY1, waves, gusts)
    return bias, eta, (speed if mean_speed is not None else None)


def sea_advance(b, gm, xi, wave_step, gust, gust_step):
    """:meth:`shipdp.sim.disturbance.EnvironmentProcess.advance` in one compiled pass. ``gm``,
    ``wave_step`` and ``gust_step`` are ``(a, q, normals)`` of each process's exact update (None:
    no such process). Returns the new (b, xi, gust); a process left out comes back as it went in."""
    e2, e3 = _EMPTY2, _EMPTY3
    ga, gq, gn = gm if gm is not None else (e2, e2, e2)
    phi, chol, wn = wave_step if wave_step is not None else (e3, e3, e2)
    ka, kq, kn = gust_step if gust_step is not None else (e2, e2, e2)
    bo, xo, go = _sea_advance(b if gm is not None else e2, ga, gq, gn, xi if wave_step is not None else e3, phi,
                              chol, wn, gust if gust_step is not None else e2, ka, kq, kn)
    return (bo if gm is not None else b, xo if wave_step is not None else xi, go if gust_step is not None else gust)


# stand-ins for a process that is absent (size 0: the kernels' loops skip them; writable, as the
# real arguments are, so that the kernels compile once)
_EMPTY1 = np.zeros(0)
_EMPTY2 = np.zeros((0, 0))
_EMPTY3 = np.zeros((0, 3, 2))
