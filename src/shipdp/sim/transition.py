"""The transition: N vessels advanced by one controller period, given the command.

One object holds the parameters of a batch (plant, period, substeps, sensor
and observer) and steps an explicit :class:`TransitionState`, in the spirit
of Gymnasium's functional ``transition(state, action, params, rng)``::

    tr = Transition(plant, dt, substeps, rngs=..., sensor=..., observer=..., sensor_rngs=...)
    state = tr.init(eta0, nu0)                 # state.measurement: what a controller is told at t = 0
    out, state = tr.step(state, command)      # one period: force delivered over it, the state at t + dt

A period from ``t_k = k dt`` is, in this order:

1. the period hooks (:class:`PeriodHook`; a fault schedule plugs in here) may change the command or state;
2. actuation (:mod:`shipdp.sim.actuation`): the paper's box actuator or thrust allocation with per-thruster
   dead-zone, saturation and lag, giving the force held over the period;
3. the plant (:class:`~shipdp.sim.stepper.PlantStepper`): fixed-step RK4 with the force and the environment's
   sample held, wind and current loads at every stage;
4. the environment's random processes (:class:`~shipdp.sim.disturbance.EnvironmentProcess`) move on to
   ``t_{k+1}`` and are sampled at the new state (Gauss-Markov bias, wave motion and drift, gusts);
5. sensing (:class:`~shipdp.sim.sensing.Sensing`): the sensor reads the new true pose plus the wave motion,
   the observer takes the reading and the force of the period; without a sensor the measurement is the
   true state. A wind sensor, where there is one, adds its reading of the wind.

``simulate`` (and so Monte Carlo and the tuner), the Gym environments and any
other driver step through this one object, so none carries physics of its own.
The randomness comes from the generators handed in, made by the one seeding
scheme (:mod:`shipdp.sim.noise`).

The state is explicit: the true state, the actuation's and the hooks' states,
the environment's processes (:class:`~shipdp.sim.disturbance.EnvState`) and
the sensor's and observer's states (:class:`~shipdp.sim.sensing.SenseState`)
are values that a step reads and replaces, never changes. The one part a step
consumes in place is the random streams (the per-vessel generators behind the
environment's and the sensor's noise); :meth:`TransitionState.copy` gives a
state with its own copy of them, so that a state copied and stepped from twice
gives the same period twice (a what-if from one state, an FMU's rollback).
The :class:`Transition` holds only parameters.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..controllers.base import ControllerContext, Measurement
from ..model.vessel import VesselParams
from .actuation import Actuation, BoxActuation
from .disturbance import EnvironmentModel, EnvSample, EnvState
from .plant import Plant
from .sensing import SenseState, Sensing
from .stepper import PlantStepper

__all__ = ["Transition", "TransitionState", "StepOutput", "PeriodHook", "rk4_resolves"]


@dataclass(frozen=True, eq=False)
class TransitionState:
    """The state of a batch at ``t = k dt``.

    Attributes
    ----------
    k : int
        Periods done.
    x : ndarray, shape (N, 6)
        True state ``[x, y, psi, u, v, r]`` (m, m, rad, m/s, m/s, rad/s).
    actuation : object
        The actuation's state (thrust, allocation; None for the box actuator).
    sample : EnvSample
        The environment's sample held over the coming period.
    measurement : Measurement
        What a controller is told at ``t``: the observer's estimate, or the true state without a sensor.
    sensed : dict of name -> ndarray
        The sensor's reading, its validity and the estimate at ``t`` (empty without a sensor).
    environment : EnvState
        The environment's random processes.
    sensing : SenseState
        The sensor's and the observer's states, the last reading and the force applied over the period.
    hooks : tuple
        The period hooks' states, in the order of :attr:`Transition.hooks`.
    """

    k: int
    x: np.ndarray
    actuation: Any
    sample: EnvSample
    measurement: Measurement
    sensed: dict
    environment: EnvState
    sensing: SenseState
    hooks: tuple = ()

    def copy(self) -> TransitionState:
        """The same state with its own copy of the random streams: stepping it and stepping this one give
        the same result (every other part is a value that a step replaces, never changes)."""
        return replace(self, environment=self.environment.copy(), sensing=self.sensing.copy())


@dataclass(frozen=True, eq=False)
class StepOutput:
    """What a period gave: ``tau`` (N, 3) the body-frame force delivered over it (N, N, N m), ``command``
    (N, 3) the command actuated (after the hooks), and ``signals``, the actuation's named (N, k) signals."""

    tau: np.ndarray
    command: np.ndarray
    signals: dict


@runtime_checkable
class PeriodHook(Protocol):
    """Something that acts once per period before actuation, such as a fault schedule.

    ``init(transition, n) -> hook_state``;
    ``apply(hook_state, transition, state, command) -> (command, state, hook_state)``, called at the start of
    every period with the state at ``t = state.k * transition.dt`` and the controller's command (N, 3). It may
    return a changed command (a thruster lost) or state (a changed actuation state); it must not change its
    inputs in place.

    A hook that only looks (changes neither command nor state) may also have a block form, which lets the
    compiled periods (:mod:`shipdp.sim.fused`) run with it: ``apply_many(hook_state, transition, state,
    block) -> hook_state``, the same as ``apply`` at the start of the periods ``state.k .. state.k + K - 1``
    with the actuation of period ``state.k + i`` given by row ``i`` of ``block``
    (:class:`~shipdp.sim.fused.ActuationBlock`).
    """

    def init(self, transition: Transition, n: int) -> Any: ...

    def apply(self, hook_state: Any, transition: Transition, state: TransitionState,
              command: np.ndarray) -> tuple[np.ndarray, TransitionState, Any]: ...


class Transition:
    """The parameters of N vessels' period (see the module docstring).

    Parameters
    ----------
    plant : Plant
        True vessels, actuators and environment (batch N, or 1 for shared parts).
    dt : float
        Controller period (s).
    substeps : int
        RK4 steps per period.
    nominal : VesselParams, optional
        The model an observer (and a controller, through :attr:`context`) is given; default the true vessel.
    rngs : sequence of numpy.random.Generator, optional
        One per vessel for the environment's random processes (stream ``ENVIRONMENT``).
    sensor, observer : optional
        Position sensor and observer (:mod:`shipdp.estimation`).
    sensor_rngs : sequence of numpy.random.Generator, optional
        One per vessel for the sensor noise (stream ``SENSOR``).
    hooks : sequence of PeriodHook
        Applied in order at the start of every period.
    wind_sensor : WindSensor, optional
        Its reading of the wind joins every measurement (:mod:`shipdp.estimation.wind_sensor`).
    """

    def __init__(self, plant: Plant, dt: float, substeps: int = 1, *, nominal: VesselParams | None = None,
                 rngs: Sequence[np.random.Generator] | None = None, sensor: Any = None, observer: Any = None,
                 sensor_rngs: Sequence[np.random.Generator] | None = None, hooks: Sequence[PeriodHook] = (),
                 wind_sensor: Any = None):
        n = plant.batch_size
        self.n, self.dt, self.substeps = n, float(dt), int(substeps)
        self.plant = plant = plant.broadcast(n)
        self.actuation: Actuation = BoxActuation(plant.actuator) if plant.thrusters is None \
            else plant.thrusters.actuation(n)
        self.stepper = PlantStepper(plant.vessel, plant.environment, self.dt, self.substeps)
        wind = plant.environment.wind
        self.context = ControllerContext(nominal=(nominal or plant.vessel).broadcast(n), limit=self.actuation.limit,
                                         dt=self.dt, windage=None if wind is None else wind.broadcast(n))
        self.sensor, self.observer, self.wind_sensor = sensor, observer, wind_sensor
        self.environment = EnvironmentModel(plant.environment)
        self.sensing = Sensing(sensor, observer, self.context, wind_sensor,
                               None if wind is None else self.context.windage.direction)
        self._rngs, self._sensor_rngs = rngs, sensor_rngs
        self.hooks = tuple(hooks)

    @property
    def limit(self) -> np.ndarray:
        """Per-axis force limits (N, 3) told to a controller: N, N, N m."""
        return self.actuation.limit

    @property
    def sensed(self) -> bool:
        """True when a sensor and observer stand between the plant and the controller."""
        return self.sensor is not None

    def init(self, initial_eta: np.ndarray, initial_nu: np.ndarray) -> TransitionState:
        """The state at ``t = 0`` from the initial pose (N, 3) or (3,) (m, m, rad) and body velocity
        (m/s, m/s, rad/s); its measurement is the first thing a controller is told.

        Each call starts new random processes from the generators given (a transition is initialised once;
        copy a state, :meth:`TransitionState.copy`, to step from it more than once).
        """
        n = self.n
        x = np.zeros((n, 6))
        x[:, :3], x[:, 3:] = np.broadcast_to(initial_eta, (n, 3)), np.broadcast_to(initial_nu, (n, 3))
        env = self.environment.init(self._rngs)
        sample = self.environment.sample(env, x)
        meas, sensing = self.sensing.measure(self.sensing.init(self._sensor_rngs), 0.0, x, sample.eta_wave,
                                             sample.wind_speed)
        hooks = tuple(h.init(self, n) for h in self.hooks)
        return TransitionState(0, x, self.actuation.init(n), sample, meas, self.sensing.signals(sensing, meas), env,
                               sensing, hooks)

    def actuate(self, state: TransitionState, command: np.ndarray) -> tuple[StepOutput, TransitionState]:
        """The period's hooks and actuation only: the force delivered over the period from ``state``, and the
        state with the actuation (and hooks) moved on but the plant not yet advanced."""
        hooks = state.hooks
        if self.hooks:
            hs = list(hooks)
            for i, h in enumerate(self.hooks):
                command, state, hs[i] = h.apply(hs[i], self, state, command)
            hooks = tuple(hs)
        tau, astate = self.actuation.step(state.actuation, command, self.dt)
        s = state  # with the actuation moved on, built directly (dataclasses.replace is slow at a batch of one)
        return StepOutput(tau, command, self.actuation.signals(astate)), TransitionState(
            s.k, s.x, astate, s.sample, s.measurement, s.sensed, s.environment, s.sensing, hooks)

    def advance(self, state: TransitionState, tau: np.ndarray) -> TransitionState:
        """The plant, environment and sensing over one period with the delivered force ``tau`` (N, 3) held."""
        t = state.k * self.dt
        x = self.stepper(state.x, tau, t, state.sample)
        env = self.environment.advance(state.environment, self.dt)
        k = state.k + 1
        sample = self.environment.sample(env, x)
        meas, sensing = self.sensing.measure(Sensing.applied(state.sensing, tau), k * self.dt, x, sample.eta_wave,
                                             sample.wind_speed)
        return TransitionState(k, x, state.actuation, sample, meas, self.sensing.signals(sensing, meas), env,
                               sensing, state.hooks)

    def step(self, state: TransitionState, command: np.ndarray) -> tuple[StepOutput, TransitionState]:
        """One controller period from ``state`` with ``command`` (N, 3) (N, N, N m) held: hooks, actuation,
        plant, environment, sensing. Returns what the period gave and the state at ``t + dt``."""
        out, state = self.actuate(state, command)
        return out, self.advance(state, out.tau)


def rk4_resolves(mass: np.ndarray, linear_damping: np.ndarray, h: float) -> bool:
    """True when fixed-step RK4 of step ``h`` (s) resolves every mode of the plant at rest.

    The velocity modes near rest are ``nu' = -M^-1 D_l nu``; RK4 multiplies a mode of eigenvalue ``lambda``
    by ``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24``, ``z = h lambda``, per step, where the plant multiplies it by
    ``exp(z)``. For ``|z| <= 1`` the two agree within 2 % per step; beyond, the integrated mode decays
    visibly slower than the plant's (by 23 % per step at ``z = -1.5``) and for ``z < -2.785`` it grows. So
    a plant passes when ``h |lambda| <= 1`` for every mode: the step no longer than the fastest time constant.
    A nearly singular M (after per-entry scaling) makes such a fast mode. Quadratic damping, stiffer at
    speed, is not included.
    """
    lam = np.linalg.eigvals(np.linalg.solve(np.asarray(mass, dtype=float), np.asarray(linear_damping, dtype=float)))
    return bool(np.all(np.abs(lam) * h <= 1.0))
