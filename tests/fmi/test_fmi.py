"""FMI 2.0 co-simulation export: the vessel FMU in fmpy against simulate, and vessel + controller FMUs closing
the loop in a fixed-step master written with fmpy's FMU2Slave API.

pythonfmu and fmpy are the ``fmi`` extra; CI installs them for the slow suite (building an FMU and loading it
takes a few seconds), so these are slow tests and never skipped.
"""

from __future__ import annotations

import platform
import tomllib
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave

import shipdp
from shipdp.cli import main
from shipdp.config.toml import to_toml

pytestmark = pytest.mark.slow
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
DURATION = 20.0


def _scenario(tmp_path: Path, name: str = "xia2013-north-sea.toml") -> tuple[Path, dict]:
    d = tomllib.loads((EXAMPLES / name).read_text())
    d["simulation"]["duration"] = DURATION
    p = tmp_path / "s.toml"
    p.write_text(to_toml(d))
    return p, d


def _export(tmp_path: Path, scenario: Path, part: str, *extra: str) -> Path:
    out = tmp_path / f"{part}.fmu"
    assert main(["export-fmu", str(scenario), "--part", part, "--out", str(out), *extra]) == 0
    return out


@pytest.fixture(scope="module")
def sea(tmp_path_factory):
    """The north-sea scenario (waves, wind, current, a sensor and an observer), its run and its two FMUs."""
    tmp = tmp_path_factory.mktemp("fmi")
    p, d = _scenario(tmp)
    name = d["controller"][0]["name"]
    res = shipdp.run(d, controllers=[name])[name]
    return p, d, res, _export(tmp, p, "vessel"), _export(tmp, p, "controller")


def test_vessel_fmu_with_the_recorded_command_matches_simulate(sea):
    _, d, res, vessel, _ = sea
    dt = d["simulation"]["controller_period"]
    t, cmd = res.t, res.tau_cmd[0]
    rows = np.array([(ti, *c) for ti, c in zip(t, cmd)],
                    dtype=[("time", float), ("tau_x", float), ("tau_y", float), ("tau_psi", float)])
    out = simulate_fmu(str(vessel), start_time=0.0, stop_time=float(t[-1]), step_size=dt, output_interval=dt,
                       input=rows, output=["x", "y", "psi", "u", "v", "r"])
    eta = np.stack([out["x"], out["y"], out["psi"]], axis=1)
    nu = np.stack([out["u"], out["v"], out["r"]], axis=1)
    assert eta.shape == res.eta[0].shape
    # the same transition code, the same seeded sea: equal to round-off (stated tolerance 1e-9 m, 1e-12 rad)
    np.testing.assert_allclose(eta[:, :2], res.eta[0, :, :2], rtol=0, atol=1e-9)
    np.testing.assert_allclose(eta[:, 2], res.eta[0, :, 2], rtol=0, atol=1e-12)
    np.testing.assert_allclose(nu, res.nu[0], rtol=0, atol=1e-9)
    assert np.ptp(eta[:, 0]) > 0.01  # it moved: the comparison is not of two constants


def _slave(path: Path, tmp: Path, name: str):
    md = read_model_description(str(path))
    unzipped = extract(str(path), unzipdir=str(tmp / name))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


def cosimulate(vessel: Path, controller: Path, dt: float, steps: int, tmp: Path) -> np.ndarray:
    """A fixed-step master: at each t_k the vessel's measurement goes to the controller, whose command (a
    direct function of it) goes to the vessel; then both step by dt. Returns the true pose at t_0 .. t_K."""
    v, vr = _slave(vessel, tmp, "vessel")
    c, cr = _slave(controller, tmp, "controller")
    meas = [f"{n}_meas" for n in ("x", "y", "psi", "u", "v", "r")]
    force = ["tau_x", "tau_y", "tau_psi"]
    poses = []
    try:
        for k in range(steps + 1):
            poses.append(v.getReal([vr[n] for n in ("x", "y", "psi")]))
            if k == steps:
                break
            c.setReal([cr[n] for n in meas], v.getReal([vr[n] for n in meas]))
            v.setReal([vr[n] for n in force], c.getReal([cr[n] for n in force]))
            v.doStep(currentCommunicationPoint=k * dt, communicationStepSize=dt)
            c.doStep(currentCommunicationPoint=k * dt, communicationStepSize=dt)
    finally:
        for fmu in (v, c):
            fmu.terminate()
            fmu.freeInstance()
    return np.array(poses)


def test_vessel_and_controller_fmus_close_the_loop_like_simulate(sea, tmp_path):
    _, d, res, vessel, controller = sea
    dt = d["simulation"]["controller_period"]
    eta = cosimulate(vessel, controller, dt, res.t.shape[0] - 1, tmp_path)
    np.testing.assert_allclose(eta[:, :2], res.eta[0, :, :2], rtol=0, atol=1e-9)
    np.testing.assert_allclose(eta[:, 2], res.eta[0, :, 2], rtol=0, atol=1e-12)
    assert np.abs(eta[-1, :2] - eta[0, :2]).max() > 0.01


def test_export_fmu_refuses_bad_input_and_writes_nothing(tmp_path, capsys):
    p, _ = _scenario(tmp_path, "xia2013-pid.toml")
    assert main(["export-fmu", str(p), "--part", "hull", "--out", str(tmp_path / "a.fmu")]) == 2
    assert main(["export-fmu", str(p), "--part", "vessel", "--out", str(tmp_path / "a.zip")]) == 2
    assert main(["export-fmu", str(p), "--part", "vessel", "--controller", "nope",
                 "--out", str(tmp_path / "a.fmu")]) == 2
    err = capsys.readouterr().err
    assert "--part: 'hull'" in err and "must end in .fmu" in err and "no controller 'nope'" in err
    assert sorted(q.name for q in tmp_path.iterdir()) == ["s.toml"]


@pytest.mark.skipif(platform.system() != "Linux" or platform.machine() != "x86_64",
                    reason="libcosimpy (the Open Simulation Platform's libcosim) ships wheels for Linux x86-64 "
                           "here; the test extra installs it there only")
def test_the_open_simulation_platform_closes_the_loop(sea, tmp_path):
    """libcosim (OSP) exchanges values between steps (Jacobi style): the loop runs with one period of delay,
    so it is near simulate, not equal (the docs say so)."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    _, d, res, vessel, controller = sea
    dt = d["simulation"]["controller_period"]
    ex = CosimExecution.from_step_size(step_size=round(dt * 1e9))  # ns
    vi = ex.add_local_slave(CosimLocalSlave(fmu_path=str(vessel), instance_name="vessel"))
    ci = ex.add_local_slave(CosimLocalSlave(fmu_path=str(controller), instance_name="controller"))
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(vi)}
    cr = {v.name.decode(): v.reference for v in ex.slave_variables(ci)}
    for n in ("x", "y", "psi", "u", "v", "r"):
        ex.connect_real_variables(vi, vr[f"{n}_meas"], ci, cr[f"{n}_meas"])
    for n in ("tau_x", "tau_y", "tau_psi"):
        ex.connect_real_variables(ci, cr[n], vi, vr[n])
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    steps = res.t.shape[0] - 1
    eta = []
    for _ in range(steps):
        ex.step()
        eta.append(obs.last_real_values(vi, [vr["x"], vr["y"], vr["psi"]]))
    eta = np.array(eta)
    travel = np.ptp(res.eta[0, :, :2], axis=0)
    err = np.abs(eta - res.eta[0, 1:]).max(axis=0)
    assert np.all(err[:2] < 0.05 * travel), (err, travel)  # within 5 % of the travel over the run
    assert err[2] < 0.05 * max(np.ptp(res.eta[0, :, 2]), 1e-4)


def test_an_fmu_is_the_same_bytes_each_build_and_its_guid_names_its_content(sea, tmp_path):
    import zipfile

    p, d, _, vessel, controller = sea
    again = _export(tmp_path, p, "vessel")
    assert again.read_bytes() == vessel.read_bytes()
    guids = {read_model_description(str(f)).guid for f in (vessel, controller)}
    assert len(guids) == 2  # two parts, two guids
    d2 = {**d, "simulation": {**d["simulation"], "seed": d["simulation"]["seed"] + 1}}
    p2 = tmp_path / "other.toml"
    p2.write_text(to_toml(d2))
    assert read_model_description(str(_export(tmp_path / "..", p2, "vessel"))).guid not in guids
    with zipfile.ZipFile(vessel) as z:
        assert {i.date_time for i in z.infolist()} == {(1980, 1, 1, 0, 0, 0)}
        assert b"generationDateAndTime" not in z.read("modelDescription.xml")
