"""``shipdp capability --level 3``: the whole Level 3 job from a scenario file to its outputs.

Writes, into a new or empty directory (or an unfinished one of the same analysis, which is resumed):

* ``capability.csv``: one row per failure case and direction: the Level 1 and Level 3 DP
  numbers and limiting wind speeds, and at the Level 3 limiting condition the mean, standard
  deviation, minimum and maximum of the position deviation (m) and the heading deviation (deg)
  over the worst realization (DNV-ST-0111 (2016) [6.1.3.7]), and what costs capability there
  (:class:`~shipdp.capability.level3.CellStats`): the fractions of the judged time with a thruster saturated and
  with the allocation short of the command, the thrusts' total variation per hour and the
  observer's RMS error;
* ``capability.json``: ``DP capability-L3(A, B, C, D)`` ([2.1.5.1]), the Level 1 notation beside
  it ([6.1.2.2]), every setting, every case's numbers, the number of simulations and vessel-steps;
* ``capability-l3-dp`` and ``capability-l3-wind`` (PNG, SVG): Level 1 and Level 3 overlaid, intact
  and the lowest across the failure cases ([2.1.4.7]); ``capability-l3-case-<case>``, one per failure
  case ([2.1.4.8]); ``capability-l3-loads`` (mean loads of both levels per direction, [6.1.7.2],
  [6.1.8.2], [6.1.9.4]); ``capability-l3-footprint`` (the worst realization at one limiting condition);
* ``selftest/``: the simulator self-tests of [6.1.3.10] (:mod:`shipdp.commands.selftest`);
* ``timing.json``: wall time and vessel-steps per second of this invocation. It is the one file
  that differs between two runs of the same analysis, and ``provenance.json`` (which holds times).

Finished simulations are kept in ``.level3/`` until the last file is written, so an interrupted
analysis resumes from them; ``INCOMPLETE`` marks the directory until then.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..actuation.thrusters import thruster_groups
from ..capability.analysis import CapabilityResult, DPNumbers, Numbers, analyse, notation, power_doc, scenario_power
from ..capability.failures import FailureCase, failure_sets
from ..capability.level3 import (
    HEADING_LIMIT_DEG,
    JUDGE_EVERY,
    POSITION_LIMIT,
    RAMP_IN,
    CellStats,
    Level3Spec,
    estimation,
    mean_loads,
    runtime_of,
    search_step,
    simulate_cells,
)
from ..capability.schema import level1_inputs
from ..capability.standard import MAX_DP_NUMBER, PEAK_PERIOD, WIND_SPEED
from ..config.scenario import load_scenario, scenario_dict
from ..errors import BadInputError, OutputDirError, ScenarioError, WorkflowFailed
from ..io import files as output

__all__ = ["Level3Case", "Level3Run", "level3_study", "lowest_across"]

STORE = ".level3"
MANIFEST = "manifest.json"
#: Table 2-1 condition at which the mean-load figure compares the two levels.
LOADS_CONDITION = 6


@dataclass(frozen=True)
class Level3Case(DPNumbers):
    """One case's result at every direction.

    ``dp_number`` (H,) the Level 3 DP numbers, ``level1`` the Level 1 result of the same case,
    ``stats`` the [6.1.3.7] statistics at each direction's limiting condition over the worst
    realization (NaN where the DP number is 0), ``worst`` (H,) that realization (-1: none).
    """

    case: FailureCase | None
    directions_deg: np.ndarray
    dp_number: np.ndarray
    level1: CapabilityResult
    stats: dict
    worst: np.ndarray

    @property
    def label(self) -> str:
        return "intact" if self.case is None else self.case.label

    @property
    def wind_speed(self) -> np.ndarray:
        return WIND_SPEED[self.dp_number]


def lowest_across(numbers: Sequence[np.ndarray]) -> np.ndarray:
    """The lowest DP number per direction across cases ([2.1.4.7], [2.1.5.4])."""
    return np.min(np.stack(list(numbers)), axis=0)


def _notation(level: str, intact: np.ndarray, failed: np.ndarray | None, directions: np.ndarray) -> str:
    return notation(Numbers(directions, intact), None if failed is None else Numbers(directions, failed), level)


@dataclass(frozen=True)
class Level3Run:
    """What :func:`level3_study` computed and wrote."""

    outdir: Path
    notation: str
    notation_level1: str
    cases: tuple[Level3Case, ...]
    simulations: int
    vessel_steps: int
    simulated_now: int
    wall_time: float
    files: tuple[Path, ...]
    power_groups: tuple[str, ...] = ()


@dataclass(frozen=True)
class _RoundSpec:
    """One round's chunks for the workers: the spec and ``(lost thrusters, cells)`` per chunk."""

    spec: Level3Spec
    chunks: tuple


def _run_chunk(rspec: _RoundSpec, a: int, b: int) -> dict:
    lost, cells = rspec.chunks[a]
    return simulate_cells(rspec.spec, lost, cells)


def _chunk_name(case: int, cells: np.ndarray) -> str:
    h = hashlib.sha256(np.ascontiguousarray(cells, dtype=float).tobytes() + str(case).encode()).hexdigest()[:16]
    return f"chunk-{case}-{h}.npz"


def _save_chunk(store: Path, case: int, cells: np.ndarray, data: dict) -> None:
    buf = io.BytesIO()
    np.savez(buf, case=np.array(case), cells=cells, vessel_steps=np.array(data["vessel_steps"]),
             **{f: data[f] for f in CellStats.FIELDS})
    output.atomic_write_bytes(store / _chunk_name(case, cells), buf.getvalue())


def _load_store(store: Path) -> dict[tuple[int, float, int, int], dict]:
    cells: dict[tuple[int, float, int, int], dict] = {}
    for p in sorted(store.glob("chunk-*.npz")):
        try:
            with np.load(p) as z:
                c = int(z["case"])
                for i, (d, k, r) in enumerate(z["cells"]):
                    cells[(c, float(d), int(k), int(r))] = {f: z[f][i] for f in CellStats.FIELDS}
        except (OSError, ValueError, KeyError):  # a chunk cut short by a kill: simulated again
            continue
    return cells


def _in_progress(d: Path, identity: dict) -> bool:
    man = d / STORE / MANIFEST
    try:
        return output.is_incomplete(d) and json.loads(man.read_text()).get("identity") == identity
    except (OSError, ValueError):
        return False


def _check(sc, controller: str, realizations: int, duration: float, ramp_in: float, step: float) -> np.ndarray:
    names = [c.name for c in sc.controller]
    if controller not in names:
        raise ScenarioError(f"--controller: no controller named {controller!r} in the scenario "
                            f"(controllers: {', '.join(names)})")
    if realizations < 1:
        raise BadInputError(f"--realizations: must be at least 1, got {realizations} (DNV-ST-0111 [6.1.3.6] "
                            "asks for at least 3)")
    if not (math.isfinite(ramp_in) and ramp_in >= 0):
        raise BadInputError(f"--ramp-in: must be >= 0 s, got {ramp_in:g}")
    if not (math.isfinite(duration) and duration > 0):
        raise BadInputError(f"--duration: must be > 0 s, got {duration:g}")
    if duration < ramp_in:
        raise BadInputError(f"--duration: {duration:g} s is shorter than the ramp-in of {ramp_in:g} s")
    dt = sc.simulation.controller_period
    if duration < JUDGE_EVERY or duration < dt:
        raise BadInputError(f"--duration: {duration:g} s is shorter than one judged sample ({JUDGE_EVERY:g} s)")
    if (ramp_in + duration) / dt > 1e8:
        raise BadInputError(f"--duration: {duration:g} s is more than 1e8 controller periods")
    n = 360.0 / step if step > 0 and math.isfinite(step) else 0.0
    if not (step > 0 and abs(n - round(n)) < 1e-9 and round(n) >= 1):
        raise BadInputError(f"--directions: the step must divide 360 deg, got {step:g}")
    return np.arange(int(round(n))) * step


def _identity(digest: str, spec: Level3Spec, realizations: int, directions: np.ndarray,
              cases: list[FailureCase]) -> dict:
    return {"scenario_sha256": digest, "controller": spec.controller, "duration": spec.duration,
            "ramp_in": spec.ramp_in, "seed": spec.seed, "realizations": realizations,
            "directions_deg": [float(d) for d in directions], "cases": [list(c.lost) for c in cases]}


def level3_study(scenario: str | os.PathLike, out: str | os.PathLike, *, controller: str,
                 fail: tuple[str, ...] = (), worst_failure: bool = False, realizations: int = 3,
                 duration: float = 10800.0, ramp_in: float = RAMP_IN, direction_step: float = 10.0,
                 workers: int = 0, dask_scheduler: str | None = None, force: bool = False,
                 selftests: bool = True, argv: Sequence[str] | None = None,
                 progress: Callable[[str, int, int], None] | None = None) -> Level3Run:
    """DNV-ST-0111 (2016) Level 3 of one controller, with Level 1 beside it, written to ``out``.

    Parameters
    ----------
    scenario : path-like
        Scenario with ``[vessel.hull]``, ``[[thruster]]`` tables with the Level 1 keys, and
        the ``[[controller]]`` named ``controller``.
    out : path-like
        Output directory: new, empty, or an unfinished analysis with the same settings (resumed).
    controller : str
    fail, worst_failure
        Failure cases, as for Level 1 (:func:`~shipdp.capability.failures.failure_sets`).
    realizations : int
        Wave realizations per direction and condition, the worst counts ([6.1.3.6]).
    duration : float
        Judged window (s; [6.1.3.4]: 3 h).
    ramp_in : float
        Start-up window simulated before it (s), not judged.
    direction_step : float
        Direction step (deg), dividing 360 ([6.1.3.9]: 10 deg or finer).
    workers : int
        Processes for the simulations, this one among them (0: one per CPU; the results are the same
        bytes whatever the number); ``dask_scheduler`` sends them to a Dask cluster instead.
    selftests : bool
        Also write the [6.1.3.10] self-tests into ``out/selftest``.

    Raises
    ------
    ScenarioError, BadInputError, OutputDirError
        Bad input (one line); nothing is written.
    WorkflowFailed
        The Dask scheduler cannot be reached.
    """
    t_start = time.perf_counter()
    if workers < 0:
        raise BadInputError(f"--workers: must be >= 0 (0: one per CPU), got {workers}")
    if not workers:
        from ..studies.montecarlo import default_workers
        workers = default_workers()
    sc = load_scenario(Path(scenario))
    try:
        hull, thrusters = level1_inputs(sc)
    except ValueError as err:
        raise ScenarioError(f"{scenario}: {err}") from None
    directions = _check(sc, controller, realizations, duration, ramp_in, direction_step)
    try:
        cases = failure_sets([t.name for t in thrusters], thruster_groups(list(sc.thruster)), tuple(fail),
                             worst_failure)
    except ValueError as err:
        raise ScenarioError(str(err)) from None
    if dask_scheduler:
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise BadInputError("--dask-scheduler needs the optional extra: pip install 'shipdp[dask]'") from None
    plain = scenario_dict(sc)
    digest = output.canonical_hash(plain)
    spec = Level3Spec(plain, controller, float(duration), float(ramp_in), int(sc.simulation.seed))
    identity = _identity(digest, spec, realizations, directions, cases)
    try:
        outdir = output.prepare_output_dir(out, force=force, allow=lambda d: _in_progress(d, identity))
    except OutputDirError as err:
        hint = " (only an unfinished Level 3 analysis with the same settings is resumed)"
        raise OutputDirError(f"{err}{hint if 'is not empty' in str(err) else ''}") from None
    output.write_incomplete_marker(outdir, "Level 3 capability analysis in progress")
    output.write_provenance(outdir, scenario_hash=digest, seed=spec.seed, argv=list(argv or []))
    store = outdir / STORE
    store.mkdir(exist_ok=True)
    output.write_json(store / MANIFEST, {"identity": identity})

    power = scenario_power(sc)
    intact_l1 = analyse(hull, thrusters, directions_deg=directions, power=power)
    level1 = [intact_l1] + [analyse(hull, thrusters, failed=c.lost, directions_deg=directions, bound=intact_l1,
                                    power=power) for c in cases]
    all_cases: list[FailureCase | None] = [None, *cases]
    done = _load_store(store)
    steps_per_cell = int(round(spec.simulated / sc.simulation.controller_period))
    from ..processes import forked
    from .selftest import run_selftests, selftest_files
    with forked() as start:  # an exception here (interrupt, full disk) kills the self-tests' process
        # the self-tests need nothing of the search: with more than one process they run beside it
        beside = start(_selftests, sc, outdir / "selftest", controller) \
            if selftests and (workers > 1 or dask_scheduler) else None
        try:
            numbers, simulated_now = _search(spec, all_cases, level1, directions, realizations, done, store,
                                             workers, dask_scheduler, progress)
        except OSError as err:
            if dask_scheduler:
                raise WorkflowFailed(f"--dask-scheduler {dask_scheduler}: cannot connect ({err})") from None
            raise
        results = [_case_result(c, directions, numbers[i], level1[i], done, i, realizations)
                   for i, c in enumerate(all_cases)]
        n_cells = sum(1 for key in done if key[0] < len(all_cases))
        run_files = _write_outputs(outdir, sc, spec, hull, results, realizations, directions, n_cells,
                                   n_cells * steps_per_cell)
        if selftests:
            if beside is not None:
                beside.run_here_unless_done()  # a failed child's error is raised here, by the job redone
            else:
                run_selftests(sc, outdir / "selftest", controller=controller)
            run_files += selftest_files(outdir / "selftest")
    wall = time.perf_counter() - t_start
    timing = {"wall_time_s": wall, "vessel_steps_simulated": simulated_now * steps_per_cell,
              "simulations_run": simulated_now,
              "vessel_steps_per_second": (simulated_now * steps_per_cell / wall) if wall > 0 else None,
              "note": "this invocation only (a resumed analysis counts what it simulated itself); wall time "
                      "includes Level 1, the figures and the self-tests"}
    run_files.append(output.write_json(outdir / "timing.json", timing))
    import shutil
    shutil.rmtree(store, ignore_errors=True)
    output.clear_incomplete_marker(outdir)
    failed = lowest_across([r.dp_number for r in results[1:]]) if cases else None
    failed1 = lowest_across([r.level1.dp_number for r in results[1:]]) if cases else None
    return Level3Run(outdir, _notation("L3", results[0].dp_number, failed, directions),
                     _notation("L1", results[0].level1.dp_number, failed1, directions), tuple(results),
                     n_cells, n_cells * steps_per_cell, simulated_now, wall, tuple(run_files),
                     () if power is None else tuple(power.names))


def _selftests(sc, directory: Path, controller: str) -> None:
    from .selftest import run_selftests
    run_selftests(sc, directory, controller=controller)


def _search(spec, all_cases, level1, directions, realizations, done, store, workers, dask_scheduler, progress):
    """Rounds of :func:`~shipdp.capability.level3.search_step` over every case at once.

    Each round simulates the next condition of every unsettled direction of every case, with all
    realizations, as one batch per case (split over the workers). Returns the DP numbers per case
    and the number of cells simulated in this call.
    """
    from ..studies.montecarlo import _run_dask

    starts = [np.clip(r.dp_number, 1, MAX_DP_NUMBER) for r in level1]
    simulated = 0
    rounds = 0
    while True:
        numbers, chunks = [], []
        for c, start in enumerate(starts):
            held: dict[tuple[int, int], bool] = {}
            for h, d in enumerate(directions):
                for k in range(1, MAX_DP_NUMBER + 1):
                    rs = [done.get((c, float(d), k, r)) for r in range(realizations)]
                    if all(x is not None for x in rs):
                        held[(h, k)] = all(bool(x["held"]) for x in rs)  # the worst realization counts
            nums, todo = search_step(start, held)
            numbers.append(nums)
            cells = np.array([(directions[h], k, r) for h, k in todo for r in range(realizations)
                              if (c, float(directions[h]), k, r) not in done], dtype=float).reshape(-1, 3)
            if len(cells):
                chunks.append((c, cells))
        if not chunks:
            return numbers, simulated
        rounds += 1
        parts = max(1, -(-max(workers, 1) // len(chunks))) if (workers > 1 or dask_scheduler) else 1
        work = []
        for c, cells in chunks:
            lost = () if all_cases[c] is None else all_cases[c].lost
            for piece in np.array_split(cells, min(parts, len(cells))):
                work.append((c, lost, piece))
        total = sum(len(p) for _, _, p in work)
        if progress:
            progress(f"round {rounds}: {total} simulations", 0, total)
        finished_n = [0]

        def finished(a, data, work=work, total=total, finished_n=finished_n, rounds=rounds):
            c, _, piece = work[a]
            _save_chunk(store, c, piece, data)
            for i, (d, k, r) in enumerate(piece):
                done[(c, float(d), int(k), int(r))] = {f: data[f][i] for f in CellStats.FIELDS}
            finished_n[0] += len(piece)
            if progress:
                progress(f"round {rounds}: {total} simulations", finished_n[0], total)

        rspec = _RoundSpec(spec, tuple((lost, piece) for _, lost, piece in work))
        todo = [(a, a + 1) for a in range(len(work))]
        if dask_scheduler:
            _run_dask(rspec, todo, dask_scheduler, finished, work=_run_chunk)
        elif workers <= 1 or len(work) == 1:
            for a, b in todo:
                finished(a, _run_chunk(rspec, a, b))
        else:
            _run_here_and_forked(rspec, todo, workers, finished)
        simulated += total


def _run_here_and_forked(rspec: _RoundSpec, todo: list, workers: int, finished: Callable) -> None:
    """A round's pieces on ``workers`` processes: this one and ``workers - 1`` forked ones. This process takes
    the first piece and then every piece no worker has started; a worker forked after the first round
    inherits the kernels this process has loaded (a fresh one spends about a second loading them)."""
    from concurrent.futures import wait

    from ..processes import fork_available, process_pool
    if not fork_available():
        for a, b in todo:
            finished(a, _run_chunk(rspec, a, b))
        return
    with process_pool(workers - 1) as ex:  # an exception here (interrupt, full disk) kills the workers
        forked = [(a, ex.submit(_run_chunk, rspec, a, b)) for a, b in todo[1:]]
        a, b = todo[0]
        finished(a, _run_chunk(rspec, a, b))
        for a, f in reversed(forked):
            if f.cancel():  # not started by a worker: done here
                finished(a, _run_chunk(rspec, a, a + 1))
        pending = {f: a for a, f in forked if not f.cancelled()}
        while pending:
            ready, _ = wait(pending, return_when="FIRST_COMPLETED")
            for f in ready:
                finished(pending.pop(f), f.result())


def _case_result(case, directions, numbers, l1, done, c, realizations) -> Level3Case:
    stats = {f: np.full(len(directions), np.nan) for f in CellStats.SCALARS}
    worst = np.full(len(directions), -1)
    for h, (d, k) in enumerate(zip(directions, numbers)):
        if k <= 0:
            continue
        rows = [done[(c, float(d), int(k), r)] for r in range(realizations)]
        sev = [max(float(x["position_max"]) / POSITION_LIMIT, float(x["heading_max_deg"]) / HEADING_LIMIT_DEG)
               for x in rows]
        r = int(np.argmax(sev))
        worst[h] = r
        for f in stats:
            stats[f][h] = float(rows[r][f])
    return Level3Case(case, np.asarray(directions, float), np.asarray(numbers, int), l1, stats, worst)


CSV_STATS = (("position_mean", "position_mean_m"), ("position_std", "position_std_m"),
             ("position_min", "position_min_m"), ("position_max", "position_max_m"),
             ("heading_mean_deg", "heading_mean_deg"), ("heading_std_deg", "heading_std_deg"),
             ("heading_min_deg", "heading_min_deg"), ("heading_max_deg", "heading_max_deg"),
             ("saturation", "saturated_fraction"), ("shortfall", "shortfall_fraction"),
             ("thrust_variation_per_h", "thrust_variation_per_h"), ("observer_error_m", "observer_error_rms_m"),
             ("observer_error_deg", "observer_error_rms_deg"))


def _csv(results: list[Level3Case], powered: bool) -> str:
    """The per-case, per-direction table; ``power_limits`` says whether the scenario's power groups
    limited the thrusters (in the loop and in Level 1's balance) or not."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["case", "lost", "direction_deg", "l1_dp_number", "l1_wind_speed", "l3_dp_number", "l3_wind_speed",
                "worst_realization", *[c for _, c in CSV_STATS], "power_limits"])
    for res in results:
        lost = "" if res.case is None else " ".join(res.case.lost)
        for h, d in enumerate(res.directions_deg):
            row = [res.label, lost, f"{d:g}", int(res.level1.dp_number[h]), f"{res.level1.wind_speed[h]:g}",
                   int(res.dp_number[h]), f"{res.wind_speed[h]:g}", int(res.worst[h])]
            row += ["" if not math.isfinite(res.stats[f][h]) else f"{res.stats[f][h]:.4f}" for f, _ in CSV_STATS]
            w.writerow([*row, "yes" if powered else "no"])
    return buf.getvalue()


def _write_outputs(outdir: Path, sc, spec: Level3Spec, hull, results: list[Level3Case], realizations: int,
                   directions: np.ndarray, n_cells: int, vessel_steps: int) -> list[Path]:
    from ..capability.level3_plots import footprint_figure, loads_figure, write_level3_plots

    failures = results[1:]
    low3 = lowest_across([r.dp_number for r in failures]) if failures else None
    low1 = lowest_across([r.level1.dp_number for r in failures]) if failures else None
    label3 = _notation("L3", results[0].dp_number, low3, directions)
    label1 = _notation("L1", results[0].level1.dp_number, low1, directions)
    files = [output.atomic_write_text(outdir / "capability.csv", _csv(results, bool(sc.power_group)))]
    rt = runtime_of(spec)
    _, _, sensing = estimation(sc, rt.nominal, rt.settings.controller_period, PEAK_PERIOD[[1]])

    def case_doc(r: Level3Case) -> dict:
        return {"case": r.label, "lost": [] if r.case is None else list(r.case.lost),
                "bow_number": r.bow_number, "all_round_number": r.all_round_number,
                "dp_number": r.dp_number.tolist(), "wind_speed": r.wind_speed.tolist(),
                "level1_dp_number": r.level1.dp_number.tolist(), "worst_realization": r.worst.tolist(),
                **{c: [None if not math.isfinite(v) else float(v) for v in r.stats[f]] for f, c in CSV_STATS}}

    parts3 = label3[label3.index("(") + 1:-1].split(", ")
    doc = {
        "standard": "DNV-ST-0111 Level 3 (DNVGL-ST-0111, July 2016, chapter 6); Level 1 by the December 2021 edition",
        "scenario": sc.name, "notation": label3, "notation_level1": label1,
        "A": int(parts3[0]), "B": int(parts3[1]),
        "C": None if parts3[2] == "NA" else int(parts3[2]), "D": None if parts3[3] == "NA" else int(parts3[3]),
        "controller": spec.controller,
        "settings": {"realizations": realizations, "judged_duration_s": spec.duration, "ramp_in_s": spec.ramp_in,
                     "simulated_per_cell_s": spec.simulated, "direction_step_deg": float(directions[1] - directions[0])
                     if len(directions) > 1 else 360.0, "directions_deg": directions.tolist(),
                     "controller_period_s": sc.simulation.controller_period, "seed": spec.seed,
                     "position_limit_m": POSITION_LIMIT, "heading_limit_deg": HEADING_LIMIT_DEG,
                     "judged_sample_s": JUDGE_EVERY, "wave_spectrum": "pierson-moskowitz",
                     "wind_gusts": "harris", "current": "constant", "sensing": sensing, "power": power_doc(sc),
                     "search": "from each direction's Level 1 number, one condition at a time to the boundary; "
                               "conditions below the lowest one held are taken as held"},
        "simulations": n_cells, "vessel_steps": vessel_steps,
        "wall_time": "timing.json (kept apart so that a rerun writes the same bytes here)",
        "intact": case_doc(results[0]),
        "failure_cases": [case_doc(r) for r in failures],
        "lowest_across_failures": None if low3 is None or low1 is None else {
            "dp_number": low3.tolist(), "level1_dp_number": low1.tolist()},
    }
    files.append(output.write_json(outdir / "capability.json", doc))
    title = f"{sc.name}, {spec.controller}: {label3}"
    files += write_level3_plots(outdir, results, low3, low1, title)
    theta = np.radians(directions)
    loads = mean_loads(sc, hull, rt.plant.vessel, theta, np.full(len(directions), LOADS_CONDITION))
    files += output_figure(loads_figure(directions, loads, LOADS_CONDITION, sc.name), outdir / "capability-l3-loads")
    files += _footprint(outdir, spec, results[0], footprint_figure)
    return files


def output_figure(fig, stem: Path) -> list[Path]:
    from ..plotting import save_figure
    return save_figure(fig, stem, formats=("png", "svg"))


def _footprint(outdir: Path, spec: Level3Spec, intact: Level3Case, figure) -> list[Path]:
    """The worst realization at the intact case's lowest limiting condition, simulated again with its series."""
    ok = np.flatnonzero(intact.dp_number > 0)
    if not len(ok):
        return []
    h = int(ok[np.argmin(intact.dp_number[ok])])
    d, k, r = float(intact.directions_deg[h]), int(intact.dp_number[h]), int(intact.worst[h])
    data = simulate_cells(spec, (), np.array([[d, k, r]]), keep_series=True)
    fig = figure(data["t"], data["eta"][0], spec.ramp_in,
                 f"intact, {spec.controller}: {d:g} deg, a direction of the lowest Level 3 number, at its limiting "
                 f"condition {k} (wind {WIND_SPEED[k]:g} m/s), the highest one held\n"
                 f"worst of its realizations (realization {r}): largest deviation "
                 f"{float(data['position_max'][0]):.2f} m, {float(data['heading_max_deg'][0]):.2f} deg over the "
                 f"judged window; condition {k + 1} is not held"
                 if k < MAX_DP_NUMBER else
                 f"intact, {spec.controller}: {d:g} deg at condition {k} (wind {WIND_SPEED[k]:g} m/s), the highest "
                 f"of Table 2-1, held\nworst realization ({r}): largest deviation "
                 f"{float(data['position_max'][0]):.2f} m, {float(data['heading_max_deg'][0]):.2f} deg")
    return output_figure(fig, outdir / "capability-l3-footprint")
