"""Tune one controller and judge it on held-out plants: the pieces of ``shipdp tune`` (the command is
:func:`shipdp.commands.tune.run_tune`) and of the reproduction's equal-tuning section.

:func:`tune_and_judge` tunes and evaluates; :func:`outcome_document` is the body of ``tuning.json``;
:func:`tuned_document` writes the tuned options into the scenario's ``[[controller]]`` table;
:func:`plot_convergence`, :func:`pareto_rows`, :func:`pareto_csv` and :func:`plot_pareto` are the
convergence figure and the effort-weighting front (``pareto = K``: K further tunings with both effort
weights, ``energy_weight`` and ``variation_weight``, scaled by :func:`pareto_factors`, log-spaced from
0.01 to 100, each with the same budget, draws and seed; each point is the held-out tracking term against
the held-out effort ``sum_a control_energy_a / (L_a T)`` and roughness
``sum_a control_total_variation_a / (L_a T)``).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ...config.tuning import TuneSection
from ...io.files import rows_csv
from .tuner import (
    HELDOUT_OFFSET,
    Evaluator,
    TuneResult,
    cost_spec,
    heldout_runs,
    run_terms,
    tune_controller,
)

__all__ = ["TuneOutcome", "outcome_document", "pareto_csv", "pareto_factors", "pareto_rows", "plot_convergence",
           "plot_pareto", "tune_and_judge", "tuned_document"]


def pareto_factors(k: int) -> np.ndarray:
    """Energy-weight multipliers of a ``k``-point Pareto front: log-spaced over [0.01, 100]."""
    return np.geomspace(0.01, 100.0, k) if k > 1 else np.ones(max(k, 0))


@dataclass
class TuneOutcome:
    """One tuned controller: the optimiser's result and the training / held-out summaries."""

    result: TuneResult
    evaluation: dict  # {"tuned"|"default": {"training"|"heldout": Terms.summary()}}
    heldout_draws: int
    #: {"tuned"|"default": (Metrics, diverged)} of the held-out runs (N = heldout_draws)
    heldout_metrics: dict = field(default_factory=dict)


def tune_and_judge(sc, index: int, *, budget: int, draws: int, seed: int, tune: TuneSection | None = None,
                   progress: Callable[[int, int, float], None] | None = None) -> TuneOutcome:
    """Tune controller ``index`` and evaluate the tuned and the default options on training and held-out plants."""
    tune = tune or sc.tune or TuneSection()
    res, ev = tune_controller(sc, index, budget=budget, draws=draws, seed=seed, tune=tune, progress=progress)
    held = Evaluator(sc, res.space, seed, heldout_runs(tune.heldout_draws), cost_spec(sc, tune))
    best = res.best_u[None]
    tuned_h = held.evaluate(best).take(0).summary()
    tuned_m = held.last
    default_h = held.evaluate_default().summary()
    evaluation = {
        "tuned": {"training": ev.evaluate(best).take(0).summary(), "heldout": tuned_h},
        "default": {"training": ev.evaluate_default().summary(), "heldout": default_h},
    }
    return TuneOutcome(res, evaluation, tune.heldout_draws, {"tuned": tuned_m, "default": held.last})


#: A tuned coordinate this close to an end of its range (fraction of the searched range) is "at the bound".
BOUND_TOLERANCE = 0.01


def at_bounds(r: TuneResult) -> list[dict]:
    """Searched coordinates whose best value lies at an end of its range: the optimum may lie beyond it."""
    out = []
    for d, u in zip(r.space.dims, r.best_u):
        if u <= BOUND_TOLERANCE or u >= 1.0 - BOUND_TOLERANCE:
            out.append({**d.describe(), "bound": "low" if u <= BOUND_TOLERANCE else "high",
                        "value": float(d.value(u))})
    return out


def heldout_comparison(out: TuneOutcome) -> dict:
    """Tuned against default options, plant by plant on the held-out draws.

    A plant on which both diverge says nothing about the options (some drawn
    plants are unstable whatever the controller), so the mean costs are
    compared over the plants where neither diverged. The tuned options *beat*
    the default ones when they diverge on no more plants and have the lower
    mean cost there.
    """
    tm, td = out.heldout_metrics["tuned"]
    dm, dd = out.heldout_metrics["default"]
    cost = out.result.cost
    jt, jd = run_terms(cost, tm, td).cost, run_terms(cost, dm, dd).cost
    both = ~(np.asarray(td, bool) | np.asarray(dd, bool))
    mt = float(jt[both].mean()) if both.any() else None
    md = float(jd[both].mean()) if both.any() else None
    beats = (int(np.sum(td)) <= int(np.sum(dd))) and mt is not None and md is not None and mt < md
    return {"plants_neither_diverged": int(both.sum()), "diverged_tuned": int(np.sum(td)),
            "diverged_default": int(np.sum(dd)), "diverged_both": int(np.sum(np.asarray(td, bool) & dd)),
            "cost_tuned": mt, "cost_default": md, "improvement": (md / mt) if mt and md is not None else None,
            "tuned_beats_default": bool(beats)}


def _version() -> str:
    from ..._version import __version__
    return __version__


def outcome_document(out: TuneOutcome) -> dict:
    """The JSON-ready record of one tuning (the body of ``tuning.json``)."""
    import cma
    r = out.result
    ev = out.evaluation
    paired = heldout_comparison(out)
    return {
        "controller": {"name": r.space.name, "type": r.space.type},
        "cost": r.cost.describe(),
        "optimizer": {"method": "CMA-ES", "package": f"cma {cma.__version__}", "population": r.population,
                      "generations": len(r.generations), "evaluations": r.evaluations,
                      "vessel_runs": r.vessel_runs, "initial_step": r.initial_step, "samples": r.sampler,
                      "search": [d.describe() for d in r.space.dims],
                      "start": r.space.options_of(r.start_u)},
        "draws": {
            "training": {"seed": r.seed, "count": r.draws, "runs": [0, r.draws - 1],
                         "stream": f"shipdp montecarlo runs 0..{r.draws - 1} of seed {r.seed}: plant "
                                   f"SeedSequence({r.seed}, spawn_key=(1, i)), noise SeedSequence({r.seed}, "
                                   f"spawn_key=(2, i))"},
            "heldout": {"seed": r.seed, "count": out.heldout_draws,
                        "runs": [HELDOUT_OFFSET, HELDOUT_OFFSET + out.heldout_draws - 1],
                        "stream": f"run indices {HELDOUT_OFFSET} + j: plant SeedSequence({r.seed}, spawn_key=(1, "
                                  f"{HELDOUT_OFFSET} + j)), noise SeedSequence({r.seed}, spawn_key=(2, "
                                  f"{HELDOUT_OFFSET} + j)); disjoint from every training draw"},
        },
        "generations": r.generations,
        "best": {"options": r.best_options, "training_cost": r.best_training_cost, "at_bound": at_bounds(r)},
        "evaluation": ev,
        "heldout_comparison": paired,
        "tuned_beats_default_heldout": bool(paired["tuned_beats_default"]),
    }


def tuned_document(raw: dict, index: int, options: dict) -> dict:
    """``raw`` (the scenario as read) with ``options`` written into ``[[controller]]`` number ``index``."""
    doc = json.loads(json.dumps(raw))  # deep copy of plain data
    doc["controller"][index].update(options)
    return doc


# ----------------------------------------------------------------------------- figures

def plot_convergence(out: TuneOutcome, title: str):
    """Best and median candidate cost per generation, and the default options' training cost."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    r = out.result
    ev = np.array([g["evaluations"] for g in r.generations])
    fig, ax = plt.subplots(figsize=(7, 4.2), constrained_layout=True)
    ax.plot(ev, [g["median"] for g in r.generations], "o-", ms=3, color="0.6", label="median of generation")
    ax.plot(ev, [g["best"] for g in r.generations], "o-", ms=3, color="C0", label="best of generation")
    ax.step(ev, [g["best_so_far"] for g in r.generations], where="post", color="C1", label="best so far")
    ax.axhline(out.evaluation["default"]["training"]["cost"], color="C3", ls="--", label="default options")
    ax.set_yscale("log")
    ax.set_xlabel("candidate evaluations")
    ax.set_ylabel(f"mean cost J over {r.draws} training plants")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    return fig


def plot_pareto(points: list[dict], title: str, extra: Sequence[dict] = ()):
    """Held-out tracking term against held-out effort and roughness: one series per controller.

    ``points``: dicts with ``controller``, ``effort``, ``roughness`` and
    ``tracking`` (a front, joined by a line); ``extra``: single marked points
    (tuned under the scenario's weights, defaults) with ``label``, ``marker``
    and ``hollow``.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), constrained_layout=True, sharey=True)
    names = list(dict.fromkeys([p["controller"] for p in points] + [p["controller"] for p in extra]))
    colors = {n: f"C{i}" for i, n in enumerate(names)}
    for ax, key, xlabel in ((axes[0], "effort", "effort  sum_a control_energy_a / (L_a T)"),
                            (axes[1], "roughness", "roughness  sum_a control_total_variation_a / (L_a T)  (1/s)")):
        for n in names:
            pts = sorted((p for p in points if p["controller"] == n), key=lambda p: p[key])
            if pts:
                ax.plot([p[key] for p in pts], [p["tracking"] for p in pts], "o-", color=colors[n],
                        label=f"{n}: tuned per effort weighting")
        for p in extra:
            ax.plot(p[key], p["tracking"], p.get("marker", "s"), ms=8, color=colors[p["controller"]],
                    mfc="none" if p.get("hollow") else colors[p["controller"]], label=p["label"])
        ax.set_xlabel(xlabel + "  (held-out mean)", fontsize=9)
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
    rough = [p["roughness"] for p in [*points, *extra] if p["roughness"] > 0]
    if rough and max(rough) > 10 * min(rough):  # log only where it spans a decade
        axes[1].set_xscale("log")
    axes[0].set_ylabel("tracking  sum_a rms_error_a / error_scale_a  (held-out mean)", fontsize=9)
    axes[1].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    return fig


def pareto_rows(sc, index: int, *, budget: int, draws: int, seed: int, k: int, tune: TuneSection,
                progress: Callable[[int, int, float], None] | None = None,
                on_point: Callable[[int, int], None] | None = None) -> list[dict]:
    """Tune for ``k`` effort weightings: ``energy_weight`` and ``variation_weight`` both scaled by
    :func:`pareto_factors` (0.1 and 0.01 when zero); one row per weighting (held-out terms, tuned options)."""
    rows = []
    for i, f in enumerate(pareto_factors(k)):
        if on_point:
            on_point(i, k)
        ew = (tune.energy_weight or 0.1) * float(f)
        vw = (tune.variation_weight or 0.01) * float(f)
        t_i = tune.model_copy(update={"energy_weight": ew, "variation_weight": vw})
        o = tune_and_judge(sc, index, budget=budget, draws=draws, seed=seed, tune=t_i, progress=progress)
        h = o.evaluation["tuned"]["heldout"]
        rows.append({"controller": sc.controller[index].name, "factor": float(f), "energy_weight": ew,
                     "variation_weight": vw, "tracking": h["tracking"]["sum"], "effort": h["effort"]["sum"],
                     "roughness": h["roughness"]["sum"], "heldout_cost": h["cost"], "diverged": h["diverged"],
                     "options": json.dumps(o.result.best_options, sort_keys=True)})
    return rows


def pareto_csv(rows: list[dict]) -> str:
    return rows_csv(rows)


def __getattr__(name: str) -> object:  # a name that moved to shipdp.commands: warns, for one release
    from ..._compat import moved_name
    return moved_name(__name__, name)
