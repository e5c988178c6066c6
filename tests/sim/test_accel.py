"""The optional numba kernels compute the same numbers as the readable NumPy code."""

from __future__ import annotations

import numpy as np
import pytest

from shipdp import _accel
from shipdp.actuation.actuator import ActuatorParams
from shipdp.controllers import PID
from shipdp.environment import EnvironmentParams, deterministic_bias
from shipdp.model.reference import ReferenceParams
from shipdp.model.vessel import VesselParams, vessel_preset
from shipdp.sim import Plant, SimulationSettings, rk4_step, simulate

pytestmark = pytest.mark.skipif(not _accel.HAVE_NUMBA, reason="kernels disabled on purpose by SHIPDP_NUMBA=0")


def _random_batch(n, rng):
    base = VesselParams(**vessel_preset("xia2013"))
    f = rng.uniform(0.7, 1.3, size=(n, 3, 3))
    f = np.triu(f) + np.triu(f, 1).transpose(0, 2, 1)
    return VesselParams(base.mass * f, base.linear_damping * f, base.quadratic_damping * rng.uniform(0.5, 1.5, (n, 3)))


def test_rk4_kernel_matches_numpy():
    rng = np.random.default_rng(1)
    n = 64
    v = _random_batch(n, rng)
    e = EnvironmentParams(constant_bias=rng.normal(size=(n, 3)) * 1e4, bias_amplitude=[2.5e4, 2.5e4, 2.5e5],
                          bias_frequency=rng.uniform(0.05, 0.2, (n, 3)), bias_phase=rng.uniform(0, 6, (n, 3)))
    x = rng.normal(size=(n, 6)) * [3, 3, 1, 0.1, 0.05, 1e-3]
    tau = rng.normal(size=(n, 3)) * [1e5, 1e5, 1e7]
    bgm = rng.normal(size=(n, 3)) * 1e4
    got = _accel.rk4_period(v, e, x, tau, bgm, 12.5, 0.01, 5)
    ref = x
    for j in range(5):
        ref = rk4_step(v, ref, tau, lambda t: deterministic_bias(e, t) + bgm, 12.5 + j * 0.01, 0.01)
    np.testing.assert_allclose(got, ref, rtol=1e-13, atol=1e-300)
    assert not np.allclose(got, x)  # it did move


def test_simulate_same_with_and_without_numba(monkeypatch):
    v = VesselParams(**vessel_preset("xia2013"))
    plant = Plant(v, ActuatorParams([2e5, 1.5e5, 1.5e7], [6e4] * 3, [5e4] * 3),
                  EnvironmentParams(bias_amplitude=[2.5e4, 2.5e4, 2.5e5], bias_frequency=0.1))
    ref = ReferenceParams([2.0, 1.0, np.radians(5)], [0.05] * 3)
    st = SimulationSettings(40.0, 0.05, 2)
    kw = dict(initial_eta=np.zeros(3), initial_nu=np.zeros(3))
    a = simulate(plant, PID(), ref, st, **kw)
    monkeypatch.setattr(_accel, "enabled", lambda: False)
    b = simulate(plant, PID(), ref, st, **kw)
    np.testing.assert_allclose(a.eta, b.eta, rtol=1e-11, atol=1e-14)
    np.testing.assert_allclose(a.tau, b.tau, rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("n_inputs,nodes", [(3, 5), (1, 7), (2, 4), (4, 3)])
def test_rbf_kernel_matches_numpy_network(n_inputs, nodes):
    """Output, adaptive law (47) and weight norm of the fused kernel equal the readable NumPy network."""
    from shipdp.controllers.rbf import GaussianGrid

    rng = np.random.default_rng(n_inputs)
    grid = GaussianGrid(n_inputs, nodes, 2.0, None)
    n = 9
    theta = rng.normal(size=(n, 3, grid.n_nodes)) * 1e4
    x = rng.normal(size=(n, 3, n_inputs)) * 1.5
    coef = rng.normal(size=(n, 3)) * 10.0
    decay = np.exp(-rng.uniform(0, 1e-3, (n, 3)))
    theta0 = theta.copy()
    f, new, sq = _accel.rbf_output_adapt(theta, x, grid.centres_1d, grid.basis_width, coef, decay)
    basis = grid.basis(x)
    ref_new = decay[..., None] * theta + coef[..., None] * basis
    np.testing.assert_allclose(f, np.einsum("naj,naj->na", basis, theta), rtol=1e-12)
    np.testing.assert_allclose(new, ref_new, rtol=1e-14, atol=1e-300)
    np.testing.assert_allclose(sq, np.sum(ref_new**2, axis=-1), rtol=1e-13)
    np.testing.assert_array_equal(theta, theta0)  # the state passed in is not modified


def test_rbfnn_simulation_same_with_and_without_numba(monkeypatch):
    from shipdp.controllers.backstepping import RBFNNBackstepping

    v = VesselParams(**vessel_preset("xia2013"))
    plant = Plant(v, ActuatorParams([2e5, 1.5e5, 1.5e7], [6e4] * 3, [5e4] * 3),
                  EnvironmentParams(bias_amplitude=[2.5e4, 2.5e4, 2.5e5], bias_frequency=0.1))
    ref = ReferenceParams([2.0, 1.0, np.radians(5)], [0.05] * 3)
    st = SimulationSettings(60.0, 0.05, 1)
    kw = dict(initial_eta=np.zeros(3), initial_nu=np.zeros(3))
    a = simulate(plant, RBFNNBackstepping(), ref, st, **kw)
    monkeypatch.setattr(_accel, "HAVE_NUMBA", False)
    b = simulate(plant, RBFNNBackstepping(), ref, st, **kw)
    np.testing.assert_allclose(a.eta, b.eta, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a.diagnostics["theta_norm"], b.diagnostics["theta_norm"], rtol=1e-9)
    assert a.eta[0, -1, 0] > 1.0 and a.diagnostics["theta_norm"][0, -1, 0] > 0  # it moved, and learnt


def test_rbf_kernel_far_outside_the_grid_matches_numpy():
    """Inputs far outside the centres (where a recurrence would under- or overflow) stay exact and finite."""
    from shipdp.controllers.rbf import GaussianGrid

    grid = GaussianGrid(3, 5, 2.0, None)
    x = np.array([[[0.3, 40.0, -1e3], [36.0, -35.0, 1e6], [2.0, -2.0, 0.0]]])
    theta = np.random.default_rng(0).normal(size=(1, 3, grid.n_nodes))
    coef, decay = np.full((1, 3), 3.0), np.full((1, 3), 0.999)
    f, new, sq = _accel.rbf_output_adapt(theta, x, grid.centres_1d, grid.basis_width, coef, decay)
    basis = grid.basis(x)
    assert np.all(np.isfinite(f)) and np.all(np.isfinite(new))
    np.testing.assert_allclose(f, np.einsum("naj,naj->na", basis, theta), rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(new, decay[..., None] * theta + coef[..., None] * basis, rtol=1e-14)


def test_rk4_kernel_takes_a_shared_gauss_markov_row():
    """A scalar, a 3-vector or one row of held bias is shared by every vessel, as an (N, 3) copy would be."""
    rng = np.random.default_rng(4)
    n = 5
    v = _random_batch(n, rng)
    e = EnvironmentParams(bias_amplitude=[2.5e4, 2.5e4, 2.5e5], bias_frequency=0.1)
    x = rng.normal(size=(n, 6)) * [3, 3, 1, 0.1, 0.05, 1e-3]
    tau = rng.normal(size=(n, 3)) * [1e5, 1e5, 1e7]
    row = np.array([1e4, -2e4, 3e5])
    full = _accel.rk4_period(v, e, x, tau, np.tile(row, (n, 1)), 3.0, 0.05, 2)
    for shared in (row, row[None, :]):
        np.testing.assert_array_equal(_accel.rk4_period(v, e, x, tau, shared, 3.0, 0.05, 2), full)
    np.testing.assert_array_equal(_accel.rk4_period(v, e, x, tau, 0.0, 3.0, 0.05, 2),
                                  _accel.rk4_period(v, e, x, tau, np.zeros((n, 3)), 3.0, 0.05, 2))
    assert not np.allclose(full, _accel.rk4_period(v, e, x, tau, 0.0, 3.0, 0.05, 2))


def test_rk4_kernel_refuses_parameters_for_fewer_vessels():
    """Its rows are read without bounds checks: parameters packed for fewer vessels than states are refused."""
    rng = np.random.default_rng(2)
    v = _random_batch(2, rng)
    e = EnvironmentParams(bias_amplitude=[2.5e4, 2.5e4, 2.5e5], bias_frequency=0.1)
    x = np.zeros((3, 6))
    with pytest.raises(ValueError, match="3 states but parameters for 2 vessels"):
        _accel.rk4_packed(_accel.pack_vessel(v), _accel.pack_bias(e, 3), x, np.zeros((3, 3)), 0.0, 0.0, 0.05, 1)


def test_sea_kernel_matches_numpy_for_every_heading_and_wind_direction():
    """The compiled period with current and wind (the wind's angles by the difference formulas, its angle of
    attack taken out algebraically) equals rk4_step with wind_load and the current: headings over several
    turns, winds from every side, calm, a vessel at the wind's own velocity, and axes without a sinusoid."""
    from shipdp.environment.current import current_velocity
    from shipdp.environment.wind import WindParams, wind_load

    rng = np.random.default_rng(7)
    n = 64
    v = _random_batch(n, rng)
    wind = WindParams(np.zeros(n), rng.uniform(-2 * np.pi, 2 * np.pi, n), False, rng.uniform(30, 150, n),
                      rng.uniform(100, 400, n), rng.uniform(400, 1400, n), rng.uniform(0.05, 0.9, (n, 3)))
    amp = rng.uniform(1e4, 3e4, (n, 3)) * (rng.uniform(size=(n, 3)) < 0.5)  # half the axes without a sinusoid
    e = EnvironmentParams(constant_bias=rng.normal(size=(n, 3)) * 1e4, bias_amplitude=amp, bias_frequency=0.1,
                          wind=wind, current=current_velocity(rng.uniform(0, 1, n), rng.uniform(-np.pi, np.pi, n)))
    x = rng.normal(size=(n, 6)) * [3, 3, 1, 1.0, 0.5, 1e-2]
    x[:, 2] = rng.uniform(-3 * np.pi, 3 * np.pi, n)
    speed = rng.uniform(0, 25, n)
    speed[0] = 0.0  # calm
    to = wind.direction[1] + np.pi - x[1, 2]  # vessel 1 moves with the wind: no relative wind
    x[1, 3:5] = speed[1] * np.cos(to), speed[1] * np.sin(to)
    tau = rng.normal(size=(n, 3)) * [1e5, 1e5, 1e7]
    bgm = rng.normal(size=(n, 3)) * 1e4
    got = _accel.rk4_period(v, e, x, tau, bgm, 4.0, 0.1, 2, wind_speed=speed)
    ref = x
    for j in range(2):
        ref = rk4_step(v, ref, tau, lambda t: deterministic_bias(e, t) + bgm, 4.0 + j * 0.1, 0.1,
                       current=e.current, load_fn=lambda xs: wind_load(wind, speed, xs))
    assert np.all(np.isfinite(got))
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)
    calm = _accel.rk4_period(v, e, x, tau, bgm, 4.0, 0.1, 2, wind_speed=np.zeros(n))
    assert np.all(np.abs(got[2:, 3:] - calm[2:, 3:]) > 0)  # the wind does load the others


def test_compiled_wrap_is_wrap_angle_bit_for_bit():
    """The kernels' angle wrap (the remainder taken only far out) gives wrap_angle's bytes, sign of zero,
    both ends of the interval and NaN included."""
    import numba

    from shipdp.model.vessel import wrap_angle

    @numba.njit
    def wrap_all(a):
        out = np.empty_like(a)
        for i in range(a.size):
            out[i] = _accel._wrap(a[i])
        return out

    rng = np.random.default_rng(0)
    near = [rng.uniform(-1e-15, 1e-15, 2000) + k * np.pi for k in range(-7, 8)]  # every boundary of the cases
    a = np.concatenate([rng.normal(0, 1e-3, 4000), rng.uniform(-20, 20, 4000), *near,
                        [0.0, -0.0, np.pi, -np.pi, 2 * np.pi, -2 * np.pi, 3 * np.pi, -3 * np.pi, 5e-324, -5e-324,
                         1e300, -1e300, np.nan, np.inf, -np.inf]])
    with np.errstate(invalid="ignore"):
        want = wrap_angle(a)
    got = wrap_all(a)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(np.signbit(got), np.signbit(want))


def test_the_kernels_air_density_is_the_winds():
    from shipdp.environment.wind import AIR_DENSITY
    assert _accel._AIR_DENSITY == AIR_DENSITY


def test_sea_sample_matches_numpy_at_every_heading(monkeypatch):
    """The compiled sample (the angle of encounter by the difference formulas) equals wave_drift, wave_pose
    and wind_speed at headings over several turns."""
    from shipdp.environment.waves import WaveParams, fitted_damping
    from shipdp.environment.wind import WindParams
    from shipdp.sim.disturbance import EnvironmentProcess
    from shipdp.sim.noise import ENVIRONMENT, stream_rngs

    n = 40
    rng = np.random.default_rng(5)
    env = EnvironmentParams(
        waves=WaveParams(rng.uniform(1, 3, n), 9.0, rng.uniform(-np.pi, np.pi, n), fitted_damping("jonswap"),
                         [0.4, 0.8, 0.01], [4e3, 4e4, 3e5]),
        wind=WindParams(np.full(n, 10.0), 0.5, True, 137.0, 315.0, 1370.0, [0.7, 0.8, 0.1]))
    x = np.zeros((n, 6))
    x[:, 2] = rng.uniform(-3 * np.pi, 3 * np.pi, n)

    def run():
        proc = EnvironmentProcess(env, stream_rngs(2, ENVIRONMENT, range(n)))
        for _ in range(20):
            proc.advance(0.1)
        s = proc.sample(x)
        return np.asarray(s.bias), np.asarray(s.eta_wave), s.wind_speed

    fast = run()
    monkeypatch.setattr(_accel, "enabled", lambda: False)
    slow = run()
    assert np.all(np.abs(slow[0]) > 0) and np.all(np.abs(slow[1][:, :2]) > 0)  # drift and motion on every vessel
    np.testing.assert_allclose(fast[0], slow[0], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(fast[1], slow[1], rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(fast[2], slow[2])


def test_cached_kernels_are_removed_when_any_source_file_changes(tmp_path):
    # numba checks a cached kernel against its own file only; a kernel with another file's code inlined
    # must go when that other file changes (shipdp._accel.clear_stale_kernels)
    from shipdp._accel import STAMP, clear_stale_kernels

    (tmp_path / "sim").mkdir()
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "sim" / "b.py").write_text("y = 2\n")
    cache = tmp_path / "sim" / "__pycache__"
    cache.mkdir()
    kernel = cache / "b._run-10.py311.nbi"
    kernel.write_bytes(b"index")
    assert clear_stale_kernels(tmp_path) is True  # no stamp yet: the cache's sources are unknown
    assert not kernel.exists() and (tmp_path / "__pycache__" / STAMP).is_file()
    kernel.write_bytes(b"index")
    assert clear_stale_kernels(tmp_path) is False  # nothing changed: the cache is kept
    assert kernel.exists()
    (tmp_path / "a.py").write_text("x = 3\n")  # another file than the kernel's own
    assert clear_stale_kernels(tmp_path) is True
    assert not kernel.exists()
    kernel.write_bytes(b"index")
    (tmp_path / "a.py").write_text("x = 3\n")  # rewritten with the same bytes: still fresh
    assert clear_stale_kernels(tmp_path) is False and kernel.exists()
