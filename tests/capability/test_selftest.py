"""The [6.1.3.10] self-tests against solutions computed here, independently of the simulator:
the free-floating vessel drifts with the current, and full thrust settles where thrust equals damping
(plus the Coriolis and centripetal forces when the vessel has them; the supply preset is Fossen's linear DP
model, without) and follows the first-order surge equation until then."""

from __future__ import annotations

import csv
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from shipdp.cli import main
from shipdp.commands import selftest
from shipdp.config.scenario import build_runtime, parse_scenario

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "supply-vessel-capability.toml"

# the supply vessel of Fossen, Sagatun and Sorensen (1996) in the bis system (MSS supply.m):
# M = m T^-1 M'' T^-1, D = m sqrt(g / L) T^-1 D'' T^-1, T^-1 = diag(1, 1, L)
L, G, MASS = 76.2, 9.81, 6000e3
TI = np.diag([1.0, 1.0, L])
M = MASS * TI @ np.array([[1.1274, 0, 0], [0, 1.8902, -0.0744], [0, -0.0744, 0.1278]]) @ TI
D = MASS * math.sqrt(G / L) * TI @ np.array([[0.0358, 0, 0], [0, 0.1183, -0.0124], [0, -0.0041, 0.0308]]) @ TI


def coriolis(nu):
    """Fossen (2021) 3-DOF C(nu) nu of rigid body and added mass for a symmetric M."""
    u, v, r = nu
    py = M[1, 1] * v + M[1, 2] * r
    px = M[0, 0] * u
    return np.array([-py * r, px * r, py * u - px * v])


@pytest.fixture(scope="module")
def scenario():
    d = tomllib.loads(EXAMPLE.read_text())
    d["simulation"]["controller_period"] = 0.5  # the self-tests' own step; faster, same physics
    sc = parse_scenario(d)
    return sc, build_runtime(sc)


def test_free_vessel_drifts_at_the_current_velocity(scenario):
    sc, rt = scenario
    t, xs, loads = selftest.free_floating(sc, rt, "current", duration=600.0)
    for i, d in enumerate(selftest.SELFTEST_DIRECTIONS_DEG):
        to = math.radians(d + 180.0)  # from d: flows towards d + 180 deg (north, east)
        want = selftest.FREE_CURRENT * np.array([math.cos(to), math.sin(to)])
        psi, u, v = xs[i, -1, 2], xs[i, -1, 3], xs[i, -1, 4]
        over_ground = np.array([math.cos(psi) * u - math.sin(psi) * v, math.sin(psi) * u + math.cos(psi) * v])
        np.testing.assert_allclose(over_ground, want, atol=0.01)
        # the current's load on the vessel at rest, heading north: D nu_c of the linear DP model
        nu_c = np.array([want[0], want[1], 0.0])
        np.testing.assert_allclose(loads["current"][i, 0], D @ nu_c, rtol=1e-9, atol=1e-6)


@pytest.fixture(scope="module")
def thrust_rows(scenario, tmp_path_factory):
    sc, rt = scenario
    d = tmp_path_factory.mktemp("selftest")
    files = selftest._thrust_test(sc, rt, d)
    assert {p.name for p in files} == {"thrust.csv", "thrust.png"}
    rows: dict[str, list[dict]] = {}
    with (d / "thrust.csv").open() as f:
        for r in csv.DictReader(f):
            rows.setdefault(r["test"], []).append({k: float(v) for k, v in r.items() if k != "test"})
    return rows


@pytest.mark.slow
def test_full_thrust_to_starboard_settles_where_thrust_balances_damping(scenario, thrust_rows):
    _, rt = scenario
    with_c = bool(np.asarray(rt.plant.vessel.coriolis).ravel()[0])
    end = thrust_rows["full thrust starboard"][-1]
    tau = np.array([end["tau_x"], end["tau_y"], end["tau_psi"]])
    nu = fsolve(lambda n: D @ n + (coriolis(n) if with_c else 0.0) - tau, np.linalg.solve(D, tau), xtol=1e-12)
    got = np.array([end["u"], end["v"], math.radians(end["r_deg_s"])])
    np.testing.assert_allclose(got, nu, rtol=2e-3, atol=1e-5)
    assert nu[1] > 1.0  # a real sway speed, not a trivial zero


@pytest.mark.slow
def test_full_thrust_ahead_follows_the_surge_equation(thrust_rows):
    rows = thrust_rows["full thrust ahead"]
    t = np.array([r["t"] for r in rows])
    tau_x = np.array([r["tau_x"] for r in rows])
    u = np.array([r["u"] for r in rows])
    early = t <= 100.0
    # M11 u_dot = tau_x(t) - D11 u with the recorded delivered thrust (sway and yaw still zero)
    sol = solve_ivp(lambda s, y: [(np.interp(s, t, tau_x) - D[0, 0] * y[0]) / M[0, 0]], (0.0, 100.0), [0.0],
                    t_eval=t[early], rtol=1e-9, atol=1e-9, max_step=0.5)
    np.testing.assert_allclose(u[early], sol.y[0], rtol=0.02, atol=0.05)
    # the speed where the full thrust equals the damping, which the linear DP model heads for
    assert tau_x[-1] / D[0, 0] > u[early].max()


def test_selftest_command_bad_input_writes_nothing(tmp_path, capsys):
    out = tmp_path / "st"
    assert main(["selftest", str(EXAMPLE), "--out", str(out), "--controller", "nobody"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--controller" in err[0]
    assert not out.exists()


@pytest.mark.slow
def test_selftest_command_writes_every_test(tmp_path):
    out = tmp_path / "st"
    assert main(["selftest", str(EXAMPLE), "--out", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    for stem in ("thrust", "setpoint", "free-current", "free-wind", "free-waves"):
        assert f"{stem}.csv" in names and f"{stem}.png" in names
    assert "provenance.json" in names and "INCOMPLETE" not in names
    assert all(p.exists() for p in selftest.selftest_files(out))  # the list Level 3 reports them by
    with (out / "setpoint.csv").open() as f:
        rows = [r for r in csv.DictReader(f) if r["test"] == "set-point 10 m surge"]
    assert abs(float(rows[-1]["dev_x"])) < 1.0  # the controller brought the vessel to the new set-point
