"""The simulator self-tests of DNV-ST-0111 (2016) [6.1.3.10], as CSV files and figures.

1. **Vessel and thruster dynamics** (``thrust.csv``): from rest, no wind, current or waves, full
   thrust ahead, astern, to starboard, to port, and full yaw moment clockwise and counter-clockwise.
   "Full" is the thruster set's attainable limit on that axis (the largest pure force or moment it
   gives in both directions, :func:`~shipdp.actuation.thrusters.attainable_limits`), commanded open
   loop through the thrust allocation.
2. **Set-point changes** (``setpoint.csv``), one at a time, calm: 10 m in surge, 10 m in sway and
   20 deg counter-clockwise in yaw, under the named controller behind the Level 3 sensors and observer.
3. **Environmental forces on the free-floating vessel** (``free-current.csv``, ``free-wind.csv``,
   ``free-waves.csv``; thrusters off, no DP): 1 m/s current, 20 m/s wind and Hs 2 m waves
   (Pierson-Moskowitz, Tz = 8 s, so Tp = 1.4049 Tz), each from 0, 90, 180 and 270 deg. These use the
   time-domain models as they are, without the Level 3 alignment force (which is a constant; see
   :mod:`shipdp.capability.level3`), so they show what the simulator's own models do.

Every CSV has the time series the clause lists: surge, sway and yaw position and velocity (earth-frame
position, body-frame velocity; degrees where the column says so); for 1 and 2 each thruster's force
and direction (there is no power model: DNV-ST-0111's power per actuator is not reported); for 2 the
deviation from the set-point; for 3 the environmental loads in the body frame. Each run is its own
``test`` label in the CSV, and each CSV has a figure of the same name.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..capability.level3 import case_plant, estimation, mean_loads, sea_params
from ..capability.standard import TP_OVER_TZ
from ..controllers.open_loop import OpenLoop
from ..io import files as output
from ..model.reference import ReferenceParams
from ..model.vessel import vessel_derivative
from ..plotting import _style, save_figure
from ..sim import SaveAt, SimulationSettings, simulate
from ..sim.disturbance import EnvironmentProcess
from ..sim.noise import ENVIRONMENT, SENSOR, stream_rngs
from ..sim.stepper import PlantStepper

__all__ = ["SELFTEST_DIRECTIONS_DEG", "SELFTEST_STEMS", "run_selftests", "selftest_files", "selftest_study"]

#: [6.1.3.10] directions of the free-floating tests (deg, where the environment comes from).
SELFTEST_DIRECTIONS_DEG = (0.0, 90.0, 180.0, 270.0)
#: Simulated time of each self-test (s) and the spacing of its samples (s).
THRUST_TIME, SETPOINT_TIME, FREE_TIME, SAMPLE = 600.0, 900.0, 900.0, 1.0
#: The free-floating conditions of [6.1.3.10]: current (m/s), wind (m/s), Hs (m) and Tz (s).
FREE_CURRENT, FREE_WIND, FREE_HS, FREE_TZ = 1.0, 20.0, 2.0, 8.0
#: Run index offset of the self-tests under the seeding scheme (apart from the Level 3 cells).
SELFTEST_RUN = 1 << 30


def _rows_csv(columns: list[str], runs: list[tuple[str, dict]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["test", *columns])
    for label, data in runs:
        n = len(data[columns[0]])
        for i in range(n):
            w.writerow([label, *[f"{float(data[c][i]):.6g}" for c in columns]])
    return buf.getvalue()


def _motion(t, eta, nu) -> dict:
    return {"t": t, "x": eta[:, 0], "y": eta[:, 1], "psi_deg": np.degrees(eta[:, 2]), "u": nu[:, 0],
            "v": nu[:, 1], "r_deg_s": np.degrees(nu[:, 2])}


MOTION = ["t", "x", "y", "psi_deg", "u", "v", "r_deg_s"]


def _thruster_columns(res, i: int, names) -> dict:
    out = {}
    th, ang = res.signals["thrust"], res.signals["thruster_angle"]
    for j, n in enumerate(names):
        out[f"force_{n}_N"] = th[i, :, j]
        out[f"direction_{n}_deg"] = np.degrees(ang[i, :, j])
    return out


def _figure(title: str, runs: list[tuple[str, dict]], extra: list[tuple[str, list[str], str]]) -> Figure:
    """Rows: positions, velocities, then each ``(ylabel, columns, unit)`` of ``extra``; one line per run."""
    rows = [("position", ["x", "y", "psi_deg"], "m, m, deg"), ("velocity", ["u", "v", "r_deg_s"], "m/s, m/s, deg/s")]
    for name, cols, unit in extra:  # three panels a row
        rows += [(name, cols[i:i + 3], unit) for i in range(0, len(cols), 3)]
    with _style():
        height = 2.2 * len(rows) + 0.8
        fig = Figure(figsize=(11.0, height))
        axs = fig.subplots(len(rows), 3, sharex=True, squeeze=False)
        for i, (name, cols, unit) in enumerate(rows):
            for j, c in enumerate(cols[:3]):
                ax = axs[i, j]
                for n, (label, d) in enumerate(runs):
                    ax.plot(d["t"], d[c], color=f"C{n % 10}", lw=1.0, label=label)
                ax.set_title(c, fontsize=8)
                if j == 0:
                    ax.set_ylabel(f"{name}\n({unit})", fontsize=8)
            for j in range(len(cols), 3):
                axs[i, j].axis("off")
        for ax in axs[-1]:
            ax.set_xlabel("time (s)")
        handles, labels = axs[0, 0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 6), fontsize=8, frameon=False)
        fig.suptitle(title, fontsize=10, y=1.0 - 0.12 / height)
        # fixed margins in inches (tight_layout measured every label for the same result: a third of the time)
        fig.subplots_adjust(left=0.95 / 11.0, right=0.99, top=1.0 - 0.5 / height, bottom=0.85 / height,
                            wspace=0.28, hspace=0.32)
    return fig


def _write(directory: Path, stem: str, columns: list[str], runs, title: str, extra) -> list[Path]:
    files = [output.atomic_write_text(directory / f"{stem}.csv", _rows_csv(columns, runs))]
    files += save_figure(_figure(title, runs, extra), directory / stem, formats=("png",))
    return files


def _thrust_test(sc, rt, directory: Path) -> list[Path]:
    from ..environment import EnvironmentParams
    plant = case_plant(sc, rt.plant, (), EnvironmentParams(constant_bias=np.zeros((6, 3))))
    assert plant is not None and plant.thrusters is not None
    lim = plant.thrusters.limit[0]
    labels = ["ahead", "astern", "starboard", "port", "yaw clockwise", "yaw counter-clockwise"]
    force = np.zeros((6, 3))
    for i in range(3):
        force[2 * i, i], force[2 * i + 1, i] = lim[i], -lim[i]
    dt = rt.settings.controller_period
    res = simulate(plant, OpenLoop(tuple(map(tuple, force))), ReferenceParams(np.zeros(3), np.full(3, 0.05)),
                   SimulationSettings(THRUST_TIME, dt, rt.settings.substeps), initial_eta=np.zeros(3),
                   initial_nu=np.zeros(3), nominal=rt.nominal, save=SaveAt(max(int(round(SAMPLE / dt)), 1)))
    names = plant.thrusters.params.names
    assert res.eta is not None and res.nu is not None and res.tau is not None  # saved: SaveAt above
    runs = []
    for i, label in enumerate(labels):
        d = _motion(res.t, res.eta[i], res.nu[i])
        d.update(tau_x=res.tau[i, :, 0], tau_y=res.tau[i, :, 1], tau_psi=res.tau[i, :, 2])
        d.update(_thruster_columns(res, i, names))
        runs.append((f"full thrust {label}", d))
    cols = MOTION + ["tau_x", "tau_y", "tau_psi"] + [c for n in names for c in (f"force_{n}_N", f"direction_{n}_deg")]
    extra = [("delivered force", ["tau_x", "tau_y", "tau_psi"], "N, N, N m"),
             ("thruster force", [f"force_{n}_N" for n in names], "N"),
             ("thruster direction", [f"direction_{n}_deg" for n in names], "deg from the bow")]
    return _write(directory, "thrust", cols, runs, f"{sc.name}: [6.1.3.10] 1, full thrust from rest, calm", extra)


def _setpoint_test(sc, rt, directory: Path, controller: str) -> list[Path]:
    from ..environment import EnvironmentParams
    steps = [("10 m surge", [10.0, 0.0, 0.0]), ("10 m sway", [0.0, 10.0, 0.0]),
             ("20 deg yaw counter-clockwise", [0.0, 0.0, -math.radians(20.0)])]
    sp = np.array([s for _, s in steps])
    plant = case_plant(sc, rt.plant, (), EnvironmentParams(constant_bias=np.zeros((3, 3))))
    assert plant is not None
    dt = rt.settings.controller_period
    sensor, observer, _ = estimation(sc, rt.nominal, dt, np.full(3, 10.0))
    r0 = rt.reference
    ref = ReferenceParams(setpoint=sp, natural_frequency=r0.natural_frequency[:1], damping_ratio=r0.damping_ratio[:1],
                          max_velocity=r0.max_velocity[:1])
    runs_idx = [SELFTEST_RUN + i for i in range(3)]
    res = simulate(plant, rt.controllers[controller], ref, SimulationSettings(SETPOINT_TIME, dt, rt.settings.substeps),
                   initial_eta=np.zeros(3), initial_nu=np.zeros(3), nominal=rt.nominal, name=controller,
                   save=SaveAt(max(int(round(SAMPLE / dt)), 1)), rngs=stream_rngs(sc.simulation.seed, ENVIRONMENT,
                                                                                    runs_idx),
                   sensor=sensor, observer=observer, sensor_rngs=stream_rngs(sc.simulation.seed, SENSOR, runs_idx),
                   wind_sensor=rt.wind_sensor)
    names = plant.thrusters.params.names if plant.thrusters is not None else ()
    assert res.eta is not None and res.nu is not None and res.tau is not None  # saved: SaveAt above
    runs = []
    for i, (label, s) in enumerate(steps):
        d = _motion(res.t, res.eta[i], res.nu[i])
        d.update(dev_x=res.eta[i, :, 0] - s[0], dev_y=res.eta[i, :, 1] - s[1],
                 dev_psi_deg=np.degrees(res.eta[i, :, 2] - s[2]))
        d.update(tau_x=res.tau[i, :, 0], tau_y=res.tau[i, :, 1], tau_psi=res.tau[i, :, 2])
        d.update(_thruster_columns(res, i, names))
        runs.append((f"set-point {label}", d))
    cols = MOTION + ["dev_x", "dev_y", "dev_psi_deg", "tau_x", "tau_y", "tau_psi"] + \
        [c for n in names for c in (f"force_{n}_N", f"direction_{n}_deg")]
    extra = [("deviation from set-point", ["dev_x", "dev_y", "dev_psi_deg"], "m, m, deg"),
             ("delivered force", ["tau_x", "tau_y", "tau_psi"], "N, N, N m"),
             ("thruster force", [f"force_{n}_N" for n in names], "N"),
             ("thruster direction", [f"direction_{n}_deg" for n in names], "deg from the bow")]
    return _write(directory, "setpoint", cols, runs,
                  f"{sc.name}: [6.1.3.10] 2, set-point changes under {controller!r}, calm", extra)


def free_floating(sc, rt, kind: str, duration: float = FREE_TIME) -> tuple[np.ndarray, np.ndarray, dict]:
    """The free-floating vessel (no thrust) from rest in one [6.1.3.10] condition from each of
    :data:`SELFTEST_DIRECTIONS_DEG`: ``kind`` is "current", "wind" or "waves".

    Returns ``t`` (T,), the states (4, T, 6) and the body-frame loads ``{"wind", "waves", "current"}``
    (4, T, 3) N, N, N m (waves: the drift load; current: the force the current exerts through the
    relative velocity, ``M (nu_dot with current - nu_dot without)``).
    """
    theta = np.radians(SELFTEST_DIRECTIONS_DEG)
    n = len(theta)
    wind = np.full(n, FREE_WIND if kind == "wind" else 0.0)
    hs = np.full(n, FREE_HS if kind == "waves" else 0.0)
    tp = np.full(n, FREE_TZ * TP_OVER_TZ)
    cur = np.full(n, FREE_CURRENT if kind == "current" else 0.0)
    hull = sc.vessel.hull.build()
    loads = mean_loads(sc, hull, rt.plant.vessel, theta, wind=wind, hs=np.where(hs > 0, hs, FREE_HS), tp=tp,
                       current=cur)
    env = sea_params(sc, theta, wind, hs, tp, cur, loads["drift_coefficient"])
    vessel = rt.plant.vessel.broadcast(n)
    dt = rt.settings.controller_period
    runs = [SELFTEST_RUN + 16 + 4 * ("current", "wind", "waves").index(kind) + i for i in range(n)]
    proc = EnvironmentProcess(env, stream_rngs(sc.simulation.seed, ENVIRONMENT, runs))
    stepper = PlantStepper(vessel, env, dt, rt.settings.substeps)
    kmax = int(round(duration / dt))
    every = max(int(round(SAMPLE / dt)), 1)
    x = np.zeros((n, 6))
    zero = np.zeros((n, 3))
    ts, xs, lw, ld, lc = [], [], [], [], []
    from ..environment.wind import wind_load
    for k in range(kmax + 1):
        sample = proc.sample(x)
        if k % every == 0:
            c, s = np.cos(x[:, 2]), np.sin(x[:, 2])
            b = np.broadcast_to(sample.bias, (n, 3))
            ts.append(k * dt)
            xs.append(x.copy())
            lw.append(wind_load(env.wind, sample.wind_speed, x)
                      if env.wind is not None and sample.wind_speed is not None else zero)
            ld.append(np.stack([c * b[:, 0] + s * b[:, 1], -s * b[:, 0] + c * b[:, 1], b[:, 2]], axis=-1))
            with_c = vessel_derivative(vessel, x, zero, zero, env.current)[:, 3:]
            without = vessel_derivative(vessel, x, zero, zero, None)[:, 3:]
            lc.append(np.einsum("nij,nj->ni", vessel.mass, with_c - without))
        if k == kmax:
            break
        x = stepper(x, zero, k * dt, sample)
        proc.advance(dt)
    stack = lambda a: np.stack(a, axis=1)  # noqa: E731
    return np.array(ts), stack(xs), {"wind": stack(lw), "waves": stack(ld), "current": stack(lc)}


def _free_test(sc, rt, directory: Path, kind: str) -> list[Path]:
    t, xs, loads = free_floating(sc, rt, kind)
    what = {"current": f"{FREE_CURRENT:g} m/s current", "wind": f"{FREE_WIND:g} m/s wind",
            "waves": f"Hs {FREE_HS:g} m waves (Pierson-Moskowitz, Tz {FREE_TZ:g} s)"}[kind]
    runs = []
    for i, d0 in enumerate(SELFTEST_DIRECTIONS_DEG):
        d = _motion(t, xs[i, :, :3], xs[i, :, 3:])
        ld = loads["current" if kind == "current" else "wind" if kind == "wind" else "waves"][i]
        d.update(load_x=ld[:, 0], load_y=ld[:, 1], load_psi=ld[:, 2])
        runs.append((f"{kind} from {d0:g} deg", d))
    cols = MOTION + ["load_x", "load_y", "load_psi"]
    extra = [(f"{kind} load, body frame", ["load_x", "load_y", "load_psi"], "N, N, N m")]
    return _write(directory, f"free-{kind}", cols, runs,
                  f"{sc.name}: [6.1.3.10] 3, free-floating vessel (no thrust) in {what}", extra)


#: The self-tests' files, each a CSV and a figure (PNG), in the order :func:`run_selftests` writes them.
SELFTEST_STEMS = ("thrust", "setpoint", "free-current", "free-wind", "free-waves")


def selftest_files(directory: str | Path) -> list[Path]:
    """The files :func:`run_selftests` writes into ``directory``, in its order."""
    return [Path(directory) / f"{stem}.{ext}" for stem in SELFTEST_STEMS for ext in ("csv", "png")]


def run_selftests(sc, directory: str | Path, *, controller: str) -> list[Path]:
    """Write the [6.1.3.10] self-tests of a validated scenario into ``directory`` (created); returns
    :func:`selftest_files`."""
    from ..config.scenario import build_runtime
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    rt = build_runtime(sc)
    files = _thrust_test(sc, rt, d)
    files += _setpoint_test(sc, rt, d, controller)
    for kind in ("current", "wind", "waves"):
        files += _free_test(sc, rt, d, kind)
    return files


def selftest_study(scenario, out, *, controller: str | None = None, force: bool = False,
                   argv=None) -> list[Path]:
    """``shipdp selftest``: the [6.1.3.10] self-tests alone, into ``out``.

    ``controller`` (default the scenario's first) runs the set-point changes. Raises
    ScenarioError or OutputDirError on bad input, before anything is written.
    """
    from ..capability.schema import level1_inputs
    from ..config.scenario import load_scenario, scenario_dict
    from ..errors import ScenarioError
    sc = load_scenario(Path(scenario))
    try:
        level1_inputs(sc)
    except ValueError as err:
        raise ScenarioError(f"{scenario}: {err}") from None
    names = [c.name for c in sc.controller]
    name = controller if controller is not None else names[0]
    if name not in names:
        raise ScenarioError(f"--controller: no controller named {name!r} in the scenario "
                            f"(controllers: {', '.join(names)})")
    outdir = output.prepare_output_dir(out, force=force)
    output.write_incomplete_marker(outdir, "self-tests in progress")
    output.write_provenance(outdir, scenario_hash=output.canonical_hash(scenario_dict(sc)),
                            seed=sc.simulation.seed, argv=list(argv or []))
    files = run_selftests(sc, outdir, controller=name)
    output.clear_incomplete_marker(outdir)
    return files
