"""CPU time of the azimuth allocation kernel alone, per vessel-period, on the full loop's own demands.

Runs the full real-sea loop (``shipdp.studies.bench.FULL_LOOP``, drawn as ``shipdp montecarlo``
draws it) on its Python path, recording the commands the controller gives the thrusters each period,
then replays the compiled kernel of that slot (``shipdp.actuation.system._azimuth_qp_period``: QP
allocation with azimuths and the thrusters' response) on them, chaining its own state from period to
period, and reports the CPU time (``time.process_time``) per vessel-period (median of the repeats).
It also gives how many sequential-QP iterations the vessels took, from
``QPAllocation._solve`` on the recorded states of every tenth period. Usage::

    python benchmarks/azimuth_allocation.py [BATCH [DURATION_S [REPEATS]]]    # default 1000 60 5
"""
import sys
import time

import numpy as np

import shipdp.actuation.system as system
import shipdp.sim.loop as loop
from shipdp.actuation.allocation import AllocationState
from shipdp.config.scenario import build_runtime, parse_scenario
from shipdp.sim import SimulationSettings, simulate
from shipdp.sim.noise import ENVIRONMENT, SENSOR, stream_rngs
from shipdp.studies.bench import FULL_LOOP
from shipdp.studies.montecarlo import draw_plants


def main(n: int = 1000, duration: float = 60.0, repeats: int = 5) -> None:
    sc = parse_scenario(FULL_LOOP)
    rt = build_runtime(sc)
    runs = np.arange(n)
    plant, _ = draw_plants(sc, rt.plant, 1, runs)
    kernel, calls, actuations = system._azimuth_qp_period, [], []

    def recorded(*args):
        calls.append([np.array(a) if isinstance(a, np.ndarray) else a for a in args[:24]])
        return kernel(*args)

    step = system.ThrusterActuation._step_azimuths

    def kept(self, *args):
        actuations.append(self)
        return step(self, *args)

    system._azimuth_qp_period = recorded
    system.ThrusterActuation._step_azimuths = kept
    loop.FusedPeriods.of = classmethod(lambda cls, *a: None)  # the Python path: one kernel call per period
    st = SimulationSettings(duration, rt.settings.controller_period, rt.settings.substeps)
    simulate(plant, rt.controllers["pid"], rt.reference, st, initial_eta=rt.initial_eta, initial_nu=rt.initial_nu,
             nominal=rt.nominal, save=None, on_divergence="mask", rngs=stream_rngs(1, ENVIRONMENT, runs),
             sensor=rt.sensor, observer=rt.observer, sensor_rngs=stream_rngs(1, SENSOR, runs))
    system._azimuth_qp_period = kernel
    fixed = calls[0]
    m, k = fixed[3].shape[1], fixed[14].shape[1]

    def replay() -> float:
        angle, thrust, active, f_state = fixed[12], fixed[13], fixed[14], fixed[15]
        spent = 0.0
        for c in calls:
            out = (np.empty((n, m)), np.empty((n, m)), np.empty((n, 3)), np.empty(n, bool), np.empty((n, m)),
                   np.empty((n, 3)), np.empty((n, k), np.int8))
            t = time.process_time()
            kernel(*fixed[:11], c[11], angle, thrust, active, f_state, *fixed[16:24], *out)
            spent += time.process_time() - t
            thrust, angle, active, f_state = out[0], out[1], out[6], out[4]
        return spent / (len(calls) * n) * 1e6

    replay()  # loaded from numba's cache
    times = [replay() for _ in range(repeats)]
    qa = actuations[0].allocator
    iters = np.concatenate([qa._solve(AllocationState(c[12], c[13], c[14]), c[11], c[20])[3] for c in calls[::10]])
    print(f"azimuth allocation kernel: {np.median(times):.3f} us/vessel-period CPU (median of {repeats}; "
          f"{min(times):.3f} to {max(times):.3f}; batch {n}, {len(calls)} periods)")
    counts = np.bincount(iters, minlength=qa.iterations + 1)[1:]
    print("sequential-QP iterations per vessel-period: "
          + ", ".join(f"{i + 1}: {c / iters.size:.1%}" for i, c in enumerate(counts)) + f" (cap {qa.iterations})")


if __name__ == "__main__":
    main(*(int(a) if i != 1 else float(a) for i, a in enumerate(sys.argv[1:])))
