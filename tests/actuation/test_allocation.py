"""Thrust allocation: exactness on attainable demands, limits and rates, cost, and unattainable demands."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import lsq_linear, minimize

from shipdp import _accel
from shipdp.actuation import allocation as al
from shipdp.actuation.allocation import AllocationState, PseudoInverseAllocation, QPAllocation, box_qp, turn_bounds
from shipdp.actuation.thrusters import ThrusterParams, attainable_limits, configuration_matrix

L = 76.2
NAN_SECTORS = np.full((6, 1, 2), np.nan)


def supply(n: int = 1) -> ThrusterParams:
    """The supply vessel's published layout (MSS SIMsupply.m): 4 tunnels, 2 main propellers."""
    return ThrusterParams(names=("b1", "b2", "s1", "s2", "ms", "mp"), kind=[0] * 6,
                          x=[30.0, 22.0, -22.0, -30.0, -L / 2, -L / 2], y=[0.0, 0.0, 0.0, 0.0, 8.0, -8.0],
                          angle=[np.pi / 2] * 4 + [0.0, 0.0], max_thrust=[2e5] * 4 + [7.9872e5] * 2,
                          min_thrust=[-2e5] * 4 + [-7.9872e5] * 2, turn_rate=np.inf, deadzone_plus=0.0,
                          deadzone_minus=0.0, time_constant=0.0, weight=1.0, forbidden=NAN_SECTORS).broadcast(n)


def azimuth_layout(n: int = 1, forbidden=None) -> ThrusterParams:
    """Two aft azimuths (forward thrust only) and a bow tunnel."""
    fb = np.full((3, 1, 2), np.nan) if forbidden is None else forbidden
    return ThrusterParams(names=("az-s", "az-p", "bow"), kind=[1, 1, 0], x=[-30.0, -30.0, 30.0], y=[5.0, -5.0, 0.0],
                          angle=[0.3, -0.3, np.pi / 2], max_thrust=[3e5, 3e5, 1.5e5], min_thrust=[0.0, 0.0, -1.5e5],
                          turn_rate=np.radians(10.0), deadzone_plus=0.0, deadzone_minus=0.0, time_constant=0.0,
                          weight=1.0, forbidden=fb).broadcast(n)


def test_attainable_limits_of_the_supply_vessel_by_hand():
    lim = attainable_limits(supply())[0]
    assert lim[0] == pytest.approx(2 * 7.9872e5, rel=1e-9)          # both mains ahead
    assert lim[1] == pytest.approx(4 * 2e5, rel=1e-9)               # all tunnels; mains cannot push sideways
    # yaw: tunnels at +-30, +-22 m, mains differential at +-8 m
    assert lim[2] == pytest.approx(2e5 * (30 + 22 + 22 + 30) + 2 * 8 * 7.9872e5, rel=1e-9)


@pytest.mark.parametrize("cls", [QPAllocation, PseudoInverseAllocation])
def test_attainable_demands_are_reproduced_to_1e6(cls):
    n = 400
    p = supply(n)
    rng = np.random.default_rng(1)
    f_true = rng.uniform(-1.0, 1.0, (n, 6)) * p.max_thrust        # any thrusts within the limits
    tau = np.einsum("nij,nj->ni", configuration_matrix(p, p.angle), f_true)
    lim = attainable_limits(p)
    alloc = cls(p, lim)
    res, _ = alloc.allocate(alloc.init(n), tau, 0.1)
    rel = np.abs(res.force - tau) / np.maximum(np.abs(tau), lim)
    assert rel.max() < 1e-6
    assert res.attainable.all()


def test_azimuth_demands_within_reach_are_reproduced():
    n = 200
    p = azimuth_layout(n)
    dt = 0.1
    rng = np.random.default_rng(2)
    lo, hi = turn_bounds(p, p.angle, dt)
    ang = p.angle + rng.uniform(0.0, 1.0, (n, 3)) * (hi - lo) + lo
    f_true = rng.uniform(0.2, 1.0, (n, 3)) * p.max_thrust
    tau = np.einsum("nij,nj->ni", configuration_matrix(p, ang), f_true)
    lim = attainable_limits(p)
    alloc = QPAllocation(p, lim, iterations=6)
    st = alloc.init(n)
    st = st._replace(thrust=f_true * rng.uniform(0.5, 1.5, (n, 3)))  # a previous period near the answer
    res, _ = alloc.allocate(st, tau, dt)
    rel = np.abs(res.force - tau) / np.maximum(np.abs(tau), lim)
    assert rel.max() < 1e-6


@pytest.mark.parametrize("cls", [QPAllocation, PseudoInverseAllocation])
def test_limits_rates_and_sectors_never_exceeded(cls):
    n, dt = 100, 0.2
    sectors = np.full((3, 1, 2), np.nan)
    sectors[0, 0] = np.radians([60.0, 120.0])      # starboard azimuth may not point at the hull
    p = azimuth_layout(n, sectors)
    lim = attainable_limits(p)
    alloc = cls(p, lim)
    st = alloc.init(n)
    rng = np.random.default_rng(3)
    prev = st.angle
    for _ in range(150):
        tau = rng.normal(size=(n, 3)) * lim * rng.choice([0.3, 3.0])  # some attainable, some far beyond
        res, st = alloc.allocate(st, tau, dt)
        assert np.all(res.thrust <= p.max_thrust + 1e-9) and np.all(res.thrust >= p.min_thrust - 1e-9)
        turn = np.abs(res.angle - prev)
        assert np.all(turn[:, :2] <= p.turn_rate[:, :2] * dt * (1 + 1e-9) + 1e-12)
        assert np.all(res.angle[:, 2] == p.angle[:, 2])                      # the tunnel never turns
        rel = np.mod(np.degrees(res.angle[:, 0]) - 60.0, 360.0)
        assert not np.any((rel > 1e-9) & (rel < 60.0 - 1e-9))                  # never inside (60, 120) deg
        prev = res.angle


def test_qp_thrust_cost_is_at_most_the_pseudo_inverse_one():
    n = 300
    p = supply(n)
    rng = np.random.default_rng(4)
    f_true = rng.uniform(-1.0, 1.0, (n, 6)) * p.max_thrust
    tau = np.einsum("nij,nj->ni", configuration_matrix(p, p.angle), f_true)
    lim = attainable_limits(p)
    qp, pi = QPAllocation(p, lim), PseudoInverseAllocation(p, lim)
    rq, _ = qp.allocate(qp.init(n), tau, 0.1)
    rp, _ = pi.allocate(pi.init(n), tau, 0.1)
    s = np.maximum(p.max_thrust, -p.min_thrust)
    cost_q = ((rq.thrust / s) ** 2).sum(axis=1)
    cost_p = ((rp.thrust / s) ** 2).sum(axis=1)
    assert np.all(cost_q <= cost_p * (1 + 1e-6))


def test_unattainable_demand_gives_the_best_attainable_force_and_raises_the_flag():
    p = supply(3)
    lim = attainable_limits(p)
    tau = np.array([[3.0, 0.1, 0.0], [0.2, 2.0, 0.5], [0.0, 0.0, 1.5]]) * lim   # beyond the attainable set
    qp = QPAllocation(p, lim)
    res, _ = qp.allocate(qp.init(3), tau, 0.1)
    assert not res.attainable.any()
    # independent reference: the bounded least-squares force error in the same per-unit scaling
    s = np.maximum(p.max_thrust, -p.min_thrust)
    for i in range(3):
        a = configuration_matrix(p, p.angle)[i] * s[i] / lim[i][:, None]
        ref = lsq_linear(a, tau[i] / lim[i], bounds=(p.min_thrust[i] / s[i], p.max_thrust[i] / s[i]),
                         tol=1e-12).x
        best = a @ ref * lim[i]
        assert np.allclose(res.force[i], best, rtol=0, atol=1e-4 * lim[i].max())
    # and an attainable one does not raise it
    res2, _ = qp.allocate(qp.init(3), 0.5 * tau / np.abs(tau / lim).max(axis=1, keepdims=True), 0.1)
    assert res2.attainable.all()


@pytest.mark.parametrize("compiled", [True, False])
def test_box_qp_matches_an_independent_solver(compiled, monkeypatch):
    if not compiled:
        monkeypatch.setattr(al._accel, "enabled", lambda: False)
    elif not _accel.HAVE_NUMBA:
        pytest.fail("numba is a core dependency")
    rng = np.random.default_rng(5)
    n, k = 40, 7
    a = rng.normal(size=(n, k, k))
    h = a @ np.swapaxes(a, 1, 2) + 0.1 * np.eye(k)
    g = rng.normal(size=(n, k)) * 3
    lo, hi = -rng.uniform(0.1, 1.0, (n, k)), rng.uniform(0.1, 1.0, (n, k))
    x, act = box_qp(h, g, lo, hi)
    for i in range(n):
        hi_, gi = h[i], g[i]
        ref = minimize(lambda z, hh=hi_, gg=gi: 0.5 * z @ hh @ z + gg @ z, np.zeros(k),
                       jac=lambda z, hh=hi_, gg=gi: hh @ z + gg, bounds=list(zip(lo[i], hi[i])), method="L-BFGS-B",
                       options={"ftol": 1e-15, "gtol": 1e-12})
        assert np.allclose(x[i], ref.x, atol=1e-5)
    assert act.dtype == np.int8


def test_compiled_sequential_qp_equals_the_numpy_path(monkeypatch):
    n, dt = 40, 0.2
    sectors = np.full((3, 1, 2), np.nan)
    sectors[0, 0] = np.radians([60.0, 120.0])
    p = azimuth_layout(n, sectors)
    lim = attainable_limits(p)
    rng = np.random.default_rng(11)
    taus = [rng.normal(size=(n, 3)) * lim * rng.choice([0.2, 2.0]) for _ in range(25)]

    def run():
        alloc = QPAllocation(p, lim)
        st = alloc.init(n)
        out = []
        for tau in taus:
            res, st = alloc.allocate(st, tau, dt)
            out.append(res)
        return out

    compiled = run()
    monkeypatch.setattr(al._accel, "enabled", lambda: False)
    plain = run()
    for c, q in zip(compiled, plain):
        assert np.allclose(c.thrust, q.thrust, rtol=0, atol=1e-6 * 3e5)
        assert np.allclose(c.angle, q.angle, rtol=0, atol=1e-7)     # round-off of a different summation order
        assert np.array_equal(c.attainable, q.attainable)


def _objective(p, lim, q_s, q_a, angle0, fs, turn, tau):
    """The residuals of the allocation problem in the module docstring's per-unit form, written out here
    (the layout's weights are equal, so the unit weights are 1)."""
    ang = angle0.copy()
    ang[:2] += turn
    s = np.maximum(p.max_thrust[0], -p.min_thrust[0])
    t = configuration_matrix(p.take(0), ang[None])[0]
    res = (tau - t @ (fs * s)) / lim
    return np.concatenate([fs, np.sqrt(q_a) * turn, np.sqrt(q_s) * res])


@pytest.mark.parametrize("slack_weight", [1.0e8, 1.0e4])
def test_converged_sequential_qp_is_the_optimum_of_an_independent_nonlinear_solve(slack_weight):
    """The SQP, run until its stop rule, against scipy's bounded least squares (trust-region reflective) on
    the same nonlinear problem: thrusts and angles, weights, ranges and turn bounds, from the same start."""
    from scipy.optimize import least_squares

    n, dt = 30, 0.5
    p = azimuth_layout(n)
    lim = attainable_limits(p)
    rng = np.random.default_rng(21)
    tau = rng.normal(size=(n, 3)) * lim * rng.choice([0.3, 0.8, 2.0], (n, 1))     # attainable and beyond
    alloc = QPAllocation(p, lim, slack_weight=slack_weight, iterations=60)
    st = alloc.init(n)._replace(thrust=rng.uniform(0.05, 0.6, (n, 3)) * p.max_thrust,
                                angle=p.angle + rng.uniform(-0.5, 0.5, (n, 3)) * [1, 1, 0])
    thrust, angle, _, iters = alloc._solve(st, tau, dt)
    # the rule stops nearly every vessel; the undamped iteration can cycle between two angles of a
    # saturated azimuth when the demand is far beyond reach (then the cap ends it)
    stopped = np.flatnonzero(iters < 60)
    assert stopped.size >= 0.9 * n
    lo_t, hi_t = turn_bounds(p, st.angle, dt)
    s = np.maximum(p.max_thrust, -p.min_thrust)
    for i in stopped:
        pi = p.take(i)
        def fun(z, i=i, pi=pi):
            return _objective(pi, lim[i], slack_weight, alloc.turn_weight, st.angle[i], z[:3], z[3:], tau[i])
        lo = np.concatenate([p.min_thrust[i] / s[i], lo_t[i, :2]])
        hi = np.concatenate([p.max_thrust[i] / s[i], hi_t[i, :2]])
        z0 = np.clip(np.concatenate([st.thrust[i] / s[i], [0.0, 0.0]]), lo, hi)
        ref = least_squares(fun, z0, bounds=(lo, hi), method="trf", xtol=1e-15, ftol=1e-15, gtol=1e-15)
        ours = np.concatenate([thrust[i] / s[i], angle[i, :2] - st.angle[i, :2]])
        # an idle azimuth is linearised at 10 % thrust by design, so that it can turn: where it points then
        # costs only the small turn term, which the comparison leaves out (its angle and its turn cost)
        busy = np.concatenate([[True] * 3, thrust[i, :2] > 0.01 * p.max_thrust[i, :2]])
        keep = np.concatenate([busy, [True] * 3])
        j_ours, j_ref = 0.5 * np.sum(fun(ours)[keep] ** 2), 0.5 * np.sum(fun(ref.x)[keep] ** 2)
        assert j_ours <= j_ref * (1 + 1e-7) + 1e-12                   # no worse than the reference optimum
        assert np.allclose(ours[busy], ref.x[busy], rtol=0, atol=1e-4)


def _sqp_case(n, seed):
    sectors = np.full((3, 1, 2), np.nan)
    sectors[0, 0] = np.radians([60.0, 120.0])
    p = azimuth_layout(n, sectors)
    lim = attainable_limits(p)
    rng = np.random.default_rng(seed)
    alloc = QPAllocation(p, lim, iterations=8)
    st = alloc.init(n)._replace(thrust=rng.uniform(0.0, 0.6, (n, 3)) * p.max_thrust,
                                angle=p.angle + rng.uniform(-1.0, 1.0, (n, 3)) * [1, 1, 0])
    return alloc, st, rng.normal(size=(n, 3)) * lim * rng.choice([0.2, 0.7, 2.0], (n, 1))


def test_both_paths_stop_each_vessel_after_the_same_iterations(monkeypatch):
    alloc, st, tau = _sqp_case(60, 12)
    compiled = alloc._solve(st, tau, 0.2)
    monkeypatch.setattr(al._accel, "enabled", lambda: False)
    plain = alloc._solve(st, tau, 0.2)
    assert np.array_equal(compiled[3], plain[3])
    assert 1 < compiled[3].min() and compiled[3].min() < compiled[3].max() <= 8    # the rule stops some early
    assert np.allclose(compiled[0], plain[0], rtol=0, atol=1e-6 * 3e5)
    assert np.allclose(compiled[1], plain[1], rtol=0, atol=1e-7)


@pytest.mark.parametrize("compiled", [True, False])
def test_a_vessel_allocates_the_same_bits_alone_as_in_a_batch(compiled, monkeypatch):
    if not compiled:
        monkeypatch.setattr(al._accel, "enabled", lambda: False)
    alloc, st, tau = _sqp_case(25, 13)
    whole = alloc._solve(st, tau, 0.2)
    for i in (0, 7, 24):
        one = QPAllocation(alloc.params.take(i), alloc.scale[i:i + 1], iterations=8)
        sub = AllocationState(st.angle[i:i + 1], st.thrust[i:i + 1], st.active[i:i + 1])
        alone = one._solve(sub, tau[i:i + 1], 0.2)
        for w, a in zip(whole, alone):
            assert np.array_equal(w[i:i + 1], a)


@pytest.mark.skipif(not _accel.HAVE_NUMBA, reason="compiled helpers")
def test_turn_trigonometry_and_angle_modulo_equal_numpy_to_round_off():
    from shipdp.actuation.allocation import _cos_sin_turn
    from shipdp.actuation.system import _mod_two_pi

    for t in np.concatenate([np.linspace(-0.25, 0.25, 2001), [-3.0, -0.2500001, 0.2500001, 1.0, 7.0]]):
        c, s = _cos_sin_turn(t)
        assert abs(c - np.cos(t)) <= 2.3e-16 and abs(s - np.sin(t)) <= 2.3e-16
    for a in np.concatenate([np.linspace(-20.0, 20.0, 4001), [0.0, -1e-300, 2 * np.pi]]):
        r = _mod_two_pi(a)
        assert 0.0 <= r <= 2 * np.pi
        assert abs(r - np.mod(a, 2 * np.pi)) <= 1e-14 or abs(abs(r - np.mod(a, 2 * np.pi)) - 2 * np.pi) <= 1e-14
