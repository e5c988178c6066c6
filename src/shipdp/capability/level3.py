"""DNV-ST-0111 Level 3: station-keeping capability from closed-loop time-domain simulation.

Clause numbers are those of the July 2016 edition (DNVGL-ST-0111), chapter 6
and [2.1]; the Level 1 analysis it is compared with ([6.1.2.2]) is
:mod:`shipdp.capability.analysis`.

For a direction ``theta`` (where the environment comes from, clockwise from
the bow, the vessel heading north) and a Table 2-1 condition ``k`` one
*cell* is simulated per wave realization ``r`` ([6.1.3.1], [6.1.5.1]):

* **Environment**, all from ``theta`` ([6.1.3.1]): Harris-gusting wind of the
  condition's mean speed ([6.1.7.3], :mod:`shipdp.environment.wind`), a
  Pierson-Moskowitz sea of its Hs and Tp with first-order wave-frequency
  motion and slowly varying drift (:mod:`shipdp.environment.waves`), and a
  constant current of its speed ([6.1.8.3]); zero forward speed ([6.1.3.2]),
  infinite depth ([6.1.5.2]), no other external force ([6.1.2.3]).
* **Mean loads equal Level 1's** ([6.1.7.2], [6.1.8.2], [6.1.9.4]): the wind
  model takes Level 1's coefficients (0.7 on the frontal, 0.9 on the lateral
  area, [3.5] of the 2021 edition) and the hull's areas; the drift
  coefficients are set so that the mean drift equals Level 1's [3.7] drift on
  every axis whose direction factor is at least :data:`DRIFT_FACTOR_MIN`; the
  remaining difference between Level 1's unfactored loads (wind [3.5], current
  [3.6], drift [3.7], the same functions of :mod:`.loads`) and the time-domain
  models' own mean loads on the vessel at rest is a constant earth-fixed
  *alignment* force. The dynamic factor 1.25 of Level 1 is not applied: Level 3
  simulates the dynamics it stands for.
* **DP control system** ([6.1.13.3]): the named controller behind the
  scenario's ``[sensors]`` and ``[observer]``, through its thrusters and thrust
  allocation; without ``[sensors]`` the DGNSS-class defaults of
  :data:`DGNSS` (noise and delay, [6.1.12.2]; the delay also where ``[sensors]`` gives none)
  and the passive observer with its wave filter at the condition's peak frequency; the scenario's
  ``[wind_sensor]`` where it has one (a controller's wind feed-forward reads it).
* **Judged** ([6.1.3.4], [6.1.4.1]): the vessel starts at rest at the
  set-point in the full environment; after the start-up window of
  ``ramp_in`` s the low-frequency position must stay less than
  :data:`POSITION_LIMIT` m from the set-point and the heading less than
  :data:`HEADING_LIMIT_DEG` deg from it for the whole judged ``duration``.
  The low-frequency position is the plant's own state (the wave-frequency
  motion is a separate output that only the sensors see), so no filter is
  involved and nothing below 0.04 Hz is removed; it is sampled every
  :data:`JUDGE_EVERY` s.
* A condition is held at a direction when **every** one of ``K``
  realizations holds it ([6.1.3.6]: the worst counts). The DP number of a
  direction is the highest condition held with every weaker one held
  ([6.1.3.8]); the search (:func:`search_case`) starts at the direction's
  Level 1 number and steps up while held, down while failed, and takes the
  conditions below the lowest held one as held (the loads of Table 2-1 grow
  with the condition).

Every cell of a search round, for all directions, conditions and
realizations of a case, is one batch along the vessel axis of
:func:`shipdp.sim.simulate` (split across workers when asked). Realization
``r`` of a cell draws from run :func:`cell_run` of the scenario's seed under
the one seeding scheme (:mod:`shipdp.sim.noise`), so a cell's result does not
depend on its batch, its worker or the failure case (the same waves meet
every case).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, NamedTuple

import numpy as np

from ..actuation.system import ThrusterSystem
from ..environment import EnvironmentParams
from ..environment.current import current_velocity
from ..environment.schema import DEFAULT_RESPONSE_GAIN
from ..environment.waves import WaveParams, fitted_damping
from ..environment.wind import WindParams, wind_load
from ..estimation.observers import PassiveObserver, default_gains
from ..estimation.sensors import PositionSensor, SensorParams
from ..model.reference import ReferenceParams
from ..model.vessel import vessel_derivative, wrap_angle
from ..schema_types import name_key
from ..sim import Plant, SaveAt, SimulationSettings, simulate
from ..sim.noise import ENVIRONMENT, SENSOR, stream_rngs
from .model import Hull, load_to_body_frame
from .standard import CURRENT_SPEED, MAX_DP_NUMBER, PEAK_PERIOD, WAVE_HEIGHT, WIND_SPEED

__all__ = [
    "DGNSS", "DRIFT_FACTOR_MIN", "HEADING_LIMIT_DEG", "JUDGE_EVERY", "POSITION_LIMIT", "RAMP_IN",
    "CellStats", "Level3Spec", "ThrustStatistics", "cell_run", "mean_loads", "sea_batch", "sea_params",
    "search_step", "simulate_cells",
]

#: [6.1.4.1] the low-frequency position must stay less than this from the set-point (m).
POSITION_LIMIT = 5.0
#: [6.1.4.1] the heading must stay less than this from the set-point (deg).
HEADING_LIMIT_DEG = 3.0
#: Default start-up window before the judged window (s): the vessel starts at rest in the full environment.
RAMP_IN = 600.0
#: Sampling of the judged low-frequency pose (s).
JUDGE_EVERY = 1.0
#: Smallest direction factor |cos b|, |sin b|, |sin 2b| on which the drift coefficient carries Level 1's
#: mean drift (and so its slow variation); on a smaller factor the alignment force carries it.
DRIFT_FACTOR_MIN = 0.5
#: Default position reference where the scenario has no ``[sensors]`` (DGNSS class, [6.1.12.2]):
#: noise standard deviation per horizontal axis 0.3 m (about 0.85 m 2DRMS), gyro heading noise
#: 0.05 deg, one fix per second, each fix 1 s old. Assumed values typical of DGNSS and a gyro
#: compass; a scenario's own ``[sensors]`` table replaces them.
DGNSS = {"position_noise_std": 0.3, "heading_noise_std_deg": 0.05, "rate": 1.0, "delay": 1.0}
#: Wind yaw coefficient c_n of the time-domain wind model when the scenario gives none (Fossen 2021
#: section 10.1: 0.05-0.20); the mean yaw moment is Level 1's whatever it is (alignment).
WIND_YAW_COEFFICIENT = 0.1


def cell_run(direction_deg: float, condition: int, realization: int) -> int:
    """Run index of a cell under the seeding scheme: one per (direction, condition, realization)."""
    tenth = int(round(float(direction_deg) * 10.0)) % 3600
    return (int(realization) * 3600 + tenth) * 16 + int(condition)


@dataclass(frozen=True)
class Level3Spec:
    """Everything a worker needs to simulate cells (picklable).

    Parameters
    ----------
    scenario : dict
        The validated scenario as plain data (``scenario_dict``).
    controller : str
        Name of the ``[[controller]]`` to judge.
    duration : float
        Judged window (s), [6.1.3.4].
    ramp_in : float
        Start-up window before it (s), not judged.
    seed : int
        The scenario's seed.
    """

    scenario: dict
    controller: str
    duration: float
    ramp_in: float
    seed: int
    _key: str = field(default="", compare=False)

    @property
    def simulated(self) -> float:
        """Simulated time of a cell (s): start-up window plus judged window."""
        return self.ramp_in + self.duration


@lru_cache(maxsize=4)
def _runtime(key: str, scenario_json: str):
    import json

    from ..config.scenario import build_runtime, parse_scenario
    return build_runtime(parse_scenario(json.loads(scenario_json)))


def runtime_of(spec: Level3Spec):
    """The scenario's runtime objects, built once per process."""
    import json
    text = json.dumps(spec.scenario, sort_keys=True)
    return _runtime(text[:64] + str(len(text)), text)


# --------------------------------------------------------------------------- sea and mean loads

def _windage(sc) -> tuple[float, float, float, np.ndarray]:
    """Length (m), frontal and lateral wind areas (m^2) and wind coefficients of the time-domain wind model."""
    hull = sc.vessel.hull
    cn = (sc.vessel.wind_coefficients[2] if getattr(sc.vessel, "wind_coefficients", None) is not None
          else WIND_YAW_COEFFICIENT)
    return float(hull.length_pp), float(hull.frontal_wind_area), float(hull.lateral_wind_area), \
        np.array([0.7, 0.9, cn])


def _response_gain(sc) -> np.ndarray:
    w = sc.environment.waves
    g = np.array(w.response_gain if w is not None else DEFAULT_RESPONSE_GAIN, dtype=float)
    g[2] = math.radians(g[2])
    return g


def _direction_factors(theta: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(theta), np.sin(theta), np.sin(2.0 * theta)], axis=-1)


def mean_loads(sc, hull: Hull, vessel, theta, condition=None, *, wind=None, hs=None, tp=None,
               current=None) -> dict:
    """Level 1's loads and the time-domain models' own mean loads on the vessel at rest, body frame.

    Parameters
    ----------
    sc : Scenario
    hull : Hull
    vessel : VesselParams (batch 1)
    theta : (N,) rad, direction the environment comes from (clockwise from the bow)
    condition : (N,) int, Table 2-1 condition 1..11; or give ``wind`` (m/s), ``hs`` (m), ``tp`` (s)
        and ``current`` (m/s), each (N,)

    Returns
    -------
    dict
        ``{"level1": {"wind", "current", "waves"}, "model": {...}}``, each (N, 3) N, N, N m in
        shipdp's body frame (y to starboard, yaw clockwise), unfactored; and ``"drift_coefficient"``
        (N, 3) of the wave model.
    """
    from .loads import current_load, wave_drift_load
    from .loads import wind_load as l1_wind

    theta = np.atleast_1d(np.asarray(theta, dtype=float))
    n = theta.shape[0]
    if condition is not None:
        k = np.broadcast_to(np.asarray(condition, dtype=int), (n,))
        wind, hs, tp, current = WIND_SPEED[k], WAVE_HEIGHT[k], PEAK_PERIOD[k], CURRENT_SPEED[k]
    wind, hs, tp, current = (np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in (wind, hs, tp, current))
    l1 = {"wind": load_to_body_frame(l1_wind(hull, wind, theta)),
          "current": load_to_body_frame(current_load(hull, current, theta)),
          "waves": load_to_body_frame(wave_drift_load(hull, hs, tp, theta))}
    length, af, al, coef = _windage(sc)
    wp = WindParams(wind, theta, True, length, af, al, coef)
    wmodel = wind_load(wp, wind, np.zeros((n, 6)))
    f = _direction_factors(theta)
    use = (np.abs(f) >= DRIFT_FACTOR_MIN) & (hs[:, None] > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        coeff = np.where(use, -l1["waves"] / (f * (hs**2)[:, None]), 0.0)
    drift = -coeff * f * (hs**2)[:, None]
    cur = current_velocity(current, theta + math.pi)
    v = vessel.broadcast(n)
    acc = vessel_derivative(v, np.zeros((n, 6)), np.zeros((n, 3)), np.zeros((n, 3)), cur)[:, 3:]
    cmodel = np.einsum("nij,nj->ni", v.mass, acc)
    return {"level1": l1, "model": {"wind": wmodel, "current": cmodel, "waves": drift}, "drift_coefficient": coeff}


def sea_params(sc, theta, wind, hs, tp, current, drift_coefficient, constant_bias=0.0) -> EnvironmentParams:
    """The time-domain environment of N vessels, all from ``theta`` (rad): Harris-gusting wind of mean
    ``wind`` (m/s) with Level 1's coefficients, a Pierson-Moskowitz sea of ``hs`` (m) and ``tp`` (s), a
    constant current of ``current`` (m/s), and a constant earth-fixed force (N, N, N m)."""
    theta = np.atleast_1d(np.asarray(theta, dtype=float))
    length, af, al, coef = _windage(sc)
    waves = WaveParams(hs, tp, theta, fitted_damping("pierson-moskowitz"), _response_gain(sc), drift_coefficient)
    wp = WindParams(wind, theta, True, length, af, al, coef)
    return EnvironmentParams(constant_bias=constant_bias, waves=waves, wind=wp,
                             current=current_velocity(current, theta + math.pi))


def sea_batch(sc, hull: Hull, vessel, theta, condition) -> tuple[EnvironmentParams, dict]:
    """The environment of N cells (batch N) at Table 2-1 ``condition`` (N,) and their :func:`mean_loads`.

    The alignment force (earth frame; equal to the body frame at the set-point heading, north)
    is Level 1's unfactored total minus the models' own mean total.
    """
    theta = np.atleast_1d(np.asarray(theta, dtype=float))
    k = np.atleast_1d(np.asarray(condition, dtype=int))
    loads = mean_loads(sc, hull, vessel, theta, k)
    align = sum(loads["level1"].values()) - sum(loads["model"].values())
    env = sea_params(sc, theta, WIND_SPEED[k], WAVE_HEIGHT[k], PEAK_PERIOD[k], CURRENT_SPEED[k],
                     loads["drift_coefficient"], align)
    loads["alignment"] = align
    return env, loads


# --------------------------------------------------------------------------- sensors and observer

def estimation(sc, nominal, dt: float, peak_period: np.ndarray) -> tuple[Any, Any, dict]:
    """Sensor and observer of the Level 3 loop for N cells, and what was used (for the record).

    The sensor is the scenario's ``[sensors]`` (its ``delay`` where the table gives one, else
    :data:`DGNSS`'s), or the :data:`DGNSS` defaults without ``[sensors]``. The observer is the
    scenario's ``[observer]`` (or the default passive one): a passive observer's wave filter is
    tuned to each cell's peak frequency ``2 pi / Tp`` unless ``omega0`` is given; a Kalman filter
    is built as the scenario defines it (:func:`shipdp.environment.schema.build_estimation`).
    """
    from ..environment.schema import ObserverSection, build_estimation
    s = sc.sensors
    if s is not None:
        delay = float(s.delay) if "delay" in s.model_fields_set else float(DGNSS["delay"])
        params = SensorParams(s.position_noise_std, math.radians(s.heading_noise_std_deg), s.rate,
                              tuple(tuple(d) for d in s.dropouts), delay)
        used: dict[str, Any] = {"source": "scenario" + ("" if "delay" in s.model_fields_set else
                                                        " (delay: the DGNSS-class default)"),
                                "position_noise_std_m": s.position_noise_std,
                                "heading_noise_std_deg": s.heading_noise_std_deg, "rate_hz": s.rate}
    else:
        d = DGNSS
        delay = float(d["delay"])
        params = SensorParams(d["position_noise_std"], math.radians(d["heading_noise_std_deg"]), d["rate"], (), delay)
        used = {"source": "DGNSS-class defaults", "position_noise_std_m": d["position_noise_std"],
                "heading_noise_std_deg": d["heading_noise_std_deg"], "rate_hz": d["rate"]}
    used["delay_s"] = delay
    sensor = PositionSensor(params)
    o = sc.observer if sc.observer is not None else ObserverSection()
    if o.type != "passive":
        est = build_estimation(sc, nominal.inertia_scale())
        used["observer"] = {"type": o.type, "wave_filtering": o.wave_filtering,
                            "tuning": "as the scenario defines it (its own sea state)"}
        return sensor, est["observer"], used
    lam = o.wave_damping if o.wave_damping is not None else fitted_damping("pierson-moskowitz")
    w0 = (np.full((len(peak_period), 3), o.omega0) if o.omega0 is not None
          else np.repeat((2 * math.pi / np.asarray(peak_period))[:, None], 3, axis=1))
    gains = default_gains(np.broadcast_to(nominal.inertia_scale(), (len(peak_period), 3)), w0, lam, notch=o.notch,
                          cutoff_ratio=o.cutoff_ratio, bias_ratio=o.bias_ratio,
                          bias_time_constant=o.bias_time_constant)
    used["observer"] = {"type": "passive", "wave_filtering": o.wave_filtering,
                        "omega0": "2 pi / Tp of each condition" if o.omega0 is None else o.omega0,
                        "wave_damping": lam, "notch": o.notch, "cutoff_ratio": o.cutoff_ratio,
                        "bias_ratio": o.bias_ratio}
    return sensor, PassiveObserver(gains, wave_filtering=o.wave_filtering), used


# --------------------------------------------------------------------------- simulating cells

@dataclass(frozen=True)
class CellStats:
    """Judged statistics of simulated cells, each (M,) (degrees where the name says so).

    ``held``: inside both limits over the whole judged window and not diverged.
    ``position_*``: radial distance of the low-frequency position from the set-point (m);
    ``heading_*``: absolute heading deviation (deg); both over the judged window.
    ``mean_thrust``: (M, 3) mean delivered body force over the judged window (N, N, N m).

    What costs capability, over the judged window (:class:`ThrustStatistics`, every controller period):
    ``saturation``: fraction of the time some thruster's allocated command is at a limit of its range
    (the lower one only where the thruster reverses); ``shortfall``: fraction of the time the allocation
    could not give the force the controller asked for (an axis at its limit);
    ``thrust_variation_per_h``: total variation of the delivered thrusts per hour, each over its maximum
    thrust, summed over the thrusters (full-scale strokes per hour: chattering);
    ``observer_error_m``, ``observer_error_deg``: root mean square of the observer's position (m) and
    heading (deg) estimation error, sampled as the pose is.
    """

    held: np.ndarray
    position_mean: np.ndarray
    position_std: np.ndarray
    position_min: np.ndarray
    position_max: np.ndarray
    heading_mean_deg: np.ndarray
    heading_std_deg: np.ndarray
    heading_min_deg: np.ndarray
    heading_max_deg: np.ndarray
    mean_thrust: np.ndarray
    saturation: np.ndarray
    shortfall: np.ndarray
    thrust_variation_per_h: np.ndarray
    observer_error_m: np.ndarray
    observer_error_deg: np.ndarray

    FIELDS = ("held", "position_mean", "position_std", "position_min", "position_max", "heading_mean_deg",
              "heading_std_deg", "heading_min_deg", "heading_max_deg", "mean_thrust", "saturation", "shortfall",
              "thrust_variation_per_h", "observer_error_m", "observer_error_deg")
    #: the per-cell scalars, (M,) each
    SCALARS = tuple(f for f in FIELDS if f not in ("held", "mean_thrust"))

    def as_dict(self) -> dict[str, np.ndarray]:
        return {f: getattr(self, f) for f in self.FIELDS}

    @property
    def severity(self) -> np.ndarray:
        """Largest excursion over its limit's size, (M,): below 1 inside both limits."""
        return np.maximum(self.position_max / POSITION_LIMIT, self.heading_max_deg / HEADING_LIMIT_DEG)


def _failed_stats(m: int) -> dict[str, np.ndarray]:
    nan = np.full(m, np.nan)
    return {"held": np.zeros(m, bool), **{f: nan.copy() for f in CellStats.SCALARS},
            "mean_thrust": np.full((m, 3), np.nan)}


def _fed_groups(groups, entries) -> list:
    """The power groups that still feed one of ``entries`` (the others are lost with their thrusters)."""
    keys = {name_key(e.group) for e in entries if e.group is not None}
    return [g for g in groups if name_key(g.name) in keys]


class _ThrustTally(NamedTuple):
    """:class:`ThrustStatistics`'s state: periods counted, periods saturated and short (N,), the summed
    per-unit thrust variation (N,) and the delivered thrusts at the last period's end (N, m) N."""

    periods: int
    saturated: np.ndarray
    short: np.ndarray
    variation: np.ndarray
    last: np.ndarray | None


@dataclass(frozen=True)
class ThrustStatistics:
    """A period hook (:class:`~shipdp.sim.transition.PeriodHook`) that tallies, over the periods that
    start at or after ``start`` (s), what costs capability (:class:`CellStats`): saturation of the
    thrusters' commands, shortfall of the allocation and the total variation of the delivered thrusts.

    At the start of period ``k`` it reads the actuation state of period ``k - 1`` (its allocation and the
    thrusts at its end), so it changes neither the command nor the state.
    """

    start: float
    #: relative margin within which a command counts as at its limit
    margin: float = 1e-6
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    def init(self, transition, n: int) -> _ThrustTally:
        z = np.zeros(n)
        return _ThrustTally(0, z, z, z, None)

    def apply(self, tally: _ThrustTally, transition, state, command):
        a = state.actuation
        if a.last is None:  # period 0: nothing allocated yet
            return command, state, tally
        counted = (state.k - 1) * transition.dt >= self.start - 1e-9
        if tally.last is None:
            return command, state, tally._replace(last=a.thrust) if counted else tally
        top, bottom, reverses, full = self._limits(transition.actuation.params)
        cmd = a.last.thrust
        sat = ((cmd >= top) | (reverses & (cmd <= bottom))).any(axis=1)
        step = (np.abs(a.thrust - tally.last) / full).sum(axis=1)
        return command, state, _ThrustTally(tally.periods + 1, tally.saturated + sat,
                                            tally.short + ~a.last.attainable.astype(bool), tally.variation + step,
                                            a.thrust)

    def apply_many(self, tally: _ThrustTally, transition, state, block) -> _ThrustTally:
        """The block form (:class:`~shipdp.sim.fused.ActuationBlock`): :meth:`apply` at the start of the periods
        ``state.k .. state.k + K - 1`` run compiled, where the actuation of period ``state.k + i`` is the block's
        row ``i``; the same tally, summed in the same order."""
        _, _, tally = self.apply(tally, transition, state, None)  # period state.k reads the state it starts from
        k0, dt = state.k, transition.dt
        # period k0 + 1 + i reads row i; it counts from the first period starting at or after `start`
        rows = [i for i in range(block.thrust.shape[0] - 1) if (k0 + i) * dt >= self.start - 1e-9]
        if not rows:
            return tally
        first = rows[0]
        thrust = block.thrust[first:-1]
        if tally.last is None:  # the first period counted only keeps its thrusts
            tally, thrust = tally._replace(last=thrust[0]), thrust[1:]
            first += 1
        if not len(thrust):
            return tally
        top, bottom, reverses, full = self._limits(transition.actuation.params)
        cmd = block.thrust_cmd[first:-1]
        sat = ((cmd >= top) | (reverses & (cmd <= bottom))).any(axis=2)
        assert tally.last is not None  # set above when it was not
        prev = np.concatenate([tally.last[None], thrust[:-1]])
        step = (np.abs(thrust - prev) / full).sum(axis=2)
        # the sums of apply, period by period: counts exact in any order, the variation accumulated in turn
        variation = np.add.accumulate(np.concatenate([tally.variation[None], step]), axis=0)[-1]
        return _ThrustTally(tally.periods + len(thrust), tally.saturated + sat.sum(axis=0),
                            tally.short + (~block.attainable[first:-1]).sum(axis=0), variation, thrust[-1])

    def _limits(self, p) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The thresholds of a saturated command, whether each thruster reverses and its maximum thrust, of the
        thrusters ``p``; kept for the last ``p`` seen (every period reads them)."""
        cached = self._cache.get("limits")
        if cached is None or cached[0] is not p:
            cached = self._cache["limits"] = (p, p.max_thrust * (1.0 - self.margin),
                                              p.min_thrust * (1.0 - self.margin), p.min_thrust < 0, p.max_thrust)
        return cached[1:]

    def result(self, tally: _ThrustTally, dt: float) -> dict[str, np.ndarray]:
        """``saturation``, ``shortfall`` (fractions of the judged time) and ``thrust_variation_per_h``
        (per hour), each (N,)."""
        n = max(tally.periods, 1)
        return {"saturation": tally.saturated / n, "shortfall": tally.short / n,
                "thrust_variation_per_h": tally.variation / (n * dt / 3600.0)}


def case_plant(sc, base_plant, lost: tuple[str, ...], env: EnvironmentParams) -> Plant | None:
    """The plant of a failure case (thrusters in ``lost`` removed); None when no thruster is left.
    The scenario's power groups feed the thrusters left (a group lost takes its power with it)."""
    entries = [e for e in sc.thruster if e.name not in set(lost)]
    if not entries:
        return None
    thr = ThrusterSystem.from_tables(entries, sc.allocation, _fed_groups(sc.power_group, entries))
    return Plant(base_plant.vessel, thr.box(), env, thr)


def simulate_cells(spec: Level3Spec, lost: tuple[str, ...], cells: np.ndarray, *, save_every: int | None = None,
                   keep_series: bool = False) -> dict[str, Any]:
    """Simulate cells ``(direction_deg, condition, realization)`` (M, 3) of one failure case in one batch.

    Returns
    -------
    dict
        The :class:`CellStats` fields, ``vessel_steps`` (int), and with ``keep_series`` the saved
        ``t`` (T,), ``eta`` (M, T, 3), ``tau`` (M, T, 3) and thruster signals.
    """
    rt = runtime_of(spec)
    sc = rt.scenario
    cells = np.asarray(cells, dtype=float).reshape(-1, 3)
    m = cells.shape[0]
    theta = np.radians(cells[:, 0])
    k = cells[:, 1].astype(int)
    env, _ = sea_batch(sc, sc.vessel.hull.build(), rt.plant.vessel, theta, k)
    plant = case_plant(sc, rt.plant, lost, env)
    dt = rt.settings.controller_period
    settings = SimulationSettings(spec.simulated, dt, rt.settings.substeps)
    if plant is None:
        return {**_failed_stats(m), "vessel_steps": 0}
    runs = [cell_run(d, kk, r) for d, kk, r in cells]
    sensor, observer, _ = estimation(sc, rt.nominal, dt, PEAK_PERIOD[k])
    every = save_every or max(int(round(JUDGE_EVERY / dt)), 1)
    r0 = rt.reference
    ref = ReferenceParams(setpoint=np.zeros(3), natural_frequency=r0.natural_frequency[:1],
                          damping_ratio=r0.damping_ratio[:1], max_velocity=r0.max_velocity[:1])
    tally = ThrustStatistics(spec.ramp_in)
    res = simulate(plant, rt.controllers[spec.controller], ref, settings, initial_eta=np.zeros(3),
                   initial_nu=np.zeros(3), nominal=rt.nominal, name=spec.controller, save=SaveAt(every),
                   on_divergence="mask", rngs=stream_rngs(spec.seed, ENVIRONMENT, runs), sensor=sensor,
                   observer=observer, sensor_rngs=stream_rngs(spec.seed, SENSOR, runs), hooks=(tally,),
                   wind_sensor=rt.wind_sensor)
    assert res.eta is not None and res.tau is not None  # saved: SaveAt above
    out: dict[str, Any] = judge(res.t, res.eta, res.tau, res.diverged, spec.ramp_in,
                                estimate=res.signals.get("estimated_eta"))
    out.update(tally.result(res.hook_states[0], dt))
    out["vessel_steps"] = int(m * settings.steps)
    if keep_series:
        out.update(t=res.t, eta=res.eta, tau=res.tau, signals=res.signals)
    return out


def judge(t: np.ndarray, eta: np.ndarray, tau: np.ndarray, diverged: np.ndarray, ramp_in: float,
          estimate: np.ndarray | None = None) -> dict:
    """[6.1.3.4], [6.1.4.1]: held or not, and the [6.1.3.7] statistics over the judged window ``t >= ramp_in``.

    ``eta`` (M, T, 3) is the low-frequency pose (m, m, rad) with the set-point at the origin, heading 0;
    ``estimate`` (M, T, 3), the observer's estimate of it, gives the observer's error (NaN without one).
    """
    w = t >= ramp_in - 1e-9
    m = eta.shape[0]
    # cell by cell, each cell's samples contiguous: a sum's order (NumPy's pairwise summation follows the memory
    # layout) and so the bytes of a cell's statistics do not depend on the cells batched with it
    names = ("position_mean", "position_std", "position_min", "position_max", "heading_mean_deg", "heading_std_deg",
             "heading_min_deg", "heading_max_deg", "observer_error_m", "observer_error_deg")
    stats = {f: np.full(m, np.nan) for f in names}
    stats["mean_thrust"] = np.full((m, 3), np.nan)
    with np.errstate(invalid="ignore"):
        for i in range(m):
            e = np.ascontiguousarray(eta[i, w])
            pos = np.hypot(e[:, 0], e[:, 1])
            hdg = np.degrees(np.abs(wrap_angle(e[:, 2])))
            for f, v in zip(names[:8], (pos.mean(), pos.std(), pos.min(), pos.max(), hdg.mean(), hdg.std(),
                                        hdg.min(), hdg.max())):
                stats[f][i] = v
            stats["mean_thrust"][i] = np.ascontiguousarray(tau[i, w]).mean(axis=0)
            if estimate is not None:
                err = np.ascontiguousarray(estimate[i, w]) - e
                stats["observer_error_m"][i] = np.sqrt(np.mean(err[:, 0] ** 2 + err[:, 1] ** 2))
                stats["observer_error_deg"][i] = np.degrees(np.sqrt(np.mean(wrap_angle(err[:, 2]) ** 2)))
        held = (~np.asarray(diverged, bool) & (stats["position_max"] < POSITION_LIMIT)
                & (stats["heading_max_deg"] < HEADING_LIMIT_DEG))
    return {"held": held, **stats}


# --------------------------------------------------------------------------- the search

def search_step(start: np.ndarray, held: dict[tuple[int, int], bool]) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """One round of the search over directions: the DP numbers settled so far and the cells to run next.

    Parameters
    ----------
    start : (H,) int
        Each direction's starting condition (its Level 1 number, at least 1).
    held : dict (direction index, condition) -> bool
        Conditions already judged (held by every realization, [6.1.3.6]).

    Returns
    -------
    numbers : (H,) int
        The DP number of each settled direction, -1 where not settled.
    todo : list of (direction index, condition)
        The next condition of each unsettled direction: one up from its highest held one,
        or one down from its lowest failed one, starting at ``start``.
    """
    numbers = np.full(len(start), -1)
    todo = []
    for h, k0 in enumerate(start):
        tested = {k: v for (hh, k), v in held.items() if hh == h}
        if not tested:
            todo.append((h, int(k0)))
            continue
        ok = [k for k, v in tested.items() if v]
        bad = [k for k, v in tested.items() if not v]
        lo = max(ok) if ok else 0
        hi = min([k for k in bad if k > lo], default=MAX_DP_NUMBER + 1)
        if hi == lo + 1 or lo == MAX_DP_NUMBER:
            numbers[h] = lo
        elif ok:  # stepping up from a held condition
            todo.append((h, lo + 1))
        else:
            nxt = min(bad) - 1
            if nxt < 1:
                numbers[h] = 0
            else:
                todo.append((h, nxt))
    return numbers, todo
