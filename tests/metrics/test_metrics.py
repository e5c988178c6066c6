"""Streaming metrics against direct NumPy computations of their definitions."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from shipdp.actuation.actuator import ActuatorParams
from shipdp.controllers import PID
from shipdp.environment import EnvironmentParams
from shipdp.metrics import (
    METRIC_NAMES,
    Metrics,
    MetricsAccumulator,
    metrics_from_result,
    tracking_error,
)
from shipdp.model.reference import ReferenceParams
from shipdp.sim import Plant, SimulationSettings, simulate


def _wrap(a):
    return np.arctan2(np.sin(a), np.cos(a))


@given(st.lists(st.floats(min_value=-100.0, max_value=100.0), min_size=6, max_size=6))
def test_tracking_error_wraps_heading_only(vals):
    eta, ref = np.array(vals[:3])[None], np.array(vals[3:])[None]
    e = tracking_error(eta, ref)
    np.testing.assert_allclose(e[0, :2], eta[0, :2] - ref[0, :2], rtol=1e-15)
    assert -np.pi <= e[0, 2] < np.pi
    np.testing.assert_allclose(np.cos(e[0, 2]), np.cos(eta[0, 2] - ref[0, 2]), atol=1e-9)
    np.testing.assert_allclose(np.sin(e[0, 2]), np.sin(eta[0, 2] - ref[0, 2]), atol=1e-9)
    assert eta[0, 0] == vals[0]  # inputs untouched


def test_accumulator_matches_definitions_on_random_series():
    rng = np.random.default_rng(0)
    n, k = 4, 50
    dt = 0.1
    limit = np.array([[1.0, 2.0, 3.0]] * n)
    eta = rng.normal(size=(n, k + 1, 3)) * [1.0, 1.0, 4.0]  # headings beyond pi exercise the wrap
    eta_ref = rng.normal(size=(n, k + 1, 3))
    cmd = rng.normal(size=(n, k, 3)) * 3.0
    cmd[:, ::5] = limit[:, None] * np.sign(cmd[:, ::5])  # exactly at the limit counts as saturated
    tau = np.clip(cmd, -limit[:, None], limit[:, None])
    setpoint = rng.normal(size=(n, 3))
    acc = MetricsAccumulator(n, limit, dt)
    for i in range(k + 1):
        acc.track(eta[:, i], eta_ref[:, i])
    for i in range(k):
        acc.force(tau[:, i], cmd[:, i])
    m = acc.result(setpoint)
    e = eta - eta_ref
    e[..., 2] = _wrap(e[..., 2])
    fin = eta[:, -1] - setpoint
    fin[:, 2] = _wrap(fin[:, 2])
    np.testing.assert_allclose(m.rms_error, np.sqrt((e**2).mean(axis=1)), rtol=1e-12)
    np.testing.assert_allclose(m.max_abs_error, np.abs(e).max(axis=1), rtol=1e-12)
    np.testing.assert_allclose(m.final_error, np.abs(fin), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(m.control_energy, np.abs(tau).sum(axis=1) * dt, rtol=1e-12)
    np.testing.assert_allclose(m.control_total_variation, np.abs(np.diff(tau, axis=1)).sum(axis=1), rtol=1e-12)
    sat = (np.abs(cmd) >= limit[:, None]).mean(axis=1)
    np.testing.assert_allclose(m.saturated_fraction, sat, rtol=1e-12)
    assert np.all(m.saturated_fraction >= 10 / k)  # the exact-limit samples were counted


def test_constant_force_energy_and_variation():
    acc = MetricsAccumulator(1, np.array([10.0, 10.0, 10.0]), 0.5)
    tau = np.array([[2.0, -3.0, 0.0]])
    for _ in range(8):
        acc.track(np.zeros((1, 3)), np.zeros((1, 3)))
        acc.force(tau, tau)
    acc.track(np.zeros((1, 3)), np.zeros((1, 3)))
    m = acc.result(np.zeros((1, 3)))
    np.testing.assert_array_equal(m.control_energy, [[8.0, 12.0, 0.0]])
    np.testing.assert_array_equal(m.control_total_variation, 0.0)
    np.testing.assert_array_equal(m.saturated_fraction, 0.0)
    np.testing.assert_array_equal(m.rms_error, 0.0)


def test_to_dict_units_and_nan():
    vals = {name: np.array([[1.0, 2.0, np.pi / 2], [np.nan, np.nan, np.nan]]) for name in METRIC_NAMES}
    m = Metrics(**vals)
    d = m.to_dict(0)
    assert set(d) == set(METRIC_NAMES)
    for name in METRIC_NAMES:
        assert list(d[name]) == ["x", "y", "psi"]  # one axis vocabulary, in every metric
        assert d[name]["x"] == 1.0 and d[name]["y"] == 2.0
    for name in ("rms_error", "max_abs_error", "final_error"):
        assert abs(d[name]["psi"] - 90.0) < 1e-12  # heading errors in degrees (METRIC_UNITS says so)
    for name in ("control_energy", "control_total_variation", "saturated_fraction"):
        assert d[name]["psi"] == np.pi / 2  # SI kept for the force metrics
    assert m.to_dict(1)["rms_error"]["x"] is None
    assert vals["rms_error"][0, 2] == np.pi / 2  # to_dict does not modify the metrics
    both = Metrics.concatenate([m.take([1]), m.take([0])])
    np.testing.assert_array_equal(both.rms_error[1], m.rms_error[0])


def test_metrics_from_result_agrees_with_streaming(cybership2_vessel):
    plant = Plant(cybership2_vessel, ActuatorParams([0.5, 0.5, 0.1], 0.05, 0.02),
                  EnvironmentParams(bias_amplitude=[0.1, 0.1, 0.02], bias_frequency=0.3))
    ref = ReferenceParams(setpoint=[1.0, -1.0, 2.0], natural_frequency=0.3)
    res = simulate(plant, PID(bandwidth=(0.3, 0.3, 0.3)), ref, SimulationSettings(30.0, 0.05),
                   initial_eta=np.zeros(3), initial_nu=np.zeros(3))
    again = metrics_from_result(res)
    for name in METRIC_NAMES:
        np.testing.assert_allclose(getattr(again, name), getattr(res.metrics, name), rtol=1e-12, atol=0,
                                   err_msg=name)
    assert res.metrics.saturated_fraction.max() > 0  # the run saturates


def test_block_reduction_does_not_change_the_metrics():
    """Reducing the buffered samples 3 at a time (over block boundaries) equals reducing them all at once."""
    rng = np.random.default_rng(2)
    n, k, limit = 2, 20, np.array([1.0, 2.0, 3.0])
    eta, eta_ref = rng.normal(size=(2, k + 1, n, 3)) * [1.0, 1.0, 4.0]
    cmd = rng.normal(size=(k, n, 3)) * 3.0
    tau = np.clip(cmd, -limit, limit)
    metrics = []
    for block in (3, 1000):
        acc = MetricsAccumulator(n, limit, 0.1, block=block)
        for i in range(k + 1):
            acc.track(eta[i], eta_ref[i])
            if i < k:
                acc.force(tau[i], cmd[i])
        metrics.append(acc.result(np.zeros(3)))
    for name in METRIC_NAMES:
        np.testing.assert_allclose(getattr(metrics[0], name), getattr(metrics[1], name), rtol=1e-12, err_msg=name)
    # and against the definitions, directly
    np.testing.assert_allclose(metrics[0].control_total_variation, np.abs(np.diff(tau, axis=0)).sum(axis=0),
                               rtol=1e-12)
    np.testing.assert_allclose(metrics[0].max_abs_error[:, :2], np.abs(eta - eta_ref).max(axis=0)[:, :2], rtol=1e-12)
    np.testing.assert_array_equal(metrics[0].final_error[:, :2], np.abs(eta[-1, :, :2]))


@pytest.mark.parametrize("case", ["plain", "nan", "shared setpoint", "block of one", "one block"])
def test_compiled_accumulators_give_the_numpy_bytes(monkeypatch, case):
    """The compiled block reductions (metrics and station keeping) give the NumPy path's bytes, through
    track, track_many and block boundaries, with NaN and infinite samples, and a set-point shared by all."""
    from shipdp import _accel
    from shipdp.metrics.station_keeping import StationKeepingAccumulator

    if not _accel.HAVE_NUMBA:
        pytest.skip("only the NumPy path exists without numba")
    n, k = 6, 23
    block = {"block of one": 1, "one block": 3 * k}.get(case, 7)
    rng = np.random.default_rng(11)
    eta = rng.normal(size=(3 * k, n, 6)) * [4, 4, 5, 1, 1, 1]
    ref, est = rng.normal(size=(2, 3 * k, n, 3)) * [1, 1, 4]
    est += eta[:, :, :3]
    tau, cmd = rng.normal(size=(2, 3 * k, n, 3)) * [2, 2, 3]
    setpoint = rng.normal(size=(1, 3) if case == "shared setpoint" else (n, 3))
    if case == "nan":
        eta[5, 2, 1], eta[9, 1, 2], tau[7, 3, 0], cmd[8, 4, 2], est[30, 0, 2] = np.nan, np.inf, np.nan, np.nan, -np.inf

    def run(compiled):
        monkeypatch.setattr(_accel, "enabled", lambda: compiled)
        acc = MetricsAccumulator(n, np.array([1.0, 2.0, 3.0]), 0.1, block=block)
        sk = StationKeepingAccumulator(n, 3 * k)
        for j in [*range(k), *range(2 * k, 3 * k)]:
            if j == 2 * k:
                acc.track_many(eta[k:2 * k, :, :3], ref[k:2 * k])
                acc.force_many(tau[k:2 * k], cmd[k:2 * k])
                sk.track_many(eta[k:2 * k, :, :3], est[k:2 * k], np.broadcast_to(setpoint, (k, n, 3)))
            acc.track(eta[j, :, :3], ref[j])
            acc.force(tau[j], cmd[j])
            sk.track(eta[j, :, :3], est[j], setpoint)
        m, s = acc.result(setpoint), sk.result()
        return {**{f: getattr(m, f) for f in METRIC_NAMES},
                **{f: getattr(s, f) for f in ("radial_p50", "radial_p95", "radial_max", "heading_std",
                                              "estimation_rms")}}

    with np.errstate(invalid="ignore"):
        fast, slow = run(True), run(False)
    for name, v in slow.items():
        np.testing.assert_array_equal(fast[name], v, err_msg=name)
        assert np.isfinite(v).any(), name
    if case == "nan":
        assert np.isnan(slow["rms_error"][2, 1]) and np.isnan(slow["control_energy"][3, 0])
