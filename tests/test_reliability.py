"""Numerical faults, plausibility warnings, safe outputs and provenance."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from pydantic import BaseModel, ConfigDict

from process_table import HAVE_PROC, alive, children
from shipdp.cli import main
from shipdp.controllers import registered
from shipdp.io.files import column_name

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


class _NaNOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    after: float


@dataclass(frozen=True)
class _NaNAfter:
    """Holds zero force, then returns NaN from ``after`` seconds on."""

    after: float

    def init(self, ctx, meas, ref):
        return None

    def step(self, state, meas, ref):
        cmd = np.zeros((meas.eta.shape[0], 3))
        if meas.t >= self.after:
            cmd[:] = np.nan
        return cmd, state


@pytest.fixture(autouse=True)
def _nan_type():
    with registered("test-nan-after", _NaNOptions, lambda o: _NaNAfter(o.after)):
        yield


def _scenario(tmp_path, extra_controllers="", duration=10.0, max_velocity="[0.05, 0.012, 0.005]"):
    text = (EXAMPLES / "xia2013-pid.toml").read_text()
    text = text.replace("duration = 300.0", f"duration = {duration}")
    text = text.replace("max_velocity = [0.05, 0.012, 0.005]", f"max_velocity = {max_velocity}")
    p = tmp_path / "s.toml"
    p.write_text(text + extra_controllers)
    return p


def test_divergence_exits_3_and_marks_partial_data(tmp_path, capsys):
    p = _scenario(tmp_path, '\n[[controller]]\nname = "bad"\ntype = "test-nan-after"\nafter = 2.0\n')
    out = tmp_path / "out"
    code = main(["simulate", str(p), "--out", str(out), "--no-plots"])
    err = capsys.readouterr().err
    assert code == 3
    assert "'bad'" in err and "t = 2.000 s" in err and "vessel 0" in err and "command" in err
    assert (out / "INCOMPLETE").exists()
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["complete"] is False
    assert doc["controllers"]["bad"]["complete"] is False
    assert doc["controllers"]["bad"]["divergence"] == {"t": 2.0, "vessel": 0, "quantity": "command"}
    assert doc["controllers"]["pid"]["complete"] is True  # the other controllers still ran in full
    with open(out / "timeseries.csv", newline="") as fh:
        rows = [{column_name(k): v for k, v in r.items()} for r in csv.DictReader(fh)]
    bad_t = [float(r["t"]) for r in rows if r["controller"] == "bad"]
    pid_t = [float(r["t"]) for r in rows if r["controller"] == "pid"]
    assert max(bad_t) < 2.0 and len(pid_t) == 201
    assert all(np.isfinite(float(r["tau_cmd_x"])) for r in rows if r["controller"] == "bad")


def test_complete_run_has_no_marker_and_provenance(tmp_path, capsys):
    p = _scenario(tmp_path)
    out = tmp_path / "ok"
    assert main(["simulate", str(p), "--out", str(out), "--no-plots", "--force"]) == 0
    capsys.readouterr()
    assert not (out / "INCOMPLETE").exists()
    prov = json.loads((out / "provenance.json").read_text())
    for k in ("shipdp_version", "git_revision", "python_version", "numpy_version", "scenario_hash", "seed",
              "argv", "timestamp_utc"):
        assert k in prov
    doc = json.loads((out / "metrics.json").read_text())
    assert "timestamp" not in json.dumps(doc)
    # a stale marker from an earlier failed run is cleared by a later complete run
    (out / "INCOMPLETE").write_text("old")
    assert main(["simulate", str(p), "--out", str(out), "--no-plots", "--force"]) == 0
    assert not (out / "INCOMPLETE").exists()


def test_plausibility_warnings_named_printed_once_and_recorded(tmp_path, capsys):
    # unlimited reference velocity: the paper's yaw demand is infeasible
    p = _scenario(tmp_path, max_velocity="[1.0, 1.0, 1.0]")
    text = p.read_text().replace("controller_period = 0.05", "controller_period = 0.5")
    text = text.replace("deadzone_plus = [6e4, 6e4, 6e4]", "deadzone_plus = [6e4, 6e4, 2e7]")
    p.write_text(text)
    out = tmp_path / "w"
    assert main(["simulate", str(p), "--out", str(out), "--no-plots"]) == 0
    err = capsys.readouterr().err
    doc = json.loads((out / "metrics.json").read_text())
    names = [w["name"] for w in doc["warnings"]]
    assert {"infeasible-reference", "controller-period-long", "deadzone-exceeds-limit"} <= set(names)
    for w in doc["warnings"]:
        assert err.count(w["message"]) == 1


def _sigint_as_from_a_terminal() -> None:
    """Run in a child before exec: a job started in the background by a shell without job control inherits
    SIGINT ignored (POSIX), and Python keeps an ignored SIGINT; a terminal's Ctrl-C reaches a default one."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _spawn(args, **kw):
    import subprocess
    import sys
    return subprocess.Popen([sys.executable, "-m", "shipdp", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, **kw)


def test_killed_montecarlo_resumes_to_identical_dataset(tmp_path):
    import signal
    import time
    p = _scenario(tmp_path, duration=20.0)
    text = p.read_text().split("[[controller]]")[0] + '[[controller]]\nname = "pid"\ntype = "pid"\n'
    p.write_text(text)
    args = ["montecarlo", str(p), "--runs", "24", "--seed", "5", "--chunk-size", "3", "--workers", "1"]
    ref = tmp_path / "ref"
    r = _spawn(args + ["--out", str(ref)])
    assert r.wait(timeout=300) == 0, r.stderr.read()
    out = tmp_path / "killed"
    proc = _spawn(args + ["--out", str(out)])
    deadline = time.time() + 120
    while time.time() < deadline and not list((out / ".sweep").glob("chunk_*.npz")):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    done = list((out / ".sweep").glob("chunk_*.npz"))
    assert 1 <= len(done) < 8, "the kill must land mid-sweep"
    assert not (out / "runs.nc").exists()
    # the same command resumes, and a different seed is refused
    other = _spawn([*args[:5], "6", *args[6:], "--out", str(out)])
    assert other.wait(timeout=60) == 2
    again = _spawn(args + ["--out", str(out)])
    assert again.wait(timeout=300) == 0, again.stderr.read()
    assert (out / "runs.nc").read_bytes() == (ref / "runs.nc").read_bytes()
    assert (out / "summary.csv").read_bytes() == (ref / "summary.csv").read_bytes()
    assert not (out / ".sweep").exists()
    # a finished sweep is not resumed again
    final = _spawn(args + ["--out", str(out)])
    assert final.wait(timeout=60) == 2


# --------------------------------------------------------------------------- worker processes

_children, _alive = children, alive


def _long_sweep(tmp_path, controllers=1):
    p = _scenario(tmp_path, duration=300.0)
    p.write_text(p.read_text().split("[[controller]]")[0] + '[[controller]]\nname = "pid"\ntype = "pid"\n')
    return p


linux = pytest.mark.skipif(not HAVE_PROC, reason="reads the process table from /proc")


@linux
@pytest.mark.parametrize("sig", ["SIGINT", pytest.param("SIGTERM", marks=pytest.mark.slow),
                                 pytest.param("SIGKILL", marks=pytest.mark.slow)])
def test_montecarlo_workers_die_with_their_parent(tmp_path, sig):
    """Interrupted, terminated or killed, ``montecarlo --workers 2`` leaves no worker behind, and the
    caller's pipes close with it (a worker holding them would hang a caller that reads them)."""
    import signal
    import subprocess
    import sys
    import time
    p = _long_sweep(tmp_path)
    out = tmp_path / "mc"
    proc = subprocess.Popen([sys.executable, "-m", "shipdp", "montecarlo", str(p), "--runs", "4000", "--workers", "2",
                             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=_sigint_as_from_a_terminal)
    deadline = time.time() + 120
    kids: list[int] = []
    while time.time() < deadline and not ((out / ".sweep" / "manifest.json").exists() and len(kids) >= 2):
        kids = _children(proc.pid)
        time.sleep(0.05)
    assert len(kids) >= 2, "the sweep must have started its workers"
    proc.send_signal(getattr(signal, sig))
    stdout, stderr = proc.communicate(timeout=60)  # returns only once every holder of the pipes is gone
    if sig != "SIGKILL":
        assert proc.returncode == 130
        assert stderr.decode() == "interrupted\n"
        assert (out / "INCOMPLETE").exists()
    deadline = time.time() + 10
    while _alive(kids) and time.time() < deadline:
        time.sleep(0.05)
    assert _alive(kids) == []


@linux
def test_a_failure_in_the_parent_stops_the_workers(tmp_path, monkeypatch, capsys):
    """A full disk while the parent saves a chunk: exit 2 naming the file, and both workers reaped."""
    import errno
    import os

    from shipdp.io import files as output
    p = _long_sweep(tmp_path)
    p.write_text(p.read_text().replace("duration = 300.0", "duration = 20.0"))
    real = output._commit
    seen: list[int] = []
    earlier = set(_children(os.getpid()))  # another test's long-lived child (dask's resource tracker, say)

    def commit(tmp, path):
        if Path(path).name.startswith("chunk_"):
            seen.extend(set(_children(os.getpid())) - earlier)
            if len(seen) >= 2:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmp))
        real(tmp, path)

    monkeypatch.setattr(output, "_commit", commit)
    code = main(["montecarlo", str(p), "--runs", "40", "--chunk-size", "4", "--workers", "2", "--out",
                 str(tmp_path / "full")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "No space left on device" in err and "chunk_" in err
    assert len(set(seen)) >= 2 and _alive(set(seen)) == []


@linux
def test_forked_children_ignore_ctrl_c_and_die_with_the_block(tmp_path):
    """Ctrl-C reaches the whole process group: the forked figure writers print nothing (no traceback),
    the parent alone reports it, and the children are gone when it has."""
    import signal
    import subprocess
    import sys
    import time
    code = (
        "import sys, time\n"
        "from shipdp.processes import forked\n"
        "try:\n"
        "    with forked() as start:\n"
        "        jobs = [start(time.sleep, 60) for _ in range(2)]\n"
        "        print(' '.join(str(j.process.pid) for j in jobs), flush=True)\n"
        "        for j in jobs:\n"
        "            j.join()\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', file=sys.stderr)\n"
        "    sys.exit(130)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True, text=True, preexec_fn=_sigint_as_from_a_terminal)
    assert proc.stdout is not None
    kids = [int(v) for v in proc.stdout.readline().split()]
    time.sleep(0.3)
    os_killpg = __import__("os").killpg
    os_killpg(proc.pid, signal.SIGINT)  # as a terminal does
    _, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 130 and stderr == "interrupted\n"
    assert len(kids) == 2 and _alive(kids) == []


@pytest.mark.parametrize("make", [
    lambda: SystemError("CPUDispatcher(<function _pid_step>) returned a result with an exception set"),
    lambda: __import__("click").exceptions.Abort(),
])
def test_an_interrupt_inside_compiled_code_or_click_is_exit_130(tmp_path, monkeypatch, capsys, make):
    import shipdp.commands as wf

    def interrupted(*a, **k):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as ki:
            raise make() from ki

    monkeypatch.setattr(wf, "simulate_scenario", interrupted)
    assert main(["simulate", str(_scenario(tmp_path)), "--out", str(tmp_path / "o")]) == 130
    assert capsys.readouterr().err == "interrupted\n"


def test_a_plain_keyboard_interrupt_prints_one_line(tmp_path, monkeypatch, capsys):
    import shipdp.commands as wf

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(wf, "simulate_scenario", interrupted)
    assert main(["simulate", str(_scenario(tmp_path)), "--out", str(tmp_path / "o")]) == 130
    assert capsys.readouterr().err == "interrupted\n"


# --------------------------------------------------------------------------- I/O errors

@pytest.mark.parametrize("code_name", ["ENOSPC", "EROFS", "EACCES", "EDQUOT"])
@pytest.mark.parametrize("target", ["metrics.json", "timeseries.csv", "INCOMPLETE"])
def test_a_refused_write_is_exit_2_naming_the_file(tmp_path, monkeypatch, capsys, code_name, target):
    import errno
    import os

    from shipdp.io import files as output
    num = getattr(errno, code_name)
    real = output._commit

    def commit(tmp, path):
        if Path(path).name == target:
            raise OSError(num, os.strerror(num), str(tmp))
        real(tmp, path)

    monkeypatch.setattr(output, "_commit", commit)
    out = tmp_path / "o"
    code = main(["simulate", str(_scenario(tmp_path)), "--out", str(out), "--no-plots"])
    err = capsys.readouterr().err
    assert code == 2
    lines = [ln for ln in err.splitlines() if not ln.startswith("warning [")]
    assert len(lines) == 1 and lines[0].startswith("error: ")
    assert f"{target}'" in lines[0] and os.strerror(num) in lines[0]
    assert not list(out.glob(f".{target}*.tmp"))  # no temporary left behind


@pytest.mark.slow
def test_a_full_disk_in_the_hdf5_writer_is_exit_2_naming_runs_nc(tmp_path, monkeypatch, capsys):
    """HDF5 reports a full disk as an OSError without errno or file name; the line still names runs.nc."""
    import xarray as xr

    def full(self, *a, **k):
        raise OSError("Unable to synchronously create file (file write failed: errno = 28)")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", full)
    p = _scenario(tmp_path, duration=2.0)
    code = main(["montecarlo", str(p), "--runs", "2", "--workers", "1", "--out", str(tmp_path / "m")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "runs.nc" in err and "errno = 28" in err
    assert (tmp_path / "m" / "INCOMPLETE").exists()  # the sweep's files are not taken for a result


@pytest.mark.skipif(__import__("os").geteuid() == 0, reason="root writes into read-only directories")
def test_a_read_only_out_is_exit_2(tmp_path, capsys):
    out = tmp_path / "ro"
    out.mkdir()
    out.chmod(0o555)
    try:
        code = main(["simulate", str(_scenario(tmp_path)), "--out", str(out), "--force", "--no-plots"])
    finally:
        out.chmod(0o755)
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Permission denied" in err


# --------------------------------------------------------------------------- Monte Carlo markers, seeds

def test_montecarlo_marks_its_directory_until_the_last_file(tmp_path, monkeypatch):
    """Killed in its output phase (here: the summary fails), the sweep leaves its marker; finished, none."""
    from shipdp.studies import montecarlo as mc
    p = _scenario(tmp_path, duration=2.0)
    out = tmp_path / "m"
    seen = {}
    real = mc.write_outputs

    def spy(outdir, *a, **k):
        seen["marked while writing"] = (outdir / "INCOMPLETE").exists()
        seen["provenance"] = (outdir / "provenance.json").exists()
        return real(outdir, *a, **k)

    monkeypatch.setattr(mc, "write_outputs", spy)
    assert main(["montecarlo", str(p), "--runs", "3", "--workers", "1", "--out", str(out)]) == 0
    assert seen == {"marked while writing": True, "provenance": True}
    assert not (out / "INCOMPLETE").exists() and (out / "provenance.json").exists()
    assert sorted(f.name for f in out.iterdir()) == sorted([*mc.OUTPUT_FILES, "provenance.json"])


@pytest.mark.slow
def test_a_sweep_killed_while_writing_resumes(tmp_path, monkeypatch, capsys):
    from shipdp.studies import montecarlo as mc
    p = _scenario(tmp_path, duration=2.0)
    out = tmp_path / "m"
    args = ["montecarlo", str(p), "--runs", "3", "--workers", "1", "--seed", "4", "--out", str(out)]
    real = mc.summarise

    def dies(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(mc, "summarise", dies)
    assert main(args) == 130
    assert (out / "INCOMPLETE").exists() and (out / "runs.mat").exists()
    monkeypatch.setattr(mc, "summarise", real)
    assert main(args) == 0  # the same command finishes it
    assert not (out / "INCOMPLETE").exists() and (out / "summary.csv").exists()


@pytest.mark.parametrize("seed", ["18446744073709551616", str(2**63), "-1", "99999999999999999999999999"])
@pytest.mark.parametrize("command", ["montecarlo", "tune", "reproduce"])
def test_a_seed_beyond_the_rule_is_refused_up_front(tmp_path, capsys, seed, command):
    p = _scenario(tmp_path, duration=2.0)
    out = tmp_path / "o"
    args = {"montecarlo": ["montecarlo", str(p), "--runs", "2"], "tune": ["tune", str(p), "--controller", "pid"],
            "reproduce": ["reproduce", "xia2013"]}[command]
    code = main([*args, "--seed", seed, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "--seed" in err and "2**63" in err
    assert not out.exists()


@pytest.mark.parametrize("seed", [pytest.param(10**15 + 1, marks=pytest.mark.slow),
                                  pytest.param(2**53 + 1, marks=pytest.mark.slow), 2**63 - 1])
def test_a_scenario_seed_below_2_63_is_accepted(tmp_path, capsys, seed):
    p = _scenario(tmp_path, duration=2.0)
    p.write_text(p.read_text().replace("[simulation]", f"[simulation]\nseed = {seed}"))
    assert main(["check", str(p)]) == 0
    out = tmp_path / "m"
    assert main(["montecarlo", str(p), "--runs", "2", "--workers", "1", "--out", str(out)]) == 0
    assert json.loads((out / "provenance.json").read_text())["seed"] == seed


@pytest.mark.parametrize("seed", [2**63, -1, 2**64])
def test_a_scenario_seed_beyond_the_rule_is_one_line(tmp_path, capsys, seed):
    p = _scenario(tmp_path, duration=2.0)
    p.write_text(p.read_text().replace("[simulation]", f"[simulation]\nseed = {seed}"))
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "simulation.seed" in err and "2**63" in err


# --------------------------------------------------------------------------- thruster sets

SUPPLY = (EXAMPLES / "supply-montecarlo-thrusters.toml").read_text()


def _supply(tmp_path, text=SUPPLY, extra=""):
    text = text.replace("duration = 300.0", "duration = 2.0")
    text = text.split("[[controller]]")[0] + '[[controller]]\nname = "pid"\ntype = "pid"\n'
    p = tmp_path / "t.toml"
    p.write_text(text + extra)
    return p


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: "), err
    return err


@pytest.mark.parametrize("thrust", ["1e-100", "1e-30", "1.0"])
def test_thrusters_that_give_no_force_are_refused_by_check(tmp_path, capsys, thrust):
    import re
    p = _supply(tmp_path, re.sub(r"max_thrust = [0-9.]+", f"max_thrust = {thrust}", SUPPLY))
    assert main(["check", str(p)]) == 2
    err = _one_error_line(capsys)
    assert "thruster: the thrusters' largest pure" in err and "hull's scale" in err
    assert " -0 " not in err  # a force of no size is written 0, not -0
    out = tmp_path / "o"
    assert main(["simulate", str(p), "--out", str(out)]) == 2
    _one_error_line(capsys)
    assert not out.exists()


@pytest.mark.parametrize("position", ["[1e15, 1e15]", "[-1e6, 0.0]", "[0.0, 300.0]"])
def test_a_thruster_far_off_the_hull_is_refused(tmp_path, capsys, position):
    extra = f'\n[[thruster]]\nname = "far"\ntype = "fixed"\nposition = {position}\nmax_thrust = 1e5\n'
    p = _supply(tmp_path, extra="")
    p.write_text(p.read_text().replace("[simulation]", extra + "\n[simulation]"))
    assert main(["check", str(p)]) == 2
    err = _one_error_line(capsys)
    assert "thruster[6].position" in err and "radii of gyration" in err


def test_a_thruster_on_the_hull_and_real_thrust_pass(tmp_path, capsys):
    # the supply vessel's published layout delivers about 1e-2 of its weight: far above the bound
    assert main(["check", str(_supply(tmp_path))]) == 0


@pytest.mark.parametrize("gap", [0.0, 1e-4, 1e-2])
def test_azimuths_at_one_point_cannot_give_a_pure_sway_force(tmp_path, capsys, gap):
    """Two azimuths at (nearly) one point and nothing else: a sway force there turns the vessel, and a
    moment needs a lever of ``gap`` m: refused at validation, never a NaN at t = 0."""
    az = ('\n[[thruster]]\nname = "az-{i}"\ntype = "azimuth"\nposition = [-30.0, {y}]\nmax_thrust = 3e5\n'
          'max_turn_rate_deg = 10.0\n')
    head = SUPPLY.split("[[thruster]]")[0]
    tail = "[simulation]" + SUPPLY.split("[simulation]")[1]
    p = _supply(tmp_path, head + az.format(i=1, y=gap / 2) + az.format(i=2, y=-gap / 2) + tail)
    assert main(["check", str(p)]) == 2
    assert "thruster" in _one_error_line(capsys)


@pytest.mark.parametrize("names", [("bow-1", "bow-1 "), ("bow-1", "BOW-1"), ("Bow 1", "bow  1"), ("bow-1", " bow-1")])
def test_thruster_names_that_differ_in_case_or_spaces_collide(tmp_path, capsys, names):
    text = SUPPLY.replace('name = "bow-1"', f'name = "{names[0]}"', 1).replace('name = "bow-2"',
                                                                                f'name = "{names[1]}"', 1)
    assert main(["check", str(_supply(tmp_path, text))]) == 2
    err = _one_error_line(capsys)
    assert "thruster[1].name: duplicate thruster name" in err


# --------------------------------------------------------------------------- allocation weights

@pytest.mark.parametrize("numba_on", [True, False])
@pytest.mark.parametrize("factor", [1e-9, 1e-3, 1e6])
def test_allocation_does_not_depend_on_the_weights_overall_scale(monkeypatch, numba_on, factor):
    """Every weight times ``factor`` allocates the same thrusts (QP with and without azimuths, and the
    pseudo-inverse), on attainable and unattainable demands, with the compiled and the NumPy path."""
    from shipdp import _accel
    from shipdp.actuation.allocation import PseudoInverseAllocation, QPAllocation
    from shipdp.actuation.thrusters import ThrusterParams, attainable_limits
    monkeypatch.setattr(_accel, "enabled", lambda: numba_on and _accel.HAVE_NUMBA)
    fb = np.full((3, 1, 2), np.nan)

    def layout(w, kind):
        return ThrusterParams(names=("a", "b", "bow"), kind=kind, x=[-30.0, -30.0, 30.0], y=[5.0, -5.0, 0.0],
                              angle=[0.0, 0.0, np.pi / 2], max_thrust=[3e5, 3e5, 1.5e5],
                              min_thrust=[-3e5, -3e5, -1.5e5], turn_rate=np.radians(10.0), deadzone_plus=0.0,
                              deadzone_minus=0.0, time_constant=0.0, weight=np.array([1.0, 2.0, 0.5]) * w,
                              forbidden=fb).broadcast(5)

    rng = np.random.default_rng(3)
    tau = rng.uniform(-1, 1, (5, 3)) * [8e5, 6e5, 3e7]  # some beyond the limits
    tau[0] = 0.0
    for kind in ([0, 0, 0], [1, 1, 0]):
        for cls in (QPAllocation, PseudoInverseAllocation):
            res = []
            for w in (1.0, factor):
                p = layout(w, kind)
                al = cls(p, attainable_limits(p))
                r, _ = al.allocate(al.init(5), tau, 0.1)
                assert np.all(np.isfinite(r.thrust))
                res.append(r.thrust)
            np.testing.assert_allclose(res[1], res[0], rtol=1e-9, atol=1e-6 * 3e5)
            assert np.all(res[0][0] == 0.0)  # a zero command is zero thrust


def test_tiny_weights_run_the_same_as_unit_weights(tmp_path, capsys):
    text = SUPPLY.replace("time_constant = 1.0", "time_constant = 1.0\nweight = 1e-9")
    a, b = tmp_path / "a", tmp_path / "b"
    (tmp_path / "a.toml").write_text(_supply(tmp_path).read_text())
    (tmp_path / "b.toml").write_text(_supply(tmp_path, text).read_text())
    assert main(["simulate", str(tmp_path / "a.toml"), "--out", str(a), "--no-plots"]) == 0
    assert main(["simulate", str(tmp_path / "b.toml"), "--out", str(b), "--no-plots"]) == 0
    ma, mb = (json.loads((d / "metrics.json").read_text())["controllers"]["pid"] for d in (a, b))
    assert mb["complete"] is True
    for k in ("rms_error", "max_abs_error", "final_error"):
        for ax in ("x", "y", "psi"):
            assert mb[k][ax] == pytest.approx(ma[k][ax], rel=1e-9, abs=1e-12)


# --------------------------------------------------------------------------- tune, validation speed, loads

@pytest.mark.parametrize("bounds", ["[1e-300, 1e300]", "[0.02, 1e16]", "[1e-20, 0.5]", "[-1e16, 1.0]"])
def test_tune_bounds_beyond_the_magnitudes_are_refused_by_check(tmp_path, capsys, bounds):
    p = _scenario(tmp_path)
    p.write_text(p.read_text() + f"\n[tune]\nparameters = {{ bandwidth = {bounds} }}\n")
    assert main(["check", str(p)]) == 2
    err = _one_error_line(capsys)
    assert "tune.parameters.bandwidth" in err


def test_feasibility_does_not_step_the_reference_in_python(tmp_path, monkeypatch, capsys):
    """``check`` of a day at 0.5 s and of a million periods: the reference model's peak speed and arrival
    come from compiled blocks, not one Python step per sample (counted, not timed); the peak equals the
    one of the Python steps on a short run."""
    from shipdp import _accel
    from shipdp.config.scenario import build_runtime, parse_scenario
    from shipdp.model import reference
    from shipdp.studies import feasibility
    if not _accel.HAVE_NUMBA:
        pytest.skip("the compiled blocks need numba")
    calls = []
    real = reference.reference_step
    monkeypatch.setattr(reference, "reference_step", lambda *a, **k: calls.append(1) or real(*a, **k))
    import shipdp.sim.reference_stream as rs
    monkeypatch.setattr(rs, "reference_step", reference.reference_step)
    for duration, period in (("86400.0", "0.5"), ("1.0", "1e-6")):
        p = _scenario(tmp_path)
        p.write_text(p.read_text().replace("duration = 10.0", f"duration = {duration}")
                     .replace("controller_period = 0.05", f"controller_period = {period}"))
        assert main(["check", str(p)]) == 0
    assert len(calls) < 100
    import tomllib
    rt = build_runtime(parse_scenario(tomllib.loads(_scenario(tmp_path).read_text())))
    traj = reference.reference_trajectory(rt.reference, rt.initial_eta, 0.05, 200)
    peak = feasibility.reference_peak_speed(rt.reference, rt.initial_eta[0], 0.05, 200)
    np.testing.assert_allclose(peak, np.max(np.abs(traj.eta_dot[0]), axis=0), rtol=1e-12)


@pytest.mark.parametrize("speed,warned", [(10.0, {"y", "psi"}), (0.1, {"y"}), (0.001, set())])
def test_a_beam_current_beyond_the_actuators_is_warned(tmp_path, capsys, speed, warned):
    """Paper vessel, current across the hull: the load is the plant's own damping on the current's speed
    (D_22 v + |d_22| v^2 in sway); warned on exactly the axes where it exceeds the limit."""
    p = _scenario(tmp_path)
    p.write_text(p.read_text() + f"\n[environment.current]\nspeed = {speed}\ndirection_deg = 95.0\n")
    assert main(["check", str(p)]) == 0
    err = capsys.readouterr().err
    got = {ax for ax, name in (("x", "surge/x"), ("y", "sway/y"), ("psi", "yaw/psi"))
           if f"warning [load-exceeds-actuators]: {name}" in err}
    assert got == warned


def test_mean_load_by_hand_for_a_current_on_the_beam(tmp_path):
    """Heading 0, current towards east at v: the hull at rest sees nu_r = (0, -v, 0); the sway load is
    -(D_22 (-v) + |q_22| v (-v))... i.e. D_22 v + |q_22| v^2 towards east, and the yaw load D_32 v."""
    import tomllib

    from shipdp.config.scenario import build_runtime, parse_scenario
    from shipdp.model.vessel import vessel_preset
    from shipdp.studies.feasibility import mean_environmental_load
    p = _scenario(tmp_path)
    v = 0.3
    text = p.read_text().replace("setpoint = [2.0, 1.0, 5.0]", "setpoint = [2.0, 1.0, 0.0]")
    d = tomllib.loads(text + f"\n[environment.current]\nspeed = {v}\ndirection_deg = 90.0\n")
    d["environment"].pop("bias_amplitude", None)
    load = mean_environmental_load(build_runtime(parse_scenario(d)))
    pre = vessel_preset("xia2013")
    dl, q = np.array(pre["linear_damping"]), np.array(pre["quadratic_damping"])
    assert load[0] == pytest.approx(0.0, abs=1e-6)
    assert load[1] == pytest.approx(dl[1, 1] * v + abs(q[1]) * v * v, rel=1e-12)
    # yaw: damping coupling and the Munk moment -(p2 u - p1 v) with u = 0, p1 = m12 (-v) = 0
    assert load[2] == pytest.approx(dl[2, 1] * v, rel=1e-12)


def test_a_sweep_of_a_vessel_whose_nominal_damping_is_not_dissipative_runs(tmp_path, capsys):
    """CyberShip II's identified D_l has an indefinite symmetric part (Y_r against N_v): no draw could be
    held to a dissipative D_l, so the sweep used to fail after 1000 redraws (found by the CLI fuzz test)."""
    import numpy as np

    from shipdp.model.vessel import vessel_preset
    d = np.array(vessel_preset("cybership2")["linear_damping"])
    assert np.linalg.eigvalsh(0.5 * (d + d.T))[0] < 0
    p = tmp_path / "c.toml"
    p.write_text('name = "c2"\n[vessel]\npreset = "cybership2"\n[actuator]\nlimit = [2.0, 2.0, 1.0]\n'
                 '[reference]\nsetpoint = [1.0, 0.5, 5.0]\nnatural_frequency = [0.05, 0.05, 0.05]\n'
                 '[simulation]\nduration = 1.0\ncontroller_period = 0.05\n[[controller]]\nname = "c"\ntype = "pid"\n')
    out = tmp_path / "m"
    assert main(["montecarlo", str(p), "--runs", "3", "--workers", "1", "--out", str(out)]) == 0
    assert (out / "runs.nc").exists() and not (out / "INCOMPLETE").exists()
