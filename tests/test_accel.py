"""The optional numba kernels compute the same numbers as the readable NumPy code."""

from __future__ import annotations

import numpy as np
import pytest

from shipdp import _accel
from shipdp.actuator import ActuatorParams
from shipdp.controllers import PID
from shipdp.environment import EnvironmentParams, deterministic_bias
from shipdp.reference import ReferenceParams
from shipdp.simulate import Plant, SimulationSettings, rk4_step, simulate
from shipdp.vessel import VesselParams, vessel_preset

pytestmark = pytest.mark.skipif(not _accel.HAVE_NUMBA, reason="numba is not installed (optional extra)")


def _random_batch(n, rng):
    base = VesselParams(**vessel_preset("xia2013"))
    f = rng.uniform(0.7, 1.3, size=(n, 3, 3))
    f = np.triu(f) + np.triu(f, 1).transpose(0, 2, 1)
    return VesselParams(base.mass * f, base.linear_damping * f, base.quadratic_damping * rng.uniform(0.5, 1.5, (n, 3)))


def test_rk4_kernel_matches_numpy():
    rng = np.random.default_rng(1)
    n = 64
    v = _random_batch(n, rng)
    e = EnvironmentParams(constant=rng.normal(size=(n, 3)) * 1e4, amplitude=[2.5e4, 2.5e4, 2.5e5],
                          frequency=rng.uniform(0.05, 0.2, (n, 3)), phase=rng.uniform(0, 6, (n, 3)))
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
                  EnvironmentParams(amplitude=[2.5e4, 2.5e4, 2.5e5], frequency=0.1))
    ref = ReferenceParams([2.0, 1.0, np.radians(5)], [0.05] * 3)
    st = SimulationSettings(40.0, 0.05, 2)
    kw = dict(initial_eta=np.zeros(3), initial_nu=np.zeros(3))
    a = simulate(plant, PID(), ref, st, **kw)
    monkeypatch.setattr(_accel, "enabled", lambda: False)
    b = simulate(plant, PID(), ref, st, **kw)
    np.testing.assert_allclose(a.eta, b.eta, rtol=1e-11, atol=1e-14)
    np.testing.assert_allclose(a.tau, b.tau, rtol=1e-9, atol=1e-6)
