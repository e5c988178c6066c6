"""The sampled-data closed loop.

The controller runs as a zero-order hold at ``controller_period``; between
samples the plant is integrated with fixed-step RK4 (``substeps`` steps per
period). Everything is batched over a leading vessel axis. Sample ``k``
(``t_k = k dt``, ``k = 0..K``) records the state at ``t_k``, the reference at
``t_k`` and the command computed from them, which is held over
``[t_k, t_{k+1})``; the command at ``t_K`` is recorded but not applied.
Per period the loop reads: the reference
(:class:`~shipdp.sim.reference_stream.ReferenceStream`), ``controller.step`` on
the measurement, the divergence monitor
(:class:`~shipdp.sim.divergence.DivergenceMonitor`), one
:meth:`Transition.step <shipdp.sim.transition.Transition.step>` (actuation,
plant, environment, sensing: all the physics, shared with the Gym
environments) and the :class:`~shipdp.sim.recorder.Recorder`. In the common
case whole blocks of such periods run in one compiled call
(:class:`~shipdp.sim.fused.FusedPeriods`), with the same bytes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Literal

import numpy as np

from ..controllers.base import HasAllocationFeedback, HasDiagnostics
from ..metrics import MetricsAccumulator
from ..metrics.station_keeping import StationKeepingAccumulator
from ..model.reference import ReferenceParams
from ..model.vessel import VesselParams
from .actuation import Allocating
from .divergence import DivergenceMonitor
from .fused import FusedPeriods
from .plant import Plant, SimulationSettings
from .recorder import Recorder, SaveAt
from .reference_stream import ReferenceStream
from .result import SimulationDiverged, SimulationResult
from .transition import PeriodHook, Transition

__all__ = ["simulate"]


def simulate(plant: Plant, controller: Any, reference: ReferenceParams, settings: SimulationSettings, *,
             initial_eta: np.ndarray, initial_nu: np.ndarray, nominal: VesselParams | None = None,
             name: str = "controller", save: SaveAt | None = SaveAt(),
             on_divergence: Literal["raise", "mask"] = "raise",
             rngs: Sequence[np.random.Generator] | None = None,
             progress: Callable[[int, int], None] | None = None, sensor: Any = None, observer: Any = None,
             sensor_rngs: Sequence[np.random.Generator] | None = None,
             hooks: Sequence[PeriodHook] = (), wind_sensor: Any = None) -> SimulationResult:
    """Run one controller in closed loop on a batch of N vessels.

    Parameters
    ----------
    plant : Plant
        True vessels, actuators and environment (batch N, or 1 for shared parts).
    controller : object following :class:`~shipdp.controllers.base.Controller`.
    reference : ReferenceParams
        Reference model (batch N or 1).
    settings : SimulationSettings
    initial_eta, initial_nu : ndarray, shape (N, 3) or (3,)
        Initial pose (m, m, rad) and body velocity (m/s, m/s, rad/s).
    nominal : VesselParams, optional
        Model handed to the controller; defaults to the true vessel.
    name : str
        Controller name for messages and results.
    save : SaveAt or None
        Which samples to keep as time series; ``None`` keeps none.
    on_divergence : {"raise", "mask"}
        ``"raise"``: stop at the first faulty period and raise
        :class:`SimulationDiverged` carrying the partial result. ``"mask"``:
        mark the vessel diverged, freeze it at zero and go on.
    rngs : sequence of numpy.random.Generator, optional
        One per vessel for the environment's random processes (see
        :mod:`shipdp.sim.noise` for the seeding scheme).
    progress : callable(k, K), optional
        Called about every 1 % of the run.
    sensor, observer : optional
        Position sensor and observer (:mod:`shipdp.estimation`); with them the
        controller gets the observer's estimate, without them the true state.
    sensor_rngs : sequence of numpy.random.Generator, optional
        One per vessel for the sensor noise (stream ``SENSOR``).
    hooks : sequence of PeriodHook
        Acting at the start of every period, before actuation (a fault schedule;
        :class:`~shipdp.sim.transition.PeriodHook`).
    wind_sensor : WindSensor, optional
        Its reading of the wind joins the measurement (:mod:`shipdp.estimation.wind_sensor`); it draws
        from the ``sensor_rngs``.
    """
    dt, kmax = float(settings.controller_period), settings.steps
    tr = Transition(plant, dt, settings.substeps, nominal=nominal, rngs=rngs, sensor=sensor, observer=observer,
                    sensor_rngs=sensor_rngs, hooks=hooks, wind_sensor=wind_sensor)
    n, actuation = tr.n, tr.actuation
    state = tr.init(initial_eta, initial_nu)
    refs = ReferenceStream(reference, state.x[:, :3], dt)
    # the paper's du with thrusters: the force asked for against the force allocated
    allocating = actuation if isinstance(actuation, Allocating) and isinstance(controller, HasAllocationFeedback) \
        else None
    sk = StationKeepingAccumulator(n, kmax) if tr.sensed or tr.plant.environment.is_sea else None
    cstate = controller.init(tr.context, state.measurement, refs.at(0))
    diagnose = controller.diagnostics if isinstance(controller, HasDiagnostics) else None
    rec, acc, mon = Recorder(save, n, kmax), MetricsAccumulator(n, tr.limit, dt), DivergenceMonitor(n)
    # the common case runs whole blocks of periods in one compiled call, the same bytes as below (sim/fused.py)
    fused = FusedPeriods.of(tr, controller) if allocating is None and diagnose is None else None
    every, stop, k = max(kmax // 100, 1), None, 0
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        while k <= kmax:
            if fused is not None and not mon.any_diverged:
                k, state, cstate = fused.run(k, kmax, state, cstate, refs, acc, sk, rec)
                if progress is not None:
                    progress(k, kmax)
            t, ref, x, meas, sensed = k * dt, refs.at(k), state.x, state.measurement, state.sensed
            cmd, cstate = controller.step(cstate, meas, ref)
            cmd = np.asarray(cmd, dtype=float)
            diag = diagnose(cstate) if diagnose is not None else {}
            if mon.check(t, x, cmd, diag) and on_divergence == "raise":
                stop = k
                break
            if mon.any_diverged:  # masked vessels are frozen at rest with no command
                x[mon.diverged] = 0.0
                cmd = np.where(mon.diverged[:, None], 0.0, cmd)
            # the last sample's command is actuated and recorded, not applied
            out, state = tr.step(state, cmd) if k < kmax else tr.actuate(state, cmd)
            tau = out.tau
            if allocating is not None:
                cstate = controller.allocated(cstate, allocating.allocated(state.actuation))
            acc.track(x[:, :3], ref.eta)
            if sk is not None:
                sk.track(x[:, :3], meas.eta, ref.setpoint)
            if rec.due(k):
                rec.record(k, {"eta": x[:, :3], "nu": x[:, 3:], "eta_ref": ref.eta, "eta_ref_dot": ref.eta_dot,
                               "tau": tau, "tau_cmd": cmd, **{"diag:" + d: v for d, v in diag.items()},
                               **out.signals, **sensed})
            if k == kmax:
                break
            acc.force(tau, cmd)
            if progress is not None and k % every == 0:
                progress(k, kmax)
            k += 1
    if progress is not None and stop is None:
        progress(kmax, kmax)
    return _finish(name, controller, refs.at(min(k, kmax)).setpoint, tr.limit, dt, rec, acc, mon, state.x, stop,
                   sk, state.hooks)


def _finish(name: str, controller: Any, setpoint: np.ndarray, limit: np.ndarray, dt: float, rec: Recorder,
            acc: MetricsAccumulator, mon: DivergenceMonitor, x: np.ndarray, stop: int | None,
            sk: StationKeepingAccumulator | None = None, hook_states: tuple = ()) -> SimulationResult:
    """Assemble the result; raise :class:`SimulationDiverged` if the run stopped at a fault."""
    idx, buf = rec.series(stop)
    n = mon.diverged.shape[0]
    empty = np.empty((n, 0, 3)) if rec.every else None  # saved nothing before an early stop
    series = {f: buf.get(f, empty) for f in ("eta", "nu", "eta_ref", "eta_ref_dot", "tau", "tau_cmd")}
    diag = {k[5:]: v for k, v in buf.items() if k.startswith("diag:")}
    signals = {k: v for k, v in buf.items() if k not in series and not k.startswith("diag:")}
    metrics = acc.result(setpoint).masked(mon.diverged)
    result = SimulationResult(
        controller_name=name, t=idx * dt, **series, diagnostics=diag,
        diagnostic_columns=dict(controller.diagnostic_columns) if isinstance(controller, HasDiagnostics) else {},
        metrics=metrics, diverged=mon.diverged, diverged_time=mon.time, diverged_quantity=mon.quantity,
        setpoint=np.array(setpoint), limit=np.array(limit), controller_period=dt, record_every=rec.every,
        complete=stop is None, final_state=x, signals=signals,
        station_keeping=None if sk is None else sk.result().masked(mon.diverged), hook_states=hook_states)
    if stop is not None:
        i = mon.first
        raise SimulationDiverged(float(mon.time[i]), i, mon.quantity[i], name, result)
    return result
