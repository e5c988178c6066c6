"""``shipdp capability``: the whole Level 1 job from a scenario file to its outputs.

Writes, into a new or empty directory:

* ``capability.csv``: one row per direction (the direction the environment
  comes from, clockwise from the bow, deg): DP number and limiting wind speed,
  intact and for the failure case, the loads at the intact DP number, each
  thruster's utilisation and, with ``[[power_group]]`` tables, each group's power
  utilisation ([3.1.12.4]);
* ``capability.json``: the notation ``DP capability-L1(A, B, C, D)`` of
  DNV-ST-0111 [2.5.1], every case's numbers and the inputs used;
* ``capability-dp.{png,svg}`` and ``capability-wind.{png,svg}``: the two plots of [2.4.2].

Every input is checked before the directory is created, so bad input writes nothing.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ..actuation.thrusters import thruster_groups
from ..capability.analysis import CapabilityResult, analyse, notation, power_doc, scenario_power, worst_case
from ..capability.failures import failure_cases
from ..capability.plots import write_plots
from ..capability.schema import level1_inputs
from ..capability.standard import BETA_MISC, DYNAMIC_FACTOR, HEADINGS_DEG
from ..config.scenario import ScenarioError, load_scenario, scenario_dict
from ..errors import BadInputError
from ..io.files import (
    atomic_write_text,
    canonical_hash,
    clear_incomplete_marker,
    prepare_output_dir,
    write_incomplete_marker,
    write_json,
    write_provenance,
)

if TYPE_CHECKING:
    from .capability_level3 import Level3Run

__all__ = ["CapabilityRun", "capability_analysis", "capability_study"]


@dataclass(frozen=True)
class CapabilityRun:
    """What :func:`capability_study` computed and wrote."""

    outdir: Path
    notation: str
    intact: CapabilityResult
    failure: CapabilityResult | None
    cases: tuple[CapabilityResult, ...]
    files: tuple[Path, ...]


def _csv(intact: CapabilityResult, failure: CapabilityResult | None) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    head = ["direction_deg", "dp_number", "wind_speed"]
    if failure is not None:
        head += ["dp_number_failure", "wind_speed_failure"]
    head += ["load_x_N", "load_y_N", "load_psi_Nm"]
    for part in ("wind", "current", "waves"):
        head += [f"{part}_x_N", f"{part}_y_N", f"{part}_psi_Nm"]
    head += [f"utilisation_{n}" for n in intact.names]
    if failure is not None:
        head += [f"utilisation_failure_{n}" for n in intact.names]
    head += [f"power_utilisation_{g}" for g in intact.power_groups]
    if failure is not None:
        head += [f"power_utilisation_failure_{g}" for g in intact.power_groups]
    w.writerow(head)
    for h, d in enumerate(intact.directions_deg):
        row: list = [f"{d:g}", int(intact.dp_number[h]), f"{intact.wind_speed[h]:g}"]
        if failure is not None:
            row += [int(failure.dp_number[h]), f"{failure.wind_speed[h]:g}"]
        row += [f"{v:.6g}" for v in intact.load[h]]
        for part in ("wind", "current", "waves"):
            row += [f"{v:.6g}" for v in intact.load_parts[part][h]]
        row += [f"{v:.4f}" for v in intact.thruster_utilisation[h]]
        if failure is not None:
            row += [f"{v:.4f}" for v in failure.thruster_utilisation[h]]
        for r in (intact, failure) if failure is not None else (intact,):
            row += ["" if v != v else f"{v:.4f}" for v in r.power_utilisation[h]]  # NaN: group lost
        w.writerow(row)
    return buf.getvalue()


def _case_doc(r: CapabilityResult, label: str | None = None) -> dict:
    return {"case": label if label is not None else "intact", "failed": list(r.failed),
            "bow_number": r.bow_number, "all_round_number": r.all_round_number,
            "dp_number": r.dp_number.tolist(), "wind_speed": r.wind_speed.tolist()}


def capability_study(scenario: str | os.PathLike, out: str | os.PathLike, *, fail: tuple[str, ...] = (),
                     worst_failure: bool = False, force: bool = False,
                     argv: list[str] | None = None) -> CapabilityRun:
    """Run DNV-ST-0111 Level 1 on a scenario's ``[vessel.hull]`` and ``[[thruster]]`` tables and write the outputs.

    The directory carries the ``INCOMPLETE`` marker from before its first file
    until after its last, and ends with ``provenance.json``, as every command's does.

    Parameters
    ----------
    scenario : path-like
        Scenario TOML file with ``[vessel.hull]`` and ``[[thruster]]`` tables that
        carry the Level 1 fields.
    out : path-like
        Output directory (created; must be new or empty unless ``force``).
    fail : tuple of str
        Thrusters or groups lost together in one failure case.
    worst_failure : bool
        Also try every single failure: one redundancy group at a time when the thrusters
        have groups, else one thruster at a time; the worst case found gives C and D.
    force : bool
        Write into a non-empty directory.
    argv : list of str, optional
        Command line recorded in ``provenance.json``.

    Raises
    ------
    ScenarioError
        Bad scenario, a missing Level 1 key, or an unknown failure name (one line).
    OutputDirError
        Unusable output directory.
    """
    sc = load_scenario(Path(scenario))
    try:
        hull, thrusters = level1_inputs(sc)
    except ValueError as err:
        raise ScenarioError(f"{scenario}: {err}") from None
    power = scenario_power(sc)
    intact = analyse(hull, thrusters, power=power)
    labelled = failure_cases(hull, thrusters, tuple(fail), worst_failure, intact, thruster_groups(list(sc.thruster)),
                             power)
    cases = [r for _, r in labelled]
    labels = {id(r): c.label for c, r in labelled}
    failure = worst_case(cases) if cases else None
    label = notation(intact, failure)
    outdir = prepare_output_dir(out, force=force)
    write_incomplete_marker(outdir, "Level 1 capability analysis in progress or interrupted")
    files = [atomic_write_text(outdir / "capability.csv", _csv(intact, failure))]
    doc = {
        "standard": "DNV-ST-0111 (December 2021), Level 1",
        "scenario": sc.name,
        "notation": label,
        "A": intact.bow_number, "B": intact.all_round_number,
        "C": failure.bow_number if failure is not None else None,
        "D": failure.all_round_number if failure is not None else None,
        "directions_deg": HEADINGS_DEG.tolist(),
        "intact": _case_doc(intact),
        "worst_failure": _case_doc(failure, labels[id(failure)]) if failure is not None else None,
        "failure_cases": [_case_doc(r, c.label) for c, r in labelled],
        "dynamic_factor": DYNAMIC_FACTOR, "beta_misc": BETA_MISC,
        "thrusters": [{"name": t.name, "kind": t.kind, "nominal_thrust_N": float(n)}
                      for t, n in zip(thrusters, intact.nominal_thrust)],
        "limiting_wind_speed": "the Table 2-1 wind speed of each direction's DP number",
        "power": power_doc(sc),
    }
    files.append(write_json(outdir / "capability.json", doc))
    plot_cases = [("intact", intact)]
    if failure is not None:
        plot_cases.append((f"failure of {labels[id(failure)]}", failure))
    files += write_plots(outdir, plot_cases, f"{sc.name}: {label}" + (", power-limited" if power else ""))
    files.append(write_provenance(outdir, scenario_hash=canonical_hash(scenario_dict(sc)), seed=None,
                                  argv=list(argv or [])))
    clear_incomplete_marker(outdir)
    return CapabilityRun(outdir, label, intact, failure, tuple(cases), tuple(files))


def capability_analysis(scenario: str | os.PathLike, out: str | os.PathLike, *, level: int = 1,
                        fail: tuple[str, ...] = (), worst_failure: bool = False, controller: str | None = None,
                        realizations: int = 3, duration: float = 10800.0, ramp_in: float = 600.0,
                        direction_step: float = 10.0, workers: int = 0, dask_scheduler: str | None = None,
                        force: bool = False, argv: list[str] | None = None,
                        progress: Callable[[str, int, int], None] | None = None) -> CapabilityRun | Level3Run:
    """The whole ``shipdp capability`` job: Level 1 (:func:`capability_study`) or Level 3
    (:func:`~shipdp.commands.capability_level3.level3_study`, with Level 1 beside it).

    ``controller``, ``realizations``, ``duration``, ``ramp_in``, ``direction_step``, ``workers``,
    ``dask_scheduler`` and ``progress`` are Level 3's; ``controller`` is required there and, like
    ``dask_scheduler``, refused at Level 1.

    Raises
    ------
    BadInputError
        A level other than 1 or 3, or an option of the other level (one line naming the option).
    ScenarioError, OutputDirError, WorkflowFailed
        As the level's function raises them.
    """
    if level not in (1, 3):
        raise BadInputError(f"--level: {level} is not supported (1: static balance, 3: time domain)")
    if level == 1:
        given = [o for o, v in (("--controller", controller), ("--dask-scheduler", dask_scheduler)) if v is not None]
        if given:
            raise BadInputError(f"{given[0]}: only with --level 3")
        return capability_study(scenario, out, fail=fail, worst_failure=worst_failure, force=force, argv=argv)
    if controller is None:
        raise BadInputError("--controller: missing (Level 3 judges one [[controller]] of the scenario)")
    from .capability_level3 import level3_study

    return level3_study(scenario, out, controller=controller, fail=fail, worst_failure=worst_failure,
                        realizations=realizations, duration=duration, ramp_in=ramp_in, direction_step=direction_step,
                        workers=workers, dask_scheduler=dask_scheduler, force=force, argv=argv, progress=progress)

