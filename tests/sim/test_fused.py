"""The compiled multi-period path of simulate gives the bytes of the Python path it stands in for."""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path

import numpy as np
import pytest

import shipdp.sim.loop as loop
from shipdp import _accel
from shipdp.config.scenario import build_runtime, parse_scenario
from shipdp.sim import SaveAt, SimulationDiverged, SimulationSettings, simulate
from shipdp.sim.fused import FusedPeriods
from shipdp.sim.noise import ENVIRONMENT, SENSOR, stream_rngs
from shipdp.studies.bench import FULL_LOOP
from shipdp.studies.montecarlo import draw_plants

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

pytestmark = pytest.mark.skipif(not _accel.HAVE_NUMBA, reason="the fused path is compiled")


def _path(monkeypatch, fused: bool) -> list[int]:
    """Count the periods the compiled path runs (the list returned), or keep the run on the Python path."""
    done: list[int] = []
    if fused:
        real = FusedPeriods.run

        def counted(self, k, *a):
            out = real(self, k, *a)
            done.append(out[0] - k)
            return out
        monkeypatch.setattr(FusedPeriods, "run", counted)
    else:
        monkeypatch.setattr(loop.FusedPeriods, "of", classmethod(lambda cls, *a: None))
    return done


def _run(doc, monkeypatch, fused: bool, n: int = 3, duration: float = 40.0, eta0=None, nu0=None, save=None,
         controller="pid", **kw):
    sc = parse_scenario(doc)
    rt = build_runtime(sc)
    runs = np.arange(n)
    plant, _ = draw_plants(sc, rt.plant, 1, runs)
    done = _path(monkeypatch, fused)
    st = SimulationSettings(duration, rt.settings.controller_period, rt.settings.substeps)
    try:
        res = simulate(plant, rt.controllers[controller], rt.reference, st, save=save, nominal=rt.nominal,
                       initial_eta=rt.initial_eta if eta0 is None else eta0,
                       initial_nu=rt.initial_nu if nu0 is None else nu0, rngs=stream_rngs(1, ENVIRONMENT, runs),
                       sensor=rt.sensor, observer=rt.observer, sensor_rngs=stream_rngs(1, SENSOR, runs),
                       wind_sensor=rt.wind_sensor, **kw)
    finally:
        monkeypatch.undo()
    return res, sum(done)


def _assert_same(a, b):
    for part in ("metrics", "station_keeping"):
        da, db = dataclasses.asdict(getattr(a, part)), dataclasses.asdict(getattr(b, part))
        for key in da:
            np.testing.assert_array_equal(da[key], db[key], err_msg=f"{part}.{key}")
    for key in ("final_state", "diverged", "diverged_time", "t", "eta", "nu", "eta_ref", "eta_ref_dot", "tau",
                "tau_cmd"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)
    assert list(a.signals) == list(b.signals)  # the same names in the same order
    for key in a.signals:
        np.testing.assert_array_equal(a.signals[key], b.signals[key], err_msg=key)


@pytest.mark.parametrize("variant", ["full loop", "no wave filter, slow fixes", "Gauss-Markov bias, current only",
                                     "delayed slow fixes, wind sensor, saved", "wind feed-forward"])
def test_the_fused_periods_give_the_bytes_of_the_python_loop(monkeypatch, variant):
    doc = copy.deepcopy(FULL_LOOP)
    kw = {}
    if variant.startswith("delayed"):
        # a delay that is no whole number of periods, fixes between samples, every 7th sample saved
        doc["sensors"].update(rate=0.3, delay=0.75)
        doc["wind_sensor"] = {"speed_noise_std": 0.5, "direction_noise_std_deg": 3.0, "time_constant": 5.0}
        kw["save"] = SaveAt(7)
    elif variant.startswith("wind"):  # PID with the reference and the wind feed-forward
        doc["wind_sensor"] = {"speed_noise_std": 0.5, "direction_noise_std_deg": 3.0, "time_constant": 5.0}
        doc["controller"] = [{"name": "pid", "type": "pid-feedforward", "bandwidth": 0.05,
                              "wind_feedforward": True}]
    elif variant.startswith("no wave"):
        doc["observer"]["wave_filtering"] = False
        doc["sensors"]["rate"] = 0.3  # a fix every 3.33 s: fixes between controller samples
    elif variant.startswith("Gauss"):
        doc["environment"] = {"current": {"speed": 0.3, "direction_deg": 200.0},
                              "gauss_markov_sigma": [1e4, 1e4, 1e5]}
        doc["montecarlo"] = {"scale_range": [0.9, 1.1]}
    fast, periods = _run(doc, monkeypatch, True, **kw)
    slow, none = _run(doc, monkeypatch, False, **kw)
    assert periods > 300 and none == 0  # the compiled path ran most of the 400 periods
    _assert_same(fast, slow)
    assert fast.metrics.rms_error[:, 0].min() > 0  # and the vessels moved


@pytest.mark.parametrize("on_divergence", ["mask", "raise"])
def test_a_vessel_leaving_the_bounds_mid_block_is_handled_by_the_loop_as_before(monkeypatch, on_divergence):
    # vessel 1 starts 10 m inside the position bound at 5 m/s outwards: it leaves it about 2 s in
    eta0 = np.zeros((3, 3))
    eta0[1, 0] = 1.0e6 - 10.0
    nu0 = np.zeros((3, 3))
    nu0[1, 0] = 5.0
    out = []
    for fused in (True, False):
        try:
            res, periods = _run(FULL_LOOP, monkeypatch, fused, duration=20.0, eta0=eta0, nu0=nu0,
                                on_divergence=on_divergence)
        except SimulationDiverged as err:
            assert on_divergence == "raise" and err.vessel == 1
            res, periods = err.result, 0
        out.append((res, periods))
    (fast, periods), (slow, _) = out
    _assert_same(fast, slow)
    assert fast.diverged.tolist() == [False, True, False] and 1.0 < fast.diverged_time[1] < 4.0
    if on_divergence == "mask":  # after the fault the loop goes on in Python
        assert 10 <= periods < 40
        assert np.isfinite(fast.metrics.rms_error[[0, 2]]).all()


@pytest.mark.parametrize("controller", ["pid", "pid-feedforward"])
def test_a_level3_batch_fused_gives_the_bytes_of_the_python_loop(monkeypatch, controller):
    # DNV-ST-0111 Level 3's loop: fixed-direction thrusters under QP, a DGNSS fix 1 s old, the wind sensor,
    # the thrust statistics' hook and the pose, forces and estimate saved every second
    from shipdp.capability import level3
    from shipdp.config.scenario import load_scenario, scenario_dict

    sc = load_scenario(EXAMPLES / "supply-vessel-capability.toml")
    spec = level3.Level3Spec(scenario_dict(sc), controller, 40.0, 25.3, 1)
    cells = np.array([(90.0, 6, 0), (200.0, 6, 1), (0.0, 7, 0)])
    done = _path(monkeypatch, True)
    fast = level3.simulate_cells(spec, (), cells, keep_series=True)
    monkeypatch.undo()
    _path(monkeypatch, False)
    slow = level3.simulate_cells(spec, (), cells, keep_series=True)
    assert sum(done) > 0.95 * 653
    assert level3.DGNSS["delay"] > 0 and sc.wind_sensor is not None
    assert fast["saturation"].max() > 0 and fast["thrust_variation_per_h"].min() > 0  # the tally counted
    for key, v in fast.items():
        if key == "signals":
            assert list(v) == list(slow[key])
            for name in v:
                np.testing.assert_array_equal(v[name], slow[key][name], err_msg=name)
        else:
            np.testing.assert_array_equal(v, slow[key], err_msg=key)
