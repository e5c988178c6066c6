"""DNV-ST-0111 Level 3: the search, the judgement, the mean loads, the sensors' delay, the CLI's bad
input, resume and reproducibility on tiny analyses; the full example run is marked slow."""

from __future__ import annotations

import csv
import itertools
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from shipdp.capability.level3 import (
    DGNSS,
    Level3Spec,
    cell_run,
    estimation,
    judge,
    mean_loads,
    search_step,
    simulate_cells,
)
from shipdp.capability.loads import wave_drift_load, wind_load
from shipdp.capability.model import load_to_body_frame
from shipdp.capability.standard import WIND_SPEED
from shipdp.cli import main
from shipdp.commands import capability_level3 as wf
from shipdp.config.scenario import load_scenario, parse_scenario, scenario_dict

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "supply-vessel-capability.toml"


# --------------------------------------------------------------------------- the search ([6.1.3.8])

def _run_search(start, truth):
    """Drive search_step against a known boundary ``truth`` (H,) (held iff k <= truth); count the rounds."""
    held: dict = {}
    rounds = 0
    while True:
        numbers, todo = search_step(np.array(start), held)
        if not todo:
            return numbers, rounds, held
        rounds += 1
        assert len({h for h, _ in todo}) == len(todo)  # one condition per direction per round
        for h, k in todo:
            held[(h, k)] = k <= truth[h]


@pytest.mark.parametrize("start,truth", [
    ([5, 5, 5, 5], [5, 7, 2, 11]),
    ([1, 11, 6, 3], [0, 11, 0, 9]),
    ([11, 1, 8], [11, 1, 8]),
])
def test_search_steps_from_level1_to_the_boundary(start, truth):
    numbers, rounds, held = _run_search(start, truth)
    assert numbers.tolist() == truth
    # it steps one condition at a time: up from a held start to the first failure (or 11), down from a
    # failed start to the first held condition (or past condition 1)
    steps = [t - s + (1 if t == 11 else 2) if t >= s else s - t + (1 if t >= 1 else 0) for s, t in zip(start, truth)]
    assert rounds == max(steps)
    # every condition it tested above the boundary failed, and at or below it held
    for (h, k), v in held.items():
        assert v == (k <= truth[h])


# --------------------------------------------------------------------------- the judgement ([6.1.4.1])

def test_judge_counts_only_the_judged_window_and_both_limits():
    t = np.arange(0.0, 101.0)
    eta = np.zeros((4, t.size, 3))
    eta[0, :50, 0] = 50.0        # far off only in the start-up window: held
    eta[1, 60, 1] = 5.0          # touches 5 m once in the judged window: not "less than 5 m"
    eta[2, 70, 2] = np.radians(3.001)  # just over 3 deg once: not held
    eta[3, 50:, 0] = 3.0 * np.cos(np.linspace(0, 6, 51))
    eta[3, 50:, 1] = 3.0 * np.sin(np.linspace(0, 6, 51))  # a 3 m circle: mean 3, std 0
    out = judge(t, eta, np.zeros_like(eta), np.zeros(4, bool), ramp_in=50.0)
    assert out["held"].tolist() == [True, False, False, True]
    assert out["position_max"][0] == 0.0 and out["position_max"][1] == pytest.approx(5.0)
    assert out["heading_max_deg"][2] == pytest.approx(3.001)
    assert out["position_mean"][3] == pytest.approx(3.0) and out["position_std"][3] == pytest.approx(0.0, abs=1e-12)
    assert judge(t, eta, np.zeros_like(eta), np.array([True, False, False, False]), 50.0)["held"][0] == np.False_


# --------------------------------------------------------------------------- mean loads ([6.1.7.2], [6.1.9.4])

def test_time_domain_mean_loads_follow_level1_where_the_models_can():
    sc = load_scenario(EXAMPLE)
    hull = sc.vessel.hull.build()
    from shipdp.config.scenario import build_plant
    vessel = build_plant(sc).vessel
    theta = np.radians(np.arange(0.0, 360.0, 10.0))
    k = np.full(theta.size, 7)
    loads = mean_loads(sc, hull, vessel, theta, k)
    # wind: Fossen's model with Level 1's 0.7 / 0.9 on the same areas is [3.5] in surge and sway,
    # up to the two air densities (1.224 against [3.5]'s 1.226)
    l1w = load_to_body_frame(wind_load(hull, WIND_SPEED[7], theta))
    np.testing.assert_allclose(loads["model"]["wind"][:, :2], l1w[:, :2] * 1.224 / 1.226, rtol=1e-9, atol=1e-6)
    # drift: equal to [3.7] on every axis whose direction factor is at least 0.5
    l1d = load_to_body_frame(wave_drift_load(hull, 4.2, 9.0, theta))
    f = np.abs(np.stack([np.cos(theta), np.sin(theta), np.sin(2 * theta)], axis=-1))
    np.testing.assert_allclose(np.where(f >= 0.5, loads["model"]["waves"], 0.0), np.where(f >= 0.5, l1d, 0.0),
                               rtol=1e-9, atol=1e-6)
    # current: the supply model's linear damping at rest, D (R^T v_c): sway 0.1183 m sqrt(g/L) per m/s
    d22 = 6000e3 * np.sqrt(9.81 / 76.2) * 0.1183  # MSS supply.m, g = 9.81
    beam = np.isclose(np.degrees(theta), 90.0)
    assert loads["model"]["current"][beam, 1][0] == pytest.approx(-d22 * 0.75, rel=1e-6)


# --------------------------------------------------------------------------- sensor delay ([6.1.12.2])

def test_sensors_have_a_delay_even_where_the_scenario_gives_none():
    d = tomllib.loads(EXAMPLE.read_text())
    sc = parse_scenario(d)
    from shipdp.config.scenario import build_plant
    nominal = build_plant(sc).vessel
    sensor, _, used = estimation(sc, nominal, 0.1, np.array([8.0, 10.0]))
    assert sensor.params.delay == DGNSS["delay"] > 0 and used["source"] == "DGNSS-class defaults"
    assert sensor.params.position_noise_std[0] == DGNSS["position_noise_std"] > 0
    d["sensors"] = {"position_noise_std": 0.5, "heading_noise_std_deg": 0.1}
    sensor, _, used = estimation(parse_scenario(d), nominal, 0.1, np.array([8.0]))
    assert sensor.params.delay == DGNSS["delay"] and sensor.params.position_noise_std[0] == 0.5
    d["sensors"]["delay"] = 0.3
    sensor, observer, used = estimation(parse_scenario(d), nominal, 0.1, np.array([8.0, 5.0]))
    assert sensor.params.delay == 0.3 and used["source"] == "scenario"
    # the passive observer's wave filter sits at each cell's own peak frequency
    np.testing.assert_allclose(observer.gains.omega0[:, 0], 2 * np.pi / np.array([8.0, 5.0]))


# --------------------------------------------------------------------------- cells and their seeds

def test_cell_runs_are_distinct():
    runs = {cell_run(d, k, r) for d in np.arange(0, 360, 5.0) for k in range(1, 12) for r in range(5)}
    assert len(runs) == 72 * 11 * 5


def _tiny_spec(duration=20.0, ramp=10.0, controller="pid") -> Level3Spec:
    d = tomllib.loads(EXAMPLE.read_text())
    d["simulation"]["controller_period"] = 0.5
    sc = parse_scenario(d)
    return Level3Spec(scenario_dict(sc), controller, duration, ramp, 1)


def test_a_cell_does_not_depend_on_its_batch():
    spec = _tiny_spec()
    # condition 3's shorter waves beside condition 8's (their discretisation once depended on the batch)
    cells = np.array([[30.0, 6, 0], [120.0, 8, 1], [30.0, 6, 1], [200.0, 3, 0]])
    together = simulate_cells(spec, (), cells)
    alone = simulate_cells(spec, (), cells[1:2])
    for f in ("position_max", "heading_mean_deg", "mean_thrust"):
        # the same bytes: the cells of other sea states in the batch change nothing
        assert np.array_equal(together[f][1], alone[f][0]), f
    assert together["held"][1] == alone["held"][0]
    assert together["position_max"][0] != together["position_max"][2]  # two realizations differ
    assert together["vessel_steps"] == 4 * 60


# --------------------------------------------------------------------------- the command line

def _tiny_scenario(tmp_path) -> Path:
    text = EXAMPLE.read_text().replace("controller_period = 0.1", "controller_period = 0.5")
    p = tmp_path / "tiny.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("args,key", [
    (["--level", "2"], "--level"),
    (["--level", "3", "--controller", "nobody"], "--controller"),
    (["--level", "3"], "--controller"),
    (["--level", "3", "--controller", "pid", "--realizations", "0"], "--realizations"),
    (["--level", "3", "--controller", "pid", "--duration", "100", "--ramp-in", "600"], "--duration"),
    (["--level", "3", "--controller", "pid", "--directions", "7"], "--directions"),
    (["--level", "3", "--controller", "pid", "--fail", "bus C"], "--fail"),
    (["--controller", "pid"], "--controller"),
])
def test_bad_level3_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, args, key):
    out = tmp_path / "out"
    assert main(["capability", str(EXAMPLE), "--out", str(out), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0] and "Traceback" not in err[0], err
    assert not out.exists()


def _tiny_study(out, **kw):
    kw.setdefault("workers", 1)  # in this process, unless a test asks for more
    return wf.level3_study(kw.pop("scenario"), out, controller="pid", realizations=1, duration=8.0, ramp_in=4.0,
                           direction_step=180.0, selftests=False, **kw)


BYTE_FILES = ("capability.csv", "capability.json", "capability-l3-dp.svg", "capability-l3-wind.svg",
              "capability-l3-loads.svg")


@pytest.mark.slow
def test_interrupted_analysis_resumes_and_writes_the_same_bytes(tmp_path, monkeypatch):
    sc = _tiny_scenario(tmp_path)
    fresh = _tiny_study(tmp_path / "fresh", scenario=sc, fail=("bus A",))
    assert fresh.simulated_now == fresh.simulations > 0
    assert "DP capability-L3(" in fresh.notation and "NA" not in fresh.notation
    # interrupt a second analysis after its first chunk
    real = wf._run_chunk
    calls = []

    def stop_after_one(rspec, a, b):
        if calls:
            raise KeyboardInterrupt
        calls.append(a)
        return real(rspec, a, b)

    monkeypatch.setattr(wf, "_run_chunk", stop_after_one)
    with pytest.raises(KeyboardInterrupt):
        _tiny_study(tmp_path / "again", scenario=sc, fail=("bus A",))
    assert (tmp_path / "again" / "INCOMPLETE").exists()
    assert not (tmp_path / "again" / "capability.json").exists()
    monkeypatch.setattr(wf, "_run_chunk", real)
    resumed = _tiny_study(tmp_path / "again", scenario=sc, fail=("bus A",))
    assert 0 < resumed.simulated_now < resumed.simulations == fresh.simulations
    assert not (tmp_path / "again" / "INCOMPLETE").exists() and not (tmp_path / "again" / ".level3").exists()
    for name in BYTE_FILES:
        assert (tmp_path / "again" / name).read_bytes() == (tmp_path / "fresh" / name).read_bytes(), name
    # a different analysis does not resume into it
    with pytest.raises(wf.OutputDirError):
        _tiny_study(tmp_path / "again", scenario=sc)


@pytest.mark.slow
def test_outputs_agree(tmp_path):
    sc = _tiny_scenario(tmp_path)
    run = _tiny_study(tmp_path / "o", scenario=sc, worst_failure=True)
    doc = json.loads((tmp_path / "o" / "capability.json").read_text())
    rows = list(csv.DictReader((tmp_path / "o" / "capability.csv").open()))
    assert [r["case"] for r in rows] == ["intact", "intact", "bus A", "bus A", "bus B", "bus B"]
    assert doc["notation"] == run.notation and doc["notation_level1"] == run.notation_level1
    l3 = {c: [int(r["l3_dp_number"]) for r in rows if r["case"] == c] for c in ("intact", "bus A", "bus B")}
    l1 = {c: [int(r["l1_dp_number"]) for r in rows if r["case"] == c] for c in ("intact", "bus A", "bus B")}
    low = np.minimum(l3["bus A"], l3["bus B"])
    # [2.1.5.4]: C and D are the lowest across the groups; 0 deg is the only direction within 30 deg of the bow
    assert doc["notation"] == f"DP capability-L3({l3['intact'][0]}, {min(l3['intact'])}, {low[0]}, {low.min()})"
    low1 = np.minimum(l1["bus A"], l1["bus B"])
    assert doc["notation_level1"] == f"DP capability-L1({l1['intact'][0]}, {min(l1['intact'])}, {low1[0]}, " \
                                     f"{low1.min()})"
    for r in rows:  # the [6.1.3.7] statistics are those of a held condition, inside the limits
        if int(r["l3_dp_number"]) > 0:
            assert float(r["position_max_m"]) < 5.0 and float(r["heading_max_deg"]) < 3.0
            assert float(r["position_min_m"]) <= float(r["position_mean_m"]) <= float(r["position_max_m"])
            # what costs capability: fractions, a positive variation, the observer's error well below the limits
            assert 0.0 <= float(r["saturated_fraction"]) <= 1.0 and 0.0 <= float(r["shortfall_fraction"]) <= 1.0
            assert float(r["thrust_variation_per_h"]) > 0.0
            assert 0.0 < float(r["observer_error_rms_m"]) < 5.0 and 0.0 < float(r["observer_error_rms_deg"]) < 3.0
        assert float(r["l3_wind_speed"]) == WIND_SPEED[int(r["l3_dp_number"])]
    assert doc["simulations"] == run.simulations and doc["vessel_steps"] == run.simulations * 24
    timing = json.loads((tmp_path / "o" / "timing.json").read_text())
    assert timing["simulations_run"] == run.simulations


def test_a_cells_judged_statistics_do_not_depend_on_the_cells_judged_with_it():
    from shipdp.capability.level3 import judge
    rng = np.random.default_rng(3)
    t = np.arange(40.0)
    eta, tau, est = (rng.standard_normal((5, 40, 3)) for _ in range(3))
    both = judge(t, eta, tau, np.zeros(5, bool), 10.0, estimate=est)
    for i in range(5):
        one = judge(t, eta[i:i + 1], tau[i:i + 1], np.zeros(1, bool), 10.0, estimate=est[i:i + 1])
        for f, v in one.items():
            assert v[0].tobytes() == both[f][i].tobytes(), f
    # and the statistics are those of the judged samples
    pos = np.hypot(eta[2, 10:, 0], eta[2, 10:, 1])
    assert both["position_mean"][2] == pytest.approx(pos.mean(), rel=1e-14)
    assert both["position_max"][2] == pos.max()


def test_the_results_are_the_same_bytes_whatever_the_number_of_workers(tmp_path, monkeypatch):
    sc = _tiny_scenario(tmp_path)
    pieces = []
    real = wf.simulate_cells

    def counted(spec, lost, cells, **kw):
        pieces.append(len(cells))
        return real(spec, lost, cells, **kw)

    monkeypatch.setattr(wf, "simulate_cells", counted)
    one = _tiny_study(tmp_path / "one", scenario=sc, workers=1)
    rounds = len(pieces) - 1  # and the footprint's one cell
    assert pieces == [2] * rounds + [1]  # each round both directions in one batch
    two = _tiny_study(tmp_path / "two", scenario=sc, workers=2)
    # each round in two pieces of one direction, the first here (the forked worker's calls are not seen here,
    # and this process takes a piece the worker has not started)
    assert rounds + 1 <= len(pieces) - rounds - 1 <= 2 * rounds + 1 and set(pieces[rounds + 1:]) == {1}
    assert one.notation == two.notation and one.simulations == two.simulations
    for name in BYTE_FILES:
        assert (tmp_path / "one" / name).read_bytes() == (tmp_path / "two" / name).read_bytes(), name


@pytest.mark.slow
def test_without_failure_cases_c_and_d_are_na(tmp_path):
    run = _tiny_study(tmp_path / "na", scenario=_tiny_scenario(tmp_path))
    assert run.notation.endswith(", NA, NA)") and len(run.cases) == 1


@pytest.mark.slow
def test_the_example_from_the_command_line(tmp_path):
    out = tmp_path / "l3"
    assert main(["capability", str(EXAMPLE), "--level", "3", "--controller", "pid", "--out", str(out),
                 "--directions", "90", "--duration", "300", "--ramp-in", "120", "--worst-failure",
                 "--workers", "2"]) == 0
    names = {p.name for p in out.iterdir()}
    for n in ("capability.csv", "capability.json", "capability-l3-dp.png", "capability-l3-wind.png",
              "capability-l3-case-bus-A.png", "capability-l3-case-bus-B.png", "capability-l3-loads.png",
              "capability-l3-footprint.png", "timing.json", "provenance.json", "selftest"):
        assert n in names, n
    assert "INCOMPLETE" not in names


# --------------------------------------------------------------------------- what costs capability

def test_thrust_statistics_count_saturation_shortfall_and_variation_over_the_judged_window():
    from types import SimpleNamespace

    from shipdp.capability.level3 import ThrustStatistics
    from shipdp.sim.fused import ActuationBlock
    dt, start, periods = 0.5, 10.0, 200
    params = SimpleNamespace(max_thrust=np.array([[100.0, 50.0]]), min_thrust=np.array([[-100.0, 0.0]]))
    tr = SimpleNamespace(dt=dt, actuation=SimpleNamespace(params=params))
    hook = ThrustStatistics(start)
    tally = hook.init(tr, 1)
    cmd = np.zeros((1, 3))

    def period(j):
        # period j allocated: thruster 0 at +max in odd periods, -max in every 4th, else half; thruster 1 at
        # its lower limit 0 always (a forward-only thruster idle: not saturated); short in every 5th period
        c0 = 100.0 if j % 2 else (-100.0 if j % 4 == 0 else 50.0)
        last = SimpleNamespace(thrust=np.array([[c0, 0.0]]), attainable=np.array([j % 5 != 0]))
        return last, np.array([[25.0 * (j % 2), 0.0]])  # delivered: 0, 25, 0, 25, ... N

    def state_at(k):  # the actuation of period k - 1
        last, thrust = period(k - 1)
        return SimpleNamespace(k=k, actuation=SimpleNamespace(last=None if k == 0 else last, thrust=thrust))

    for k in range(periods + 1):
        state = state_at(k)
        out_cmd, out_state, tally = hook.apply(tally, tr, state, cmd)
        assert out_cmd is cmd and out_state is state
    res = hook.result(tally, dt)
    # the block form (the compiled periods): the same tally whatever the blocks, the start inside one or not
    for cuts in ((0, 7, 21, 22, 90, periods + 1), (0, 1, 30, periods + 1), (0, periods + 1)):
        many = hook.init(tr, 1)
        for k0, k1 in itertools.pairwise(cuts):
            rows = [period(j) for j in range(k0, k1)]
            block = ActuationBlock(np.stack([r[0].thrust for r in rows]), np.stack([r[0].attainable for r in rows]),
                                   np.stack([r[1] for r in rows]))
            many = hook.apply_many(many, tr, state_at(k0), block)
        _, _, many = hook.apply(many, tr, state_at(periods + 1), cmd)  # period periods + 1 reads the last row
        _, _, tally2 = hook.apply(tally, tr, state_at(periods + 1), cmd)
        assert many.periods == tally2.periods
        for a, b in zip(hook.result(many, dt).values(), hook.result(tally2, dt).values()):
            np.testing.assert_array_equal(a, b)
    # judged periods: j * dt >= 10 s, j = 20..199, the first one only starts the variation
    judged = np.arange(21, periods)
    assert tally.periods == judged.size
    sat = (judged % 2 == 1) | (judged % 4 == 0)
    assert res["saturation"][0] == pytest.approx(sat.mean())
    assert res["shortfall"][0] == pytest.approx(np.mean(judged % 5 == 0))
    # every period moves thruster 0 by 25 N of its 100 N: 0.25 strokes per period, 3600 / 0.5 periods an hour
    assert res["thrust_variation_per_h"][0] == pytest.approx(0.25 * 3600.0 / dt)


def test_thrust_statistics_read_the_limits_of_the_transition_they_are_applied_to():
    # one hook on two transitions with different thrusters: a command at 80 N saturates the 80 N
    # thruster only, whichever was seen first (the limits are kept per set of thruster parameters)
    from types import SimpleNamespace

    from shipdp.capability.level3 import ThrustStatistics
    hook = ThrustStatistics(0.0)
    last = SimpleNamespace(thrust=np.array([[80.0]]), attainable=np.array([True]))
    for order in ((80.0, 100.0), (100.0, 80.0)):
        for top in order:
            p = SimpleNamespace(max_thrust=np.array([[top]]), min_thrust=np.array([[0.0]]))
            tr = SimpleNamespace(dt=1.0, actuation=SimpleNamespace(params=p))
            tally = hook.init(tr, 1)
            for k in (1, 2, 3):
                state = SimpleNamespace(k=k, actuation=SimpleNamespace(last=last, thrust=np.array([[80.0]])))
                _, _, tally = hook.apply(tally, tr, state, np.zeros((1, 3)))
            assert hook.result(tally, 1.0)["saturation"][0] == (1.0 if top == 80.0 else 0.0)
