"""The tuning cost, the search space and the CMA-ES loop.

Cost of one run (one vessel, duration ``T``, actuator limits ``L_a``), using
the metric definitions of :mod:`shipdp.metrics`::

    J = sum over axes a of  rms_error_a / error_scale_a
                          + energy_weight    * control_energy_a          / (L_a T)
                          + variation_weight * control_total_variation_a / (L_a T)

The three sums are the *tracking*, *energy* and *variation* terms. The cost of
a candidate is the mean of ``J`` over the draws. A run that diverges costs
:func:`diverged_cost`: ten times an upper bound of every finite ``J`` (errors
stay below the divergence bounds of :mod:`shipdp.sim`, the delivered force
below the limits), so one diverged draw ranks a candidate below every
candidate with none.

Draws: training plant ``i`` (``i = 0 .. M-1``) is run ``i`` of ``shipdp
montecarlo --seed S``: its perturbation from ``SeedSequence(S, spawn_key=(1,
i))`` and its Gauss-Markov noise from ``SeedSequence(S, spawn_key=(2, i))``
(:func:`shipdp.studies.montecarlo.draw_plants`). Held-out plant ``j``
uses the same construction with run index ``HELDOUT_OFFSET + j``, a stream
that no training draw and no sweep of fewer than ``HELDOUT_OFFSET`` runs
ever reaches (:data:`shipdp.sim.noise.HOLDOUT`). Every candidate of a generation sees the same training plants
and noise (common random numbers), so differences in cost are differences
of gains.

Each generation is one call of :func:`shipdp.sim.simulate` on ``population x
M`` vessels, vessel ``p M + m`` carrying candidate ``p``'s options on draw
``m``; the options are arrays along the batch axis (see the controllers'
docstrings).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ...config.tuning import TuneSection, bounds_of
from ...metrics import AXIS_KEYS
from ...sim.noise import ENVIRONMENT, HOLDOUT, stream_rng, stream_rngs

if TYPE_CHECKING:  # pragma: no cover
    from ...config.scenario import Scenario

__all__ = [
    "HELDOUT_OFFSET",
    "NOT_PER_VESSEL",
    "CostSpec",
    "Dimension",
    "Evaluator",
    "SearchSpace",
    "Terms",
    "TuneResult",
    "cost_spec",
    "diverged_cost",
    "heldout_runs",
    "resolve_controller",
    "run_terms",
    "search_space",
    "training_runs",
    "tune_controller",
]

#: Held-out draws use Monte Carlo run indices from here on (training: 0 .. M-1);
#: :data:`shipdp.sim.noise.HOLDOUT`, the project's one offset for held-out plants.
HELDOUT_OFFSET = HOLDOUT
#: Stream (:func:`shipdp.sim.noise.stream_rng`) of the optimiser's own seed.
OPTIMIZER_STREAM = 100
#: Options that shape structures shared by the whole batch (the network grid), so
#: they cannot differ per vessel and are not tunable.
NOT_PER_VESSEL = frozenset({"nodes_per_input", "centre_range", "rbf_width", "inputs", "input_scale",
                            "normalise_inputs", "plant_deadzone", "name", "type"})
AXES = AXIS_KEYS
TERMS = ("tracking", "energy", "variation")


def training_runs(draws: int) -> np.ndarray:
    """Monte Carlo run indices of the training draws."""
    return np.arange(draws, dtype=np.int64)


def heldout_runs(draws: int) -> np.ndarray:
    """Monte Carlo run indices of the held-out draws (disjoint from every training index)."""
    return HELDOUT_OFFSET + np.arange(draws, dtype=np.int64)


# ----------------------------------------------------------------------------- search space

@dataclass(frozen=True)
class Dimension:
    """One searched coordinate: ``option`` (axis ``axis``, or all three / a scalar when None).

    The optimiser sees ``u`` in [0, 1]: ``value = low (high / low)^u`` on a log
    scale, ``low + (high - low) u`` on a linear one.
    """

    option: str
    axis: int | None
    low: float
    high: float
    log: bool

    def value(self, u):
        u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
        if self.log:
            return self.low * np.exp(u * math.log(self.high / self.low))
        return self.low + (self.high - self.low) * u

    def position(self, v: float) -> float:
        if self.log:
            u = math.log(v / self.low) / math.log(self.high / self.low) if v > 0 else 0.0
        else:
            u = (v - self.low) / (self.high - self.low)
        return float(min(max(u, 0.0), 1.0))

    def describe(self) -> dict:
        return {"option": self.option, "axis": None if self.axis is None else AXES[self.axis],
                "low": self.low, "high": self.high, "scale": "log" if self.log else "linear"}


@dataclass(frozen=True)
class SearchSpace:
    """The searched options of one controller entry.

    ``vector[option]`` is True when the option takes three values per axis (it
    is then set as an (N, 3) array), False for a scalar option ((N,)).
    ``scalar_form[option]``: write one number when all axes share one value.
    """

    index: int
    name: str
    type: str
    dims: tuple[Dimension, ...]
    vector: dict[str, bool]
    scalar_form: dict[str, bool]
    base_options: dict

    @property
    def size(self) -> int:
        return len(self.dims)

    def options_batch(self, u: np.ndarray) -> dict[str, np.ndarray]:
        """Option arrays for ``P`` points ``u`` (P, D) of the unit box: (P, 3) or (P,) each."""
        u = np.atleast_2d(np.asarray(u, dtype=float))
        out: dict[str, np.ndarray] = {}
        for j, d in enumerate(self.dims):
            v = d.value(u[:, j])
            if self.vector[d.option]:
                arr = out.setdefault(d.option, np.empty((u.shape[0], 3)))
                if d.axis is None:
                    arr[:, :] = v[:, None]
                else:
                    arr[:, d.axis] = v
            else:
                out[d.option] = v
        return out

    def options_of(self, u) -> dict[str, Any]:
        """Scenario option values (plain floats / lists) of one point ``u`` (D,)."""
        out: dict[str, Any] = {}
        for name, arr in self.options_batch(np.asarray(u)[None]).items():
            a = arr[0]
            if self.vector[name]:
                vals = [float(x) for x in a]
                per_axis = any(d.option == name and d.axis is not None for d in self.dims)
                out[name] = vals[0] if (self.scalar_form[name] and not per_axis) else vals
            else:
                out[name] = float(a)
        return out

    def start(self) -> np.ndarray:
        """Starting point: the entry's own option values where given and in range, else the centre."""
        x0 = np.full(self.size, 0.5)
        for j, d in enumerate(self.dims):
            v = self.base_options.get(d.option)
            if isinstance(v, list):
                v = v[d.axis] if d.axis is not None else float(np.exp(np.mean(np.log(v)))) if d.log and min(v) > 0 \
                    else float(np.mean(v))
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                x0[j] = d.position(float(v))
        return x0


def resolve_controller(sc: Scenario, name: str) -> int:
    """Index of the ``[[controller]]`` called ``name``, else of the first one of type ``name``.

    Raises
    ------
    ScenarioError
    """
    from ...config.scenario import ScenarioError
    for i, c in enumerate(sc.controller):
        if c.name == name:
            return i
    for i, c in enumerate(sc.controller):
        if c.type == name:
            return i
    known = ", ".join(c.name for c in sc.controller)
    raise ScenarioError(f"--controller: no controller named or of type {name!r} in the scenario (controllers: {known})")


def _accepts(options_model, base: dict, name: str, value) -> str | None:
    """None if the option model accepts ``name = value`` on top of ``base``, else the reason."""
    from pydantic import ValidationError

    from ...config.scenario import _format_error
    try:
        options_model.model_validate({**base, name: value})
    except ValidationError as err:
        return _format_error(err).partition(": ")[2]
    except ValueError as err:
        return " ".join(str(err).split())
    return None


def search_space(sc: Scenario, index: int, tune: TuneSection | None = None) -> SearchSpace:
    """Check the ``[tune]`` parameters against controller ``index`` and build its search space.

    Raises
    ------
    ScenarioError
        One line naming ``tune.parameters.<option>``: an option no controller
        type has, one this controller does not have, one that cannot differ per
        vessel, or bounds the option itself rejects.
    """
    from ...config.scenario import ScenarioError
    from ...controllers import CONTROLLER_TYPES

    tune = tune or sc.tune or TuneSection()
    entry = sc.controller[index]
    ctype = CONTROLLER_TYPES[entry.type]
    model: Any = ctype.options
    base = entry.options()
    # the option values the controller runs with: the entry's, else its type's defaults
    start_from = {k: f.default for k, f in model.model_fields.items() if isinstance(f.default, (int, float, list))}
    start_from.update(base)
    all_options = set().union(*(getattr(t.options, "model_fields", {}) for t in CONTROLLER_TYPES.values()))
    dims: list[Dimension] = []
    vector: dict[str, bool] = {}
    scalar_form: dict[str, bool] = {}
    for name, val in tune.searched().items():
        key = f"tune.parameters.{name}"
        if name not in model.model_fields:
            if name in all_options:
                raise ScenarioError(f"{key}: controller {entry.name!r} (type {entry.type!r}) has no option {name!r}"
                                    f" (tunable: {', '.join(tunable_options(entry.type))})")
            raise ScenarioError(f"{key}: unknown parameter (not an option of any controller type)")
        if name in NOT_PER_VESSEL:
            raise ScenarioError(f"{key}: shapes the whole batch, so it cannot be tuned per vessel")
        try:
            bounds = bounds_of(name, val)
        except ValueError as err:
            raise ScenarioError(f"tune.parameters.{err}") from None
        # per-axis (vector) or scalar option? Probe with the bounds themselves.
        vec_ok = all(_accepts(model, base, name, [b] * 3) is None for lh in bounds for b in lh)
        sca_reason = [_accepts(model, base, name, b) for lh in bounds for b in lh]
        sca_ok = all(r is None for r in sca_reason)
        if not vec_ok and not sca_ok:
            reason = next(r for r in sca_reason if r is not None)
            raise ScenarioError(f"{key}: bounds rejected by the option: {reason}")
        if len(bounds) == 3 and not vec_ok:
            raise ScenarioError(f"{key}: takes one value, so one [low, high] pair")
        vector[name], scalar_form[name] = vec_ok, sca_ok
        for ax, (lo, hi) in enumerate(bounds):
            dims.append(Dimension(name, ax if len(bounds) == 3 else None, lo, hi, lo > 0))
    return SearchSpace(index, entry.name, entry.type, tuple(dims), vector, scalar_form, start_from)


def tunable_options(ctype_name: str) -> list[str]:
    """Options of a controller type that take numbers and may differ per vessel."""
    from ...controllers import CONTROLLER_TYPES
    out = []
    fields_: dict = getattr(CONTROLLER_TYPES[ctype_name].options, "model_fields", {})
    for name, f in fields_.items():
        if name in NOT_PER_VESSEL:
            continue
        ann = str(f.annotation)
        if "float" in ann and "Literal" not in ann:
            out.append(name)
    return out


# ----------------------------------------------------------------------------- the cost

@dataclass(frozen=True)
class CostSpec:
    """Everything :func:`run_terms` needs: ``scale`` (3,) m, m, rad; ``limit`` (3,) N, N, N m; ``duration`` s."""

    scale: np.ndarray
    energy_weight: float
    variation_weight: float
    limit: np.ndarray
    duration: float
    penalty: float

    def describe(self) -> dict:
        return {"formula": "J = sum_a rms_error_a / error_scale_a + energy_weight * control_energy_a / (L_a T) "
                           "+ variation_weight * control_total_variation_a / (L_a T); candidate cost = mean of J "
                           "over the draws; a diverged run costs diverged_cost",
                "error_scale": {"x_m": float(self.scale[0]), "y_m": float(self.scale[1]),
                                "psi_deg": math.degrees(self.scale[2])},
                "energy_weight": self.energy_weight, "variation_weight": self.variation_weight,
                "limit": {"x_N": float(self.limit[0]), "y_N": float(self.limit[1]), "psi_Nm": float(self.limit[2])},
                "duration_s": self.duration, "diverged_cost": self.penalty}


def diverged_cost(scale, energy_weight: float, variation_weight: float, setpoint, dt: float) -> float:
    """Cost of a diverged run: 10 x an upper bound of any finite ``J``.

    A run that has not diverged keeps ``|x|, |y| <= 1e6 m`` (the divergence
    bounds), a wrapped heading error ``<= pi``, a delivered force ``|tau_a| <=
    L_a`` (so ``control_energy_a / (L_a T) <= 1``) and a change per period ``<=
    2 L_a`` (so ``control_total_variation_a / (L_a T) <= 2 / dt``).
    """
    from ...sim import DIVERGENCE_BOUNDS
    pos = DIVERGENCE_BOUNDS["position"]
    sp = np.abs(np.asarray(setpoint, dtype=float))
    track = (pos + sp[0]) / scale[0] + (pos + sp[1]) / scale[1] + math.pi / scale[2]
    bound = track + 3.0 * energy_weight + 3.0 * variation_weight * 2.0 / dt
    return float(10.0 * bound)


def cost_spec(sc: Scenario, tune: TuneSection | None = None) -> CostSpec:
    """The cost of a scenario's ``[tune]`` table (or the defaults)."""
    tune = tune or sc.tune or TuneSection()
    scale = np.array(tune.error_scale, dtype=float)
    scale[2] = math.radians(scale[2])
    from ...config.scenario import build_plant
    limit = np.array(build_plant(sc).actuator.limit, dtype=float).reshape(-1, 3)[0]  # from [actuator] or thrusters
    sp = np.array(sc.reference.setpoint, dtype=float)
    pen = diverged_cost(scale, tune.energy_weight, tune.variation_weight, sp, sc.simulation.controller_period)
    return CostSpec(scale, float(tune.energy_weight), float(tune.variation_weight), limit,
                    float(sc.simulation.duration), pen)


@dataclass(frozen=True, eq=False)
class Terms:
    """Per-run cost and its terms, for ``N`` runs.

    ``cost`` (N,): J, or the diverged cost; ``tracking``, ``energy``,
    ``variation`` (N, 3): the weighted per-axis terms (NaN where diverged);
    ``effort`` and ``roughness`` (N, 3): the unweighted ``E / (L T)`` and
    ``TV / (L T)``; ``diverged`` (N,) bool.
    """

    cost: np.ndarray
    tracking: np.ndarray
    energy: np.ndarray
    variation: np.ndarray
    effort: np.ndarray
    roughness: np.ndarray
    diverged: np.ndarray

    def reshape(self, p: int, m: int) -> Terms:
        return Terms(*(getattr(self, f.name).reshape((p, m) + getattr(self, f.name).shape[1:])
                       for f in dataclasses.fields(self)))

    def take(self, index) -> Terms:
        return Terms(*(getattr(self, f.name)[index] for f in dataclasses.fields(self)))

    def summary(self) -> dict:
        """Mean over the runs: ``cost`` over all (diverged ones at the diverged cost);
        ``cost_finite``, the terms per axis and their sums over the runs that did not diverge."""
        ok = ~self.diverged
        out: dict[str, Any] = {"cost": float(self.cost.mean()), "runs": int(self.cost.size),
                               "diverged": int(self.diverged.sum()),
                               "cost_finite": float(self.cost[ok].mean()) if ok.any() else None}
        for name in TERMS + ("effort", "roughness"):
            arr = getattr(self, name)[ok]
            mean = arr.mean(axis=0) if arr.shape[0] else np.full(3, np.nan)
            out[name] = {**{a: float(v) for a, v in zip(AXES, mean)}, "sum": float(mean.sum())}
        return out


def run_terms(spec: CostSpec, metrics, diverged: np.ndarray) -> Terms:
    """Cost terms of a batch of runs from their :class:`~shipdp.metrics.Metrics`."""
    lt = spec.limit * spec.duration
    track = metrics.rms_error / spec.scale
    effort = metrics.control_energy / lt
    rough = metrics.control_total_variation / lt
    energy = spec.energy_weight * effort
    var = spec.variation_weight * rough
    cost = (track + energy + var).sum(axis=1)
    bad = np.asarray(diverged, dtype=bool) | ~np.isfinite(cost)
    cost = np.where(bad, spec.penalty, cost)
    return Terms(cost, track, energy, var, effort, rough, bad)


# ----------------------------------------------------------------------------- evaluation

def _simulate_kwargs() -> dict:
    """``simulate`` keyword that keeps no time series (metrics are streamed either way)."""
    from ...sim import simulate
    params = inspect.signature(simulate).parameters
    return {"save": None} if "save" in params else {"record_every": None}


def _noise_rngs(seed: int, runs: np.ndarray) -> list[np.random.Generator]:
    # the Monte Carlo sweep's environment streams, SeedSequence(seed, spawn_key=(2, run))
    return stream_rngs(seed, ENVIRONMENT, runs)


class Evaluator:
    """Runs candidates of one controller entry on a fixed set of perturbed plants.

    Parameters
    ----------
    sc : Scenario
    space : SearchSpace
    seed : int
        Monte Carlo seed of the draws.
    runs : ndarray of int
        Monte Carlo run indices of the draws (:func:`training_runs`, :func:`heldout_runs`).
    cost : CostSpec
    """

    def __init__(self, sc: Scenario, space: SearchSpace, seed: int, runs: np.ndarray, cost: CostSpec):
        from ...config.scenario import build_controller, build_runtime
        from ..montecarlo import draw_plants
        from ..runner import plant_for

        self.sc, self.space, self.seed, self.runs, self.cost = sc, space, int(seed), np.asarray(runs), cost
        self.rt = build_runtime(sc)
        self.entry = sc.controller[space.index]
        plant, self.factors = draw_plants(sc, self.rt.plant, self.seed, self.runs)
        self.plant = plant_for(plant, self.entry)
        self.base = build_controller(self.entry)
        # every random part of the sea needs its generators: bias, waves and gusts alike
        self.noise = self.plant.environment.is_random
        self.vessel_runs = 0  # vessel-runs simulated so far
        self.last: tuple = (None, None)  # (Metrics, diverged) of the last simulation

    @property
    def draws(self) -> int:
        return len(self.runs)

    def _simulate(self, controller, copies: int) -> Terms:
        from ...sim import simulate
        m = self.draws
        idx = np.tile(np.arange(m), copies)
        plant = self.plant.take(idx) if copies > 1 else self.plant
        rngs = _noise_rngs(self.seed, self.runs[idx]) if self.noise else None
        res = simulate(plant, controller, self.rt.reference, self.rt.settings, initial_eta=self.rt.initial_eta,
                       initial_nu=self.rt.initial_nu, nominal=self.rt.nominal, name=self.space.name,
                       on_divergence="mask", rngs=rngs, **_simulate_kwargs())
        self.vessel_runs += copies * m
        self.last = (res.metrics, res.diverged)
        return run_terms(self.cost, res.metrics, res.diverged)

    def controller_for(self, u: np.ndarray):
        """The entry's controller with the options of points ``u`` (P, D), each repeated over the draws."""
        opts = self.space.options_batch(u)
        per_vessel = {k: np.repeat(v, self.draws, axis=0) for k, v in opts.items()}
        return dataclasses.replace(self.base, **per_vessel)

    def evaluate(self, u: np.ndarray) -> Terms:
        """Terms of ``P`` candidates (P, D) on every draw, shaped (P, M): one batched simulation."""
        u = np.atleast_2d(u)
        return self._simulate(self.controller_for(u), u.shape[0]).reshape(u.shape[0], self.draws)

    def evaluate_default(self) -> Terms:
        """Terms (M,) of the entry as the scenario gives it (its own, untuned options)."""
        return self._simulate(self.base, 1)


# ----------------------------------------------------------------------------- CMA-ES

@dataclass
class TuneResult:
    """Outcome of :func:`tune_controller` (see :mod:`shipdp.studies.tuning.workflow` for the JSON form)."""

    space: SearchSpace
    cost: CostSpec
    seed: int
    draws: int
    population: int
    generations: list[dict]
    best_u: np.ndarray
    best_options: dict
    best_training_cost: float
    evaluations: int
    vessel_runs: int
    sampler: str
    initial_step: float
    start_u: np.ndarray = field(default_factory=lambda: np.zeros(0))


def cma_sampler(seed: int) -> Callable[[int, int], np.ndarray]:
    """CMA-ES's standard normal samples, ``randn(lam, n) -> (lam, n)``, from the seeded stream
    :data:`OPTIMIZER_STREAM` of the tuning seed: cma's ``randn`` option, so that cma neither reads nor
    seeds NumPy's global random state (with its own ``seed`` option it would seed it)."""
    rng = stream_rng(seed, OPTIMIZER_STREAM, 0)

    def randn(lam: int, n: int) -> np.ndarray:
        return rng.standard_normal((int(lam), int(n)))
    return randn


def sampler_text(seed: int) -> str:
    """Where :func:`cma_sampler`'s draws come from, for the record."""
    return f"numpy Generator PCG64(SeedSequence({int(seed)}, spawn_key=({OPTIMIZER_STREAM}, 0))), standard normal"


def tune_controller(sc: Scenario, index: int, *, budget: int, draws: int, seed: int,
                    tune: TuneSection | None = None,
                    progress: Callable[[int, int, float], None] | None = None) -> tuple[TuneResult, Evaluator]:
    """Tune controller ``index`` of ``sc`` by CMA-ES on ``draws`` training plants of ``seed``.

    Parameters
    ----------
    budget : int
        Candidate evaluations (each on all ``draws`` plants); ``budget //
        population`` generations are run (at least one).
    progress : callable(generation, generations, best_cost), optional

    Returns
    -------
    (TuneResult, Evaluator)
        The evaluator holds the training plants.
    """
    import cma

    tune = tune or sc.tune or TuneSection()
    space = search_space(sc, index, tune)
    cost = cost_spec(sc, tune)
    ev = Evaluator(sc, space, seed, training_runs(draws), cost)
    pop = int(min(tune.population, budget))
    gens = max(budget // pop, 1)
    x0 = space.start()
    opts = {"popsize": pop, "bounds": [0.0, 1.0], "seed": math.nan, "randn": cma_sampler(seed), "verbose": -9,
            "maxiter": gens,
            "tolfun": 0.0, "tolx": 0.0, "tolfunhist": 0.0, "tolstagnation": 10**9, "tolflatfitness": 10**9,
            "CMA_stds": None, "maxstd": math.inf}  # the default maxstd breaks a 1-D search in cma 4.x
    es = cma.CMAEvolutionStrategy(list(x0), tune.initial_step, opts)
    history: list[dict] = []
    best_u, best_cost = x0.copy(), math.inf
    for g in range(gens):
        xs = np.clip(np.array(es.ask(), dtype=float).reshape(pop, space.size), 0.0, 1.0)
        terms = ev.evaluate(xs)
        costs = terms.cost.mean(axis=1)
        es.tell(list(xs), [float(c) for c in costs])
        i = int(np.argmin(costs))
        if costs[i] < best_cost:
            best_cost, best_u = float(costs[i]), xs[i].copy()
        history.append({"generation": g + 1, "evaluations": (g + 1) * pop, "best": float(costs[i]),
                        "median": float(np.median(costs)), "best_so_far": best_cost,
                        "diverged_candidates": int(terms.diverged.any(axis=1).sum())})
        if progress is not None:
            progress(g + 1, gens, best_cost)
    res = TuneResult(space, cost, int(seed), int(draws), pop, history, best_u, space.options_of(best_u), best_cost,
                     gens * pop, ev.vessel_runs, sampler_text(seed), float(tune.initial_step), x0)
    return res, ev
