"""``shipdp tune``: the cost against an independent simulation, the optimum it finds,
per-vessel gains, the draws, reproducibility and bad ``[tune]`` tables."""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

from shipdp.cli import main
from shipdp.config.scenario import build_runtime, load_scenario, parse_scenario
from shipdp.config.toml import to_toml
from shipdp.sim import simulate
from shipdp.studies.montecarlo import draw_plants
from shipdp.studies.tuning.tuner import HELDOUT_OFFSET, heldout_runs, resolve_controller, training_runs, tune_controller
from shipdp.studies.tuning.workflow import at_bounds

# ---------------------------------------------------------------------------- a linear plant with a known optimum
# Surge only: diagonal M, no damping, no dead-zone, limits never reached, heading 0.
# The vessel starts at the set-point with 1 m/s surge speed; the PID (triple pole
# at -w: Kp = 3 m w^2, Kd = 3 m w, Ki = m w^3) stops and returns it. A higher w
# lowers the RMS error and raises the total variation of the force: the cost
# has an interior minimum in w.
M_SURGE, V0, T, DT, LIMIT = 1000.0, 1.0, 60.0, 0.1, 5000.0
SCALE, EW, VW = 0.05, 0.1, 5000.0

LINEAR = {
    "name": "linear-surge",
    "vessel": {"mass": [[M_SURGE, 0.0, 0.0], [0.0, M_SURGE, 0.0], [0.0, 0.0, 1.0e5]],
               "linear_damping": [[0.0] * 3] * 3, "quadratic_damping": [0.0, 0.0, 0.0]},
    "actuator": {"limit": [LIMIT, LIMIT, 5.0e5]},
    "reference": {"setpoint": [0.0, 0.0, 0.0]},
    "simulation": {"duration": T, "controller_period": DT, "initial_velocity": [V0, 0.0, 0.0]},
    "montecarlo": {"scale_range": [1.0, 1.0]},
    "tune": {"parameters": {"bandwidth": [0.02, 1.0]}, "error_scale": [SCALE, SCALE, 0.1],
             "energy_weight": EW, "variation_weight": VW, "population": 8, "heldout_draws": 1},
    "controller": [{"name": "pid", "type": "pid"}],
}


def reference_cost(w: float) -> float:
    """The cost J of the linear case, simulated with SciPy's exact zero-order-hold discretisation."""
    a = np.zeros((3, 3))
    a[0, 1] = 1.0
    a[1, 2] = 1.0 / M_SURGE
    e = scipy.linalg.expm(a * DT)
    ad, bd = e[:2, :2], e[:2, 2]
    kp, kd, ki = 3 * M_SURGE * w**2, 3 * M_SURGE * w, M_SURGE * w**3
    k_max = int(round(T / DT))
    x, integral = np.array([0.0, V0]), 0.0
    pos, force = [], []
    for k in range(k_max + 1):
        tau = -kp * x[0] - kd * x[1] - ki * integral
        assert abs(tau) < LIMIT  # no saturation, so no anti-windup
        pos.append(x[0])
        if k == k_max:
            break
        force.append(tau)
        integral += DT * x[0]
        x = ad @ x + bd * tau
    pos, force = np.array(pos), np.array(force)
    rms = math.sqrt(np.mean(pos**2))
    energy = np.sum(np.abs(force)) * DT
    tv = np.sum(np.abs(np.diff(force)))
    return rms / SCALE + EW * energy / (LIMIT * T) + VW * tv / (LIMIT * T)


def test_finds_the_known_optimum_bandwidth_of_a_linear_plant():
    opt = scipy.optimize.minimize_scalar(reference_cost, bounds=(0.02, 1.0), method="bounded",
                                         options={"xatol": 1e-7})
    assert 0.05 < opt.x < 0.95  # interior: the test means something
    sc = parse_scenario(LINEAR)
    res, _ = tune_controller(sc, 0, budget=96, draws=2, seed=3)
    w = res.best_options["bandwidth"]
    assert isinstance(w, float)
    assert w == pytest.approx(opt.x, rel=0.02)
    # the tuner's cost is the formula, evaluated on shipdp's own simulation
    assert res.best_training_cost == pytest.approx(reference_cost(w), rel=1e-9)
    assert res.best_training_cost <= opt.fun * (1 + 1e-4)
    assert at_bounds(res) == []



def test_cma_draws_from_the_seeded_stream_and_leaves_numpy_global_state_alone():
    sc = parse_scenario(LINEAR)
    np.random.seed(12345)
    before = np.random.get_state()
    a, _ = tune_controller(sc, 0, budget=24, draws=1, seed=3)
    after = np.random.get_state()
    assert before[0] == after[0] and np.array_equal(before[1], after[1]) and before[2:] == after[2:]
    np.random.seed(999)  # another global state: the same tuning
    b, _ = tune_controller(sc, 0, budget=24, draws=1, seed=3)
    assert a.best_options == b.best_options and a.generations == b.generations
    c, _ = tune_controller(sc, 0, budget=24, draws=1, seed=4)  # another seed: other samples
    assert [g["median"] for g in c.generations] != [g["median"] for g in a.generations]

def test_an_optimum_beyond_the_range_is_reported_at_the_bound():
    opt = scipy.optimize.minimize_scalar(reference_cost, bounds=(0.02, 1.0), method="bounded")
    hi = 0.5 * opt.x  # the range stops below the optimum
    doc = {**LINEAR, "tune": {**LINEAR["tune"], "parameters": {"bandwidth": [0.02, hi]}}}
    res, _ = tune_controller(parse_scenario(doc), 0, budget=48, draws=1, seed=3)
    assert res.best_options["bandwidth"] == pytest.approx(hi, rel=1e-2)
    (b,) = at_bounds(res)
    assert b["bound"] == "high" and b["option"] == "bandwidth"


# ---------------------------------------------------------------------------- per-vessel gains
SMALL = {
    "name": "small",
    "vessel": {"preset": "xia2013"},
    "actuator": {"limit": [2e5, 1.5e5, 1.5e7], "deadzone_plus": [6e4, 6e4, 6e4], "deadzone_minus": [5e4, 5e4, 5e4]},
    "environment": {"bias_amplitude": [2.5e4, 2.5e4, 2.5e5], "bias_frequency": 0.1,
                    "gauss_markov_sigma": [1e4, 1e4, 1e5]},
    "reference": {"setpoint": [2.0, 1.0, 5.0], "max_velocity": [0.06094, 0.006365, 0.005351]},
    "simulation": {"duration": 8.0, "controller_period": 0.05},
    "controller": [{"name": "pid", "type": "pid"},
                   {"name": "proposed", "type": "rbfnn-backstepping"},
                   {"name": "oracle", "type": "backstepping", "robust_term": "tanh"}],
}

PER_VESSEL = {
    "pid": {"bandwidth": np.array([[0.1, 0.2, 0.3], [0.05, 0.08, 0.5], [0.3, 0.3, 0.1]]),
            "ki": np.array([[1e4, 2e4, 1e6], [0.0, 3e4, 2e6], [5e3, 1e3, 1e5]])},
    "proposed": {"bandwidth": np.array([[0.1, 0.2, 0.3], [0.05, 0.08, 0.5], [0.3, 0.3, 0.1]]),
                 "adaptation_rate": np.array([[1e5, 2e5, 1e9], [3e5, 1e5, 2e9], [1e4, 1e4, 1e8]]),
                 "kappa": np.array([[1e-3] * 3, [1e-2] * 3, [5e-4] * 3]), "mu": np.array([0.2, 0.5, 1.0])},
    "oracle": {"lambda1": np.array([[0.1] * 3, [0.2] * 3, [0.05] * 3]), "mu": np.array([0.3, 0.6, 0.9]),
               "gamma": np.array([[1e5, 1e5, 1e9], [2e5, 2e5, 3e9], [5e4, 5e4, 1e8]])},
}


@pytest.mark.parametrize("name", list(PER_VESSEL))
def test_per_vessel_gains_in_one_batch_equal_single_runs(name):
    sc = parse_scenario(SMALL)
    rt = build_runtime(sc)
    runs = np.arange(3)
    plant, _ = draw_plants(sc, rt.plant, 7, runs)
    gains = PER_VESSEL[name]
    base = rt.controllers[name]

    def run(plant, ctrl, rows):
        rngs = [np.random.Generator(np.random.PCG64(np.random.SeedSequence(7, spawn_key=(2, int(r))))) for r in rows]
        return simulate(plant, ctrl, rt.reference, rt.settings, initial_eta=rt.initial_eta, initial_nu=rt.initial_nu,
                        nominal=rt.nominal, on_divergence="mask", rngs=rngs)

    batch = run(plant, dataclasses.replace(base, **gains), runs)
    for i in runs:
        one = run(plant.take(np.array([i])), dataclasses.replace(base, **{k: v[i] for k, v in gains.items()}), [i])
        np.testing.assert_array_equal(batch.eta[i], one.eta[0])  # the same bytes whatever the batch
        np.testing.assert_array_equal(batch.tau_cmd[i], one.tau_cmd[0])
        for f in ("rms_error", "control_energy", "control_total_variation"):
            np.testing.assert_array_equal(getattr(batch.metrics, f)[i], getattr(one.metrics, f)[0])
    # and the gains did make the vessels differ (a shared gain would pass the loop above too)
    assert not np.allclose(batch.metrics.rms_error[0], batch.metrics.rms_error[1], rtol=1e-3)


# ---------------------------------------------------------------------------- draws
def test_heldout_and_training_draws_never_overlap():
    tr, ho = training_runs(10_000), heldout_runs(10_000)
    assert not set(tr.tolist()) & set(ho.tolist())
    assert ho.min() == HELDOUT_OFFSET > tr.max()
    sc = parse_scenario({**SMALL, "montecarlo": {"perturb_disturbance": True}})
    rt = build_runtime(sc)
    _, ft = draw_plants(sc, rt.plant, 5, tr[:64])
    _, fh = draw_plants(sc, rt.plant, 5, ho[:64])
    a = ft["mass_factor"].reshape(64, -1)
    b = fh["mass_factor"].reshape(64, -1)
    # no held-out plant equals any training plant
    assert np.min(np.abs(a[:, None, :] - b[None, :, :]).max(axis=2)) > 1e-6


# ---------------------------------------------------------------------------- the command
SHORT = Path(__file__).resolve().parents[2] / "examples" / "xia2013-feasible-reference.toml"


@pytest.fixture
def short_scenario(tmp_path) -> Path:
    doc = tomllib.loads(SHORT.read_text())
    doc["simulation"]["duration"] = 4.0
    doc["tune"] = {"parameters": {"bandwidth": [0.05, 0.5], "mu": [0.1, 2.0]}, "population": 4, "heldout_draws": 3}
    doc["controller"] = [{"name": "proposed", "type": "rbfnn-backstepping"}, {"name": "pid", "type": "pid"}]
    p = tmp_path / "short.toml"
    p.write_text(to_toml(doc))
    return p


def run(argv, capsys):
    code = main(argv)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_same_seed_same_bytes_and_tuned_toml_runs(short_scenario, tmp_path, capsys):
    outs = [tmp_path / "a", tmp_path / "b"]
    for o in outs:
        code, stdout, err = run(["tune", str(short_scenario), "--controller", "proposed", "--budget", "8",
                                 "--draws", "2", "--seed", "4", "--out", str(o)], capsys)
        assert code == 0, err
    a, b = (o / "tuning.json" for o in outs)
    assert a.read_bytes() == b.read_bytes()
    assert (outs[0] / "tuned.toml").read_bytes() == (outs[1] / "tuned.toml").read_bytes()
    doc = json.loads(a.read_text())
    assert len(doc["generations"]) == 2 and doc["optimizer"]["evaluations"] == 8
    assert str(HELDOUT_OFFSET) in doc["draws"]["heldout"]["stream"]
    for who in ("tuned", "default"):
        for where in ("training", "heldout"):
            s = doc["evaluation"][who][where]
            assert set(s) >= {"cost", "tracking", "energy", "variation"}
    # tuned.toml is a valid scenario carrying the best options
    sc = load_scenario(outs[0] / "tuned.toml")
    entry = sc.controller[resolve_controller(sc, "proposed")].options()
    assert entry["mu"] == doc["best"]["options"]["mu"]
    assert entry["bandwidth"] == doc["best"]["options"]["bandwidth"]
    assert (outs[0] / "convergence.png").stat().st_size > 0
    code, _, err = run(["simulate", str(outs[0] / "tuned.toml"), "--out", str(tmp_path / "sim"), "--no-plots"],
                       capsys)
    assert code == 0, err


@pytest.mark.parametrize("table, key, words", [
    ({"parameters": {"bandwidth": [0.5, 0.05]}}, "tune.parameters.bandwidth", "reversed"),
    ({"parameters": {"no_such_gain": [0.1, 1.0]}}, "tune.parameters.no_such_gain", "unknown parameter"),
    ({"parameters": {"lambda1": [0.1, 1.0]}}, "tune.parameters.lambda1", "has no option"),
    ({"parameters": {"kp": [[-1.0, 1.0], [1.0, 2.0], [1.0, 2.0]]}}, "tune.parameters.kp", "rejected"),
    ({"parameters": {"bandwidth": [0.1]}}, "tune.parameters.bandwidth", "[low, high]"),
    ({"error_scale": [0.05, 0.0, 0.1]}, "tune.error_scale", "> 0"),
    ({"populaton": 4}, "tune.populaton", "unknown key"),
])
def test_bad_tune_table_one_line_exit_2_nothing_written(short_scenario, tmp_path, capsys, table, key, words):
    doc = tomllib.loads(short_scenario.read_text())
    doc["tune"] = table
    p = tmp_path / "bad.toml"
    p.write_text(to_toml(doc))
    out = tmp_path / "out"
    code, _, err = run(["tune", str(p), "--controller", "pid", "--budget", "4", "--draws", "1", "--out", str(out)],
                       capsys)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and key in lines[0] and words in lines[0], err
    assert not out.exists()


def test_unknown_controller_exit_2(short_scenario, tmp_path, capsys):
    code, _, err = run(["tune", str(short_scenario), "--controller", "nope", "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and "--controller" in err and len(err.strip().splitlines()) == 1


def test_pareto_writes_one_row_per_energy_weight(short_scenario, tmp_path, capsys):
    out = tmp_path / "p"
    code, _, err = run(["tune", str(short_scenario), "--controller", "proposed", "--budget", "4", "--draws", "1",
                        "--seed", "2", "--pareto", "2", "--out", str(out)], capsys)
    assert code == 0, err
    import csv
    rows = list(csv.DictReader((out / "pareto.csv").open()))
    assert [float(r["energy_weight"]) for r in rows] == pytest.approx([0.1 * 0.01, 0.1 * 100.0])
    assert [float(r["variation_weight"]) for r in rows] == pytest.approx([0.01 * 0.01, 0.01 * 100.0])
    doc = json.loads((out / "tuning.json").read_text())
    assert doc["pareto"]["weightings"] == 2
    for r in rows:
        # the held-out cost is made of the reported terms: J = tracking + w_e effort + w_v roughness
        assert r["diverged"] == "0"
        parts = float(r["tracking"]) + float(r["energy_weight"]) * float(r["effort"]) \
            + float(r["variation_weight"]) * float(r["roughness"])
        assert float(r["heldout_cost"]) == pytest.approx(parts, rel=1e-8)
    assert (out / "pareto.png").stat().st_size > 0


def test_without_a_tune_table_the_bandwidth_per_axis_is_searched():
    from shipdp.studies.tuning.tuner import search_space
    sc = load_scenario(SHORT)
    assert sc.tune is None
    space = search_space(sc, resolve_controller(sc, "pid"))
    assert [(d.option, d.axis, d.low, d.high, d.log) for d in space.dims] == [
        ("bandwidth", a, 0.02, 0.5, True) for a in range(3)]
    # the search starts from the option the controller runs with (the type's default 0.1 rad/s), on the log scale
    sc = parse_scenario({**sc.model_dump(mode="json", exclude_unset=True),
                         "tune": {"parameters": {"bandwidth": [0.05, 0.5]}}})
    space = search_space(sc, resolve_controller(sc, "pid"))
    np.testing.assert_allclose(space.start(), [math.log(0.1 / 0.05) / math.log(0.5 / 0.05)])


@pytest.mark.slow
def test_tuned_pid_beats_default_on_heldout_plants_of_the_paper_case():
    sc = load_scenario(SHORT)  # 300 s, the paper's plant, no [tune] table
    from shipdp.studies.tuning.workflow import heldout_comparison, tune_and_judge
    out = tune_and_judge(sc, resolve_controller(sc, "pid"), budget=48, draws=4, seed=5,
                         tune=parse_scenario({**sc.model_dump(mode="json", exclude_unset=True),
                                              "tune": {"heldout_draws": 8}}).tune)
    c = heldout_comparison(out)
    assert c["plants_neither_diverged"] >= 6
    assert c["tuned_beats_default"] and c["cost_tuned"] < 0.5 * c["cost_default"]


@pytest.mark.parametrize("sea", [
    {"wind": {"mean_speed": 1.0, "direction_deg": 0.0, "gust": "harris"}},  # found by the CLI fuzz test
    {"waves": {"significant_height": 1.0, "peak_period": 8.0, "direction_deg": 30.0}},
])
def test_tuning_in_a_random_sea_without_a_bias_process_runs(tmp_path, capsys, sea):
    """Gusts or waves alone are random too: the tuner draws their generators, not only the bias's."""
    doc = {"name": "sea", "vessel": {"preset": "xia2013"}, "actuator": {"limit": [2e5, 1.5e5, 1.5e7]},
           "environment": sea, "reference": {"setpoint": [1.0, 0.5, 5.0], "natural_frequency": [0.05] * 3},
           "simulation": {"duration": 2.0, "controller_period": 0.1, "seed": 0},
           "controller": [{"name": "c", "type": "pid"}],
           "tune": {"parameters": {"bandwidth": [0.0625, 0.2]}, "population": 2, "heldout_draws": 2}}
    path = tmp_path / "s.toml"
    path.write_text(to_toml(doc), encoding="utf-8")
    code, _, err = run(["tune", str(path), "--controller", "c", "--budget", "2", "--draws", "1",
                        "--out", str(tmp_path / "o")], capsys)
    assert code == 0, err
    cost = json.loads((tmp_path / "o" / "tuning.json").read_text())["evaluation"]["tuned"]["training"]["cost"]
    assert math.isfinite(cost)
