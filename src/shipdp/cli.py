"""Command-line interface: parses arguments and wires the library together.

Exit status: 0 success; 1 an internal failure (one line; ``SHIPDP_DEBUG=1``
shows the traceback); 2 bad input (invalid scenario, unusable ``--out``,
bad option) or an output the file system refuses (read-only, full: one line
naming the path and the reason); 3 a run diverged (data up to the fault is
written and marked incomplete); 130 interrupted (Ctrl-C or SIGTERM; one
"interrupted" line, worker processes stopped).
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path
from typing import Any, Optional

import typer
from rich.console import Console
from rich.table import Table

from ._version import __version__
from .errors import ShipdpError
from .metrics import AXIS_KEYS

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="shipdp: simulate and benchmark dynamic-positioning controllers (Xia et al. 2013).")
# Tables stay readable when piped: rich would fall back to 80 columns.
out_console = Console(width=None if sys.stdout.isatty() else 160)
err_console = Console(stderr=True, highlight=False, soft_wrap=True)


def _fail(msg: str, code: int = EXIT_BAD_INPUT):
    err_console.print(f"error: {msg}", markup=False)
    raise typer.Exit(code)


def _warn(warnings: list[dict]) -> None:
    for w in warnings:
        err_console.print(f"warning [{w['name']}]: {w['message']}", markup=False)


def _seed_option(value: Optional[int]) -> Optional[int]:
    """``--seed``: the one seed rule of scenario files (:func:`shipdp.schema_types.check_seed`)."""
    from .schema_types import check_seed
    if value is None:
        return None
    try:
        return check_seed(value)
    except ValueError as err:
        raise typer.BadParameter(str(err)) from None


def _fmt(v, digits=4) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{digits}g}"


def name_column(t: Table, head: str, names) -> None:
    """Add a column of names that are never cut: as wide as the longest name (other columns wrap instead),
    folded rather than ellipsized on a terminal narrower than even that, so two names sharing a prefix
    ("proposed-smooth-a", "proposed-smooth-b") never print alike."""
    t.add_column(head, no_wrap=True, overflow="fold", min_width=max([len(head), *(len(str(n)) for n in names)]))


def metrics_table(controllers: dict, title: str = "metrics") -> Table:
    """Rich table of the main metrics of a ``controllers`` metrics mapping."""
    t = Table(title=title, show_lines=False)
    name_column(t, "controller", controllers)
    for head in ("RMS x (m)", "RMS y (m)", "RMS psi (deg)", "max|x| (m)", "max|y| (m)", "max|psi| (deg)",
                 "final x (m)", "final y (m)", "final psi (deg)", "sat x/y/psi"):
        t.add_column(head, justify="right", overflow="fold")
    for name, m in controllers.items():
        r, mx, f, s = m["rms_error"], m["max_abs_error"], m["final_error"], m["saturated_fraction"]
        sat = "/".join(_fmt(s[k], 2) for k in AXIS_KEYS)
        t.add_row(name, _fmt(r["x"]), _fmt(r["y"]), _fmt(r["psi"]), _fmt(mx["x"]), _fmt(mx["y"]),
                  _fmt(mx["psi"]), _fmt(f["x"]), _fmt(f["y"]), _fmt(f["psi"]), sat)
    return t


def _progress():
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
    # off when stderr is not a terminal: a log or a pipe gets the messages only, not a blank line per bar
    return Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                    TimeElapsedColumn(), console=err_console, transient=True, disable=not err_console.is_terminal)


def _tracker(prog):
    """A workflow's ``progress(label, done, total)`` shown as one rich bar per label."""
    tasks: dict = {}

    def update(label: str, done: int, total: int) -> None:
        if label not in tasks:
            tasks[label] = prog.add_task(label, total=total)
        prog.update(tasks[label], completed=done, total=total)
    return update


@app.callback(invoke_without_command=True)
def _main(version: bool = typer.Option(False, "--version", help="print the version and exit")):
    if version:
        out_console.print(f"shipdp {__version__}")
        raise typer.Exit(0)


@app.command()
def check(scenario: Path = typer.Argument(..., help="scenario TOML file")):
    """Validate a scenario and print a feasibility analysis per axis."""
    from .commands.check import check_scenario
    res = check_scenario(scenario)
    rt, rows = res.runtime, res.axes
    t = Table(title=f"feasibility of {rt.scenario.name!r} (duration {rt.settings.duration:g} s)")
    for head in ("axis", "max steady speed", "sustained speed", "reference peak", "peak/sustained", "step",
                 "reach time (s)", "verdict"):
        t.add_column(head, justify="right" if head != "axis" else "left")
    for a in rows:
        unit, k = ("deg/s", math.degrees(1)) if a.axis.startswith("yaw") else ("m/s", 1.0)
        sunit = "deg" if a.axis.startswith("yaw") else "m"
        verdict = []
        if not a.feasible:
            verdict.append("INFEASIBLE: reference too fast")
        if not a.reachable_in_duration:
            verdict.append("UNREACHABLE in duration")
        t.add_row(a.axis, f"{a.max_steady_speed * k:.4g} {unit}", f"{a.conservative_speed * k:.4g} {unit}",
                  f"{a.reference_peak_speed * k:.4g} {unit}", f"{a.ratio():.3g}", f"{a.step * k:.4g} {sunit}",
                  f"{a.reach_time:.4g}", "; ".join(verdict) or "ok")
    out_console.print(t)
    out_console.print("max steady speed: the limit L against the damping; sustained speed: the delivered limit "
                      "(L - d+ or L - d- in the step's direction) less the worst-case bias; reach time: the later "
                      "of the reference's arrival and the step at the sustained speed.", markup=False)
    w = res.warnings
    _warn(w)
    out_console.print(f"scenario {rt.scenario.name!r} is valid: {len(rt.controllers)} controller(s), "
                      f"{len(w)} warning(s)", markup=False)


@app.command()
def simulate(
    scenario: Path = typer.Argument(..., help="scenario TOML file"),
    out: Path = typer.Option(..., "--out", help="output directory (must be new or empty unless --force)"),
    force: bool = typer.Option(False, "--force", help="write into a non-empty output directory"),
    plots: bool = typer.Option(True, "--plots/--no-plots", help="write PNG figures"),
    fmt: str = typer.Option("csv", "--format", help="time series as csv (timeseries.csv), netcdf (timeseries.nc), "
                                                     "mat (timeseries.mat), or several (comma-separated)"),
):
    """Run every controller of a scenario and write metrics.json, the time series and figures."""
    from .commands import simulate_scenario
    from .errors import RunDiverged, SimulationDiverged

    with _progress() as prog:
        try:
            res = simulate_scenario(scenario, out, force=force, plots=plots, argv=sys.argv,
                                    formats=[f.strip() for f in fmt.split(",") if f.strip()],
                                    progress=_tracker(prog), warn=lambda w: _warn([w]))
        except RunDiverged as err:
            if not isinstance(err, SimulationDiverged):  # the loop's own carries a result, not the files written
                out_console.print(metrics_table(err.output.document["controllers"],
                                                title=err.output.runtime.scenario.name))
            raise
    out_console.print(metrics_table(res.document["controllers"], title=res.runtime.scenario.name))
    for line in fault_lines(res.document["controllers"]):
        out_console.print(line, markup=False)
    out_console.print(f"wrote {res.outdir}", markup=False)


def fault_lines(controllers: dict) -> list[str]:
    """One line per controller per ``[[fault]]``: the transient after it (shipdp.sim.faults)."""
    def num(v, fmt):
        return "n/a" if v is None else format(v, fmt)
    out = []
    for name, doc in controllers.items():
        for f in doc.get("faults", []):
            rec = f["recovery_time"]
            out.append(f"{name}: {f['fault']} at {num(f['time'], 'g')} s: max excursion "
                       f"{num(f['max_excursion'], '.2f')} m, heading {num(f['max_heading_excursion_deg'], '.2f')} deg, "
                       + ("not back inside the recovery radius" if rec is None else f"back inside after {rec:.0f} s")
                       + f"; inside 5 m / 3 deg: {'yes' if f['held'] else 'no'}")
    return out


@app.command()
def montecarlo(
    scenario: Path = typer.Argument(..., help="scenario TOML file"),
    runs: int = typer.Option(..., "--runs", min=1, max=10_000_000, help="number of perturbed plants"),
    out: Path = typer.Option(..., "--out", help="output directory (new, empty, or an unfinished sweep to resume)"),
    seed: Optional[int] = typer.Option(None, "--seed", callback=_seed_option,
                                       help="sweep seed, 0 to 2**63 - 1 (default: the scenario's seed)"),
    workers: int = typer.Option(0, "--workers", min=0, help="local worker processes (0: number of cores)"),
    dask_scheduler: Optional[str] = typer.Option(None, "--dask-scheduler",
                                                 help="address of a Dask scheduler (needs shipdp[dask])"),
    save_timeseries: Optional[int] = typer.Option(None, "--save-timeseries", min=1,
                                                  help="also save every EVERY-th sample of eta, eta_ref, tau"),
    chunk_size: Optional[int] = typer.Option(
        None, "--chunk-size", min=1, max=100_000,
        help="runs per chunk (default: [montecarlo] chunk_size, else about runs / 14)"),
    force: bool = typer.Option(False, "--force", help="overwrite a non-empty output directory"),
):
    """Run every controller on the same N perturbed plants; write runs.nc, summaries and plots."""
    from .commands.montecarlo import montecarlo_sweep

    with _progress() as prog:
        res = montecarlo_sweep(scenario, runs, out, seed=seed, workers=workers, dask_scheduler=dask_scheduler,
                               save_timeseries=save_timeseries, chunk_size=chunk_size, force=force, argv=sys.argv,
                               progress=_tracker(prog))
    t = Table(title=f"{res.runtime.scenario.name}: {runs} perturbed plants, seed {res.seed}")
    name_column(t, "controller", [r["controller"] for r in res.rows])
    for head in ("axis", "RMS median", "RMS p95", "RMS worst", "max worst", "diverged"):
        t.add_column(head, justify="left" if head == "axis" else "right", overflow="fold")
    for r in res.rows:
        t.add_row(r["controller"], r["axis"], _fmt(r["rms_median"]), _fmt(r["rms_p95"]), _fmt(r["rms_worst"]),
                  _fmt(r["max_worst"]), f"{100 * r['diverged_fraction']:.1f} %")
    out_console.print(t)
    out_console.print(f"wrote {res.outdir}", markup=False)


@app.command()
def reproduce(
    paper: str = typer.Argument(..., help="which paper: xia2013"),
    out: Path = typer.Option(..., "--out", help="output directory (must be new or empty unless --force)"),
    force: bool = typer.Option(False, "--force", help="write into a non-empty output directory"),
    duration: Optional[float] = typer.Option(None, "--duration", min=0.5, max=100_000.0,
                                             help="shorten or lengthen both scenarios (s); default: 300 s as printed"),
    draws: int = typer.Option(50, "--draws", min=0, max=100_000, help="perturbed plants for the robustness sample"),
    seed: int = typer.Option(2013, "--seed", callback=_seed_option, help="seed of the robustness sample"),
    workers: int = typer.Option(0, "--workers", min=0, help="local worker processes (0: number of cores)"),
    tune: bool = typer.Option(False, "--tune", help="also tune pid, pid-feedforward and proposed under one cost "
                                                    "and budget; C3 and C4 on held-out plants (a few minutes)"),
):
    """Reproduce a paper's case study: figures, REPORT.md with a verdict per claim, metrics.json."""
    from .commands.reproduce import reproduce_paper
    from .errors import RunDiverged, SimulationDiverged

    with _progress() as prog:
        try:
            res = reproduce_paper(paper, out, force=force, duration=duration, draws=draws, seed=seed,
                                  workers=workers, tune=tune, argv=sys.argv, progress=_tracker(prog))
        except RunDiverged as err:
            if not isinstance(err, SimulationDiverged):
                _print_reproduction(err.output)
            raise
    _print_reproduction(res)
    out_console.print(f"wrote {res.outdir} (REPORT.md, metrics.json, figures)", markup=False)


def _print_reproduction(res) -> None:
    from .studies.xia2013_report import headline_lines, verdict_rows

    doc = res.document
    for k, sc in doc["scenarios"].items():
        out_console.print(metrics_table(sc["controllers"], title=f"xia2013 {k}"))
    out_console.print("What the printed case study can and cannot show:", markup=False)
    for line in headline_lines(doc):
        out_console.print(line.replace("**", ""), markup=False)
    head, rows, note = verdict_rows(doc)
    t = Table(title=f"claims ({note})")
    for h in head:
        t.add_column(h)
    for row in rows:
        t.add_row(*row)
    out_console.print(t)
    if res.tuning is not None:
        verdicts = ", ".join(f"{c} {v['verdict']}" for c, v in res.tuning["claims"].items()) or "not judged"
        out_console.print(f"equal tuning (held-out plants): {verdicts}; see REPORT.md", markup=False)


@app.command()
def bench(
    batch_sizes: str = typer.Option("1,100,1000", "--batch-sizes", help="comma-separated batch sizes"),
    duration: float = typer.Option(300.0, "--duration", min=0.05, max=100_000.0,
                                   help="simulated time per run (s); the workload is 300 s as in the paper"),
    naive_runs: int = typer.Option(2, "--naive-runs", min=0, max=1000,
                                   help="vessels for the naive one-at-a-time NumPy loop (0: skip)"),
    workers: int = typer.Option(0, "--workers", min=0, max=256,
                                help="processes for the parallel row at the largest batch (0: cores; 1: skip)"),
    json_out: Optional[Path] = typer.Option(None, "--json", help="also write the measurements to this JSON file"),
    one_vessel_duration: float = typer.Option(10800.0, "--one-vessel-duration", min=0.0, max=1_000_000.0,
                                              help="simulated time of the one-vessel full-loop row (s; 0: skip)"),
):
    """Time the paper workload (rbfnn-backstepping, 3 x 125 nodes, 300 s at 0.05 s) per batch size."""
    from .commands.bench import run_bench

    try:
        sizes = [int(v) for v in batch_sizes.split(",") if v.strip()]
    except ValueError:
        _fail(f"--batch-sizes: not a comma-separated list of integers: {batch_sizes!r}")
    with err_console.status("") as status:
        rows = run_bench(sizes, duration, naive_runs, workers, json_out, status=status.update,
                         one_vessel_duration=one_vessel_duration)
    t = Table(title=f"shipdp bench: xia2013 plant, rbfnn-backstepping 3 x 125 nodes, {duration:g} s at 0.05 s")
    for head in ("case", "vessels", "wall (s)", "vessel-steps/s", "us / vessel-step", "peak RSS (MiB)",
                 "speed-up vs naive"):
        t.add_column(head, justify="left" if head == "case" else "right")
    for r in rows:
        t.add_row(r["label"], str(r["batch"]), f"{r['wall_s']:.2f}", f"{r['vessel_steps_per_s']:.3g}",
                  f"{1e6 / r['vessel_steps_per_s']:.3g}", f"{r['peak_rss_bytes'] / 2**20:.0f}",
                  "-" if r["speedup_vs_naive"] is None else f"{r['speedup_vs_naive']:.3g}x")
    out_console.print(t)
    out_console.print("wall: simulate() inside a fresh process (the parallel row: from the parent, start-up "
                      "included); peak RSS: whole process (the parallel row: sum over processes)", markup=False)
    if json_out is not None:
        out_console.print(f"wrote {json_out}", markup=False)


@app.command()
def tune(
    scenario: Path = typer.Argument(..., help="scenario TOML file (its \\[tune] table, or the defaults)"),
    controller: str = typer.Option(..., "--controller", help="a \\[\\[controller]] name, or a type (its first entry)"),
    out: Path = typer.Option(..., "--out", help="output directory (must be new or empty unless --force)"),
    budget: int = typer.Option(400, "--budget", min=1, max=1_000_000, help="candidate evaluations"),
    draws: int = typer.Option(16, "--draws", min=1, max=100_000, help="training plants per evaluation"),
    seed: Optional[int] = typer.Option(None, "--seed", callback=_seed_option,
                                       help="seed of the draws, 0 to 2**63 - 1 (default: the scenario's)"),
    pareto: int = typer.Option(0, "--pareto", min=0, max=100,
                               help="also tune for K effort weightings: pareto.csv, pareto.png"),
    force: bool = typer.Option(False, "--force", help="write into a non-empty output directory"),
):
    """Tune one controller's options by CMA-ES on perturbed plants; judge them on held-out plants."""
    import time

    from .commands.tune import run_tune

    t0 = time.perf_counter()
    with _progress() as prog:
        task = prog.add_task("tune", total=None)

        def report(stage, g, n, best):
            prog.update(task, description=f"{stage}: generation {g}/{n}, best J = {best:.5g}", completed=g, total=n)

        doc = run_tune(scenario, controller=controller, budget=budget, draws=draws, out=out, seed=seed,
                       pareto=pareto, force=force, argv=sys.argv, progress=report)
    ev = doc["evaluation"]
    t = Table(title=f"{doc['scenario']['name']}: {doc['controller']['name']} tuned, mean cost J (lower is better)")
    for head in ("options", "training J", "held-out J", "held-out J, finite runs", "held-out tracking",
                 "held-out energy", "held-out variation", "held-out diverged"):
        t.add_column(head, justify="left" if head == "options" else "right")
    for key in ("default", "tuned"):
        h = ev[key]["heldout"]
        t.add_row(key, _fmt(ev[key]["training"]["cost"]), _fmt(h["cost"]), _fmt(h["cost_finite"]),
                  _fmt(h["tracking"]["sum"]), _fmt(h["energy"]["sum"]), _fmt(h["variation"]["sum"]),
                  f"{h['diverged']}/{h['runs']}")
    out_console.print(t)
    c = doc["heldout_comparison"]
    out_console.print(f"held-out plants where neither diverged ({c['plants_neither_diverged']}): J tuned "
                      f"{_fmt(c['cost_tuned'])}, default {_fmt(c['cost_default'])}; the tuned options "
                      f"{'beat' if c['tuned_beats_default'] else 'do not beat'} the default ones", markup=False)
    out_console.print(f"tuned options: {doc['best']['options']}", markup=False)
    for b in doc["best"]["at_bound"]:
        out_console.print(f"note: {b['option']} ({b['axis'] or 'all axes'}) = {b['value']:.4g} is at the {b['bound']} "
                          "end of its search range; the optimum may lie beyond it", markup=False)
    out_console.print(f"held-out draws: {doc['draws']['heldout']['stream']}", markup=False)
    out_console.print(f"wrote {out} ({doc['optimizer']['evaluations']} evaluations x {draws} plants, "
                      f"{time.perf_counter() - t0:.1f} s)", markup=False)


@app.command()
def animate(
    timeseries: Path = typer.Argument(..., help="timeseries.csv of a `shipdp simulate` run"),
    out: Path = typer.Option(..., "--out", help="file to write: .gif, or .mp4 where ffmpeg exists (never overwritten)"),
    frames: int = typer.Option(120, "--frames", min=1, max=10_000, help="frames, spread evenly over the run"),
    fps: int = typer.Option(12, "--fps", min=1, max=100, help="frames per second"),
    vessel_length: Optional[float] = typer.Option(None, "--vessel-length",
                                                  help="outline length (m); default: 12 % of the chart, not to scale"),
):
    """Animate a run: every controller's vessel outline, heading and trail, the reference pose, the time."""
    from .commands.animate import animate_timeseries

    # an unusable file is an AnimationError, a BadInputError: main prints its line and exits 2
    path = animate_timeseries(timeseries, out, frames=frames, fps=fps, vessel_length=vessel_length)
    out_console.print(f"wrote {path}", markup=False)


def _power_line(groups) -> str:
    """Whether power limits were in force in a capability analysis (``[[power_group]]`` tables)."""
    if not groups:
        return "power limits: none (no [[power_group]] tables; thrust is limited by thrust only)"
    return f"power limits: in force for {', '.join(groups)} ([[power_group]], [allocation] reserve and limitation)"


@app.command()
def capability(
    scenario: Path = typer.Argument(..., help="scenario TOML file: vessel.hull, thruster tables with Level 1 keys"),
    out: Path = typer.Option(..., "--out", help="output directory (must be new or empty unless --force)"),
    fail: Optional[list[str]] = typer.Option(None, "--fail", metavar="NAME",
                                             help="a thruster or redundancy group lost in the failure case "
                                                  "(repeatable)"),
    worst_failure: bool = typer.Option(False, "--worst-failure",
                                       help="also try every single failure: each redundancy group when the "
                                            "thrusters have groups, else each thruster"),
    level: int = typer.Option(1, "--level", help="DNV-ST-0111 level: 1 (static balance) or 3 (time domain)"),
    controller: Optional[str] = typer.Option(None, "--controller", help="Level 3: the [[controller]] to judge"),
    realizations: int = typer.Option(3, "--realizations", help="Level 3: wave realizations per direction and "
                                                               "condition, the worst counts"),
    duration: float = typer.Option(10800.0, "--duration", help="Level 3: judged window per simulation (s)"),
    ramp_in: float = typer.Option(600.0, "--ramp-in", help="Level 3: start-up window before it, not judged (s)"),
    directions: float = typer.Option(10.0, "--directions", metavar="STEP", help="Level 3: direction step (deg)"),
    workers: int = typer.Option(0, "--workers", min=0, help="Level 3: worker processes (0: number of cores)"),
    dask_scheduler: Optional[str] = typer.Option(None, "--dask-scheduler", metavar="ADDR",
                                                 help="Level 3: run the simulations on this Dask scheduler"),
    force: bool = typer.Option(False, "--force", help="write into a non-empty output directory"),
):
    """DP capability to DNV-ST-0111: Level 1 (default) or Level 3 (closed-loop time domain, with Level 1 beside it)."""
    import time

    from .commands.capability import CapabilityRun, capability_analysis

    t0 = time.perf_counter()
    with _progress() as prog:
        run = capability_analysis(scenario, out, level=level, fail=tuple(fail or ()), worst_failure=worst_failure,
                                  controller=controller, realizations=realizations, duration=duration,
                                  ramp_in=ramp_in, direction_step=directions, workers=workers,
                                  dask_scheduler=dask_scheduler, force=force, argv=sys.argv,
                                  progress=_tracker(prog))
    if isinstance(run, CapabilityRun):
        t = Table(title=f"{run.notation}: DP number by direction (deg, from the bow)")
        t.add_column("case")
        for d in run.intact.directions_deg[::3]:
            t.add_column(f"{d:g}", justify="right")
        cases = [("intact", run.intact)] + ([(", ".join(run.failure.failed), run.failure)] if run.failure else [])
        for label, r in cases:
            t.add_row(label, *[str(v) for v in r.dp_number[::3]])
        out_console.print(t)
        out_console.print(_power_line(run.intact.power_groups), markup=False)
        if run.failure is not None:
            out_console.print(f"worst failure of {len(run.cases)} tried: {', '.join(run.failure.failed)}",
                              markup=False)
        out_console.print(f"wrote {run.outdir} ({time.perf_counter() - t0:.1f} s)", markup=False)
        return
    t = Table(title=f"{run.notation} ({run.notation_level1}): DP number by direction (deg, from the bow)")
    t.add_column("case")
    dirs = run.cases[0].directions_deg
    stride = max(1, len(dirs) // 12)
    for d in dirs[::stride]:
        t.add_column(f"{d:g}", justify="right")
    for c in run.cases:
        t.add_row(f"{c.label} L3", *[str(v) for v in c.dp_number[::stride]])
        t.add_row(f"{c.label} L1", *[str(v) for v in c.level1.dp_number[::stride]])
    out_console.print(t)
    out_console.print(_power_line(run.power_groups), markup=False)
    rate = run.simulated_now * (run.vessel_steps // max(run.simulations, 1)) / max(run.wall_time, 1e-9)
    out_console.print(f"{run.simulations} simulations, {run.vessel_steps:.3g} vessel-steps "
                      f"({run.simulated_now} simulated now, {rate:.3g} vessel-steps/s over the wall time)",
                      markup=False)
    out_console.print(f"wrote {run.outdir} ({run.wall_time:.1f} s)", markup=False)


@app.command()
def selftest(
    scenario: Path = typer.Argument(..., help="scenario TOML file with vessel.hull and thruster tables"),
    out: Path = typer.Option(..., "--out", help="output directory (must be new or empty unless --force)"),
    controller: Optional[str] = typer.Option(None, "--controller",
                                             help="controller of the set-point changes (default: the first)"),
    force: bool = typer.Option(False, "--force", help="write into a non-empty output directory"),
):
    """The DNV-ST-0111 [6.1.3.10] simulator self-tests: a CSV file and a figure each."""
    from .commands.selftest import selftest_study

    files = selftest_study(scenario, out, controller=controller, force=force, argv=sys.argv)
    out_console.print(f"wrote {len(files)} files to {out}", markup=False)


@app.command("export-fmu")
def export_fmu(
    scenario: Path = typer.Argument(..., help="scenario TOML file"),
    part: str = typer.Option(..., "--part", help="vessel (force in, pose and velocity out, in its sea) or controller "
                                                 "(measurement in, force out)"),
    out: Path = typer.Option(..., "--out", help="the .fmu file to write (never overwritten unless --force)"),
    controller: Optional[str] = typer.Option(None, "--controller", help="which controller of the scenario "
                                                                         "(default: the first)"),
    force: bool = typer.Option(False, "--force", help="replace an existing file"),
):
    """Export a scenario's vessel or controller as an FMI 2.0 co-simulation FMU (needs shipdp[fmi])."""
    from .commands.export_fmu import export_fmu as build

    path = build(scenario, part, out, controller=controller, force=force)
    out_console.print(f"wrote {path}", markup=False)


def console() -> None:
    """The ``shipdp`` command: :func:`main`, then exit without the interpreter's teardown.

    By then every output file is closed and in place. The teardown (the
    compiled kernels' among it) took about 0.4 s after a Monte Carlo sweep
    and does nothing a user needs; ``main`` itself returns normally, for
    callers in Python.
    """
    code = main()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe: nothing more can be said
            pass
    os._exit(code)


def _interrupted(e: BaseException) -> bool:
    """Whether ``e`` is, or was caused by, an interrupt.

    Click turns Ctrl-C into ``Abort``; a compiled (numba) function interrupted
    between its steps surfaces as ``SystemError: ... returned a result with an
    exception set``, caused by the KeyboardInterrupt.
    """
    seen: set[int] = set()
    cur: BaseException | None = e
    while cur is not None and id(cur) not in seen:
        if isinstance(cur, KeyboardInterrupt):
            return True
        seen.add(id(cur))
        cur = cur.__cause__ or cur.__context__
    return False


def _on_sigterm(signum, frame):  # SIGTERM ends a command as Ctrl-C does: workers stopped, exit 130
    raise KeyboardInterrupt


def _os_error_line(e: OSError) -> str:
    """One line naming the path and the operating system's reason."""
    reason = e.strerror or str(e)
    where = e.filename if e.filename is not None else None
    return f"{where}: {reason}" if where is not None else reason


def main(argv: Optional[list[str]] = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``) and return its exit status."""
    import signal
    import threading
    old_term = None
    if threading.current_thread() is threading.main_thread():
        old_term = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return _run(argv)
    finally:
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)


def _run(argv: Optional[list[str]]) -> int:
    try:
        rv = app(args=argv, standalone_mode=False)
        if rv == EXIT_INTERRUPTED:  # typer turns a KeyboardInterrupt into a silent exit 130
            err_console.print("interrupted", markup=False)
        return rv if isinstance(rv, int) else EXIT_OK
    except KeyboardInterrupt:
        err_console.print("interrupted", markup=False)
        return EXIT_INTERRUPTED
    except ShipdpError as e:  # every deliberate error carries its exit status
        err_console.print(f"error: {' '.join(str(e).split())}", markup=False)
        return e.exit_code
    except SystemExit as e:
        return int(e.code or 0) if not isinstance(e.code, str) else 1
    except Exception as e:
        if _interrupted(e):
            err_console.print("interrupted", markup=False)
            return EXIT_INTERRUPTED
        if isinstance(e, OSError):  # the file system refused (read-only, full, permissions): not a bug
            err_console.print(f"error: {' '.join(_os_error_line(e).split())}", markup=False)
            return EXIT_BAD_INPUT
        usage: Any = e  # typer's click usage errors (typer may carry its own copy of click): duck-typed
        if hasattr(usage, "format_message") and isinstance(getattr(usage, "exit_code", None), int):
            # bad option, missing argument: one line, not a usage box
            if type(e).__name__ == "NoArgsIsHelpError":
                usage.show()
                return int(usage.exit_code)
            err_console.print(f"error: {' '.join(usage.format_message().split())} (see shipdp --help)", markup=False)
            return int(usage.exit_code)
        # a bug, not a user error: one line, unless debugging
        if os.environ.get("SHIPDP_DEBUG"):
            raise
        err_console.print(f"internal error: {type(e).__name__}: {e} (set SHIPDP_DEBUG=1 for the traceback)",
                          markup=False)
        return EXIT_FAILED


if __name__ == "__main__":  # pragma: no cover
    console()
