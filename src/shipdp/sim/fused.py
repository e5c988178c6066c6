"""Many periods of the common loop in one compiled call: the fast path of :func:`~shipdp.sim.simulate`.

At a batch of one the loop's cost is its Python, not its arithmetic: some ten
compiled calls, their argument checks and the states built around them, every
period; at a batch of a hundred (a Level 3 round) it is still two thirds of
the time. For the case it covers, PID (:class:`~shipdp.controllers.pid.PID`,
with or without its reference and wind feed-forwards) on thrusters under QP allocation
(fixed directions or azimuths, no power groups), behind a position sensor
(with or without a delay; no dropout or fault), the passive observer and a
wind sensor or none, :class:`FusedPeriods` runs up to a block of periods
(until a noise buffer, the reference block or the run ends) in one compiled
call. The call strings together the very kernels the Python path calls one
by one (``_feedforward_kernel``, ``_pid_step``, ``_within``, ``_fixed_qp_period`` or
``_azimuth_qp_period``, ``_rk4_sea``/``_rk4_plain``, ``_sea_advance``,
``_sea_sample``, ``_observer_rk4``, ``_wind_reading``), with the sensor's fix
and delay logic of :class:`~shipdp.estimation.sensors.PositionSensor`, so
both give the same bytes (a test checks); the Python path stays the
reference and handles every other case. After the call the block's
per-period outputs feed the metrics, the recorder (every sample
:class:`~shipdp.sim.recorder.SaveAt` asks for, the same signals) and the
period hooks, each of which must have a block form ``apply_many``
(:class:`~shipdp.sim.transition.PeriodHook`; a hook without one keeps the
run on the Python path). A block stops before a period whose state or
command is out of bounds, so the loop's divergence handling sees that
period itself.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from .. import _accel
from ..controllers.base import Measurement
from ..environment.waves import WaveState
from ..environment.wind import GustState
from .disturbance import EnvSample, EnvState
from .sensing import SenseState
from .transition import Transition, TransitionState

__all__ = ["ActuationBlock", "FusedPeriods"]


def _capable(tr: Transition, controller: Any) -> bool:
    from ..actuation.system import ThrusterActuation
    from ..controllers.pid import PID
    from ..estimation.observers import PassiveObserver
    from ..estimation.sensors import PositionSensor
    from ..estimation.wind_sensor import WindSensor

    act = tr.actuation
    sp = getattr(tr.sensor, "params", None)
    return (_accel.enabled() and all(callable(getattr(h, "apply_many", None)) for h in tr.hooks)
            and type(controller) is PID
            and type(act) is ThrusterActuation and act._fused and act.system.power is None
            and type(tr.sensor) is PositionSensor and tr.sensor.fault is None and sp is not None
            and not sp.dropouts and type(tr.observer) is PassiveObserver
            and (tr.wind_sensor is None or type(tr.wind_sensor) is WindSensor))


#: the compiled feed-forward's arguments when there is none (PIDState.kernel_ff's layout, switches off)
_NO_FF = (np.zeros((0, 3, 3)), np.zeros((0, 3, 3)), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3, 3, 3)),
          np.zeros((0, 3)), np.zeros((0, 3)), False, False, False)


class ActuationBlock(NamedTuple):
    """The actuation's outputs of periods ``k .. k + K - 1`` run compiled, each row one period: ``thrust_cmd``
    (K, N, m) the allocated thrust commands (N), ``attainable`` (K, N) bool, ``thrust`` (K, N, m) the
    thrusts at the period's end (N): row ``i`` is what a period hook reads at the start of period
    ``k + i + 1`` (``state.actuation.last`` and ``state.actuation.thrust``)."""

    thrust_cmd: np.ndarray
    attainable: np.ndarray
    thrust: np.ndarray


if _accel.HAVE_NUMBA:
    import numba

    from .._accel import _pid_step, _rk4_plain, _rk4_sea, _sea_advance, _sea_sample, _within
    from ..actuation.system import _azimuth_qp_period, _fixed_qp_period
    from ..controllers.pid import _feedforward_kernel
    from ..estimation.observers import _observer_rk4
    from ..estimation.wind_sensor import _wind_reading

    @numba.njit(cache=True, error_model="numpy")
    def _delayed(hist_t, hist_p, count, t, pose, delay):  # pragma: no cover
        # PositionSensor._delayed on a buffer: (t, pose) joins the poses kept (the first ``count`` rows,
        # oldest first); returns the pose of t - delay, the buffers (grown when full) and the rows kept
        n = pose.shape[0]
        if count == hist_t.shape[0]:
            t2, p2 = np.empty(2 * count + 4), np.empty((2 * count + 4, n, 3))
            t2[:count], p2[:count] = hist_t[:count], hist_p[:count]
            hist_t, hist_p = t2, p2
        hist_t[count] = t
        hist_p[count] = pose
        count += 1
        target = t - delay
        j = 0  # drop the poses older than the one just before the target
        while j + 1 < count and hist_t[j + 1] <= target:
            j += 1
        if j > 0:
            for i in range(count - j):
                hist_t[i] = hist_t[i + j]
                hist_p[i] = hist_p[i + j]
            count -= j
        out = hist_p[0].copy()
        if not (target <= hist_t[0] or count == 1):
            w = (target - hist_t[0]) / (hist_t[1] - hist_t[0])
            for r in range(n):
                for a in range(3):
                    lo, hi = hist_p[0, r, a], hist_p[1, r, a]
                    out[r, a] = lo + w * (hi - lo)
                lo, hi = hist_p[0, r, 2], hist_p[1, r, 2]
                out[r, 2] = lo + w * ((hi - lo + np.pi) % (2.0 * np.pi) - np.pi)
        return out, hist_t, hist_p, count

    # _run compiles in the kernels of six modules; numba's cache checks this file only, so
    # shipdp._accel.clear_stale_kernels drops the cache when any source changes. A cold compile takes some
    # 15 s, once per installation and change.
    @numba.njit(cache=True, error_model="numpy")
    def _run(k0, k1, dt, bounds, r_eta, r_dot, r_ddot, j0, integral, gk, ff, ffk, ffm, fixed, ap, fp, angle,
             thrust_a, active, f_state, vp, ep, x, bias, h, substeps, sea0, wind, plain, ev, b, xi, gust, gmn, wvn,
             gun, mean, wrows, waves_on, gusts_on, gm_on, speed, sensor_std, rate, next_fix, held, valid_all, sn,
             delay, hist_t, hist_p, hcount, op, xo, eo, no, bo, t_obs, y_prev, wf, wsense, wstate, wpar, wdir, wn,
             w_speed, w_dir, meas_eta, meas_nu, every, keep, out_x, out_m, out_tau, out_cmd, out_thr, out_att,
             out_end, sv_x, sv_tau, sv_cmd, sv_thr, sv_ang, sv_end, sv_att, sv_y, sv_eta, sv_nu):  # pragma: no cover
        # the periods k0 .. k1 - 1 (see the module docstring); returns the first period not done and the state
        (px, py, fmin, fmax, weight, az, rate_t, forbidden, turn_weight, q, scale, dzp, dzm, decay, frac, tol,
         iterations, maxit) = ap
        fa, fh, fs, flo, fhi, ft, fmaxit = fp
        ga, gq, phi, chol, ka, kq = ev
        n, m = fmax.shape
        k, ig, iw, iu, isn, iwn, si = k0, 0, 0, 0, 0, 0, 0
        tau = np.zeros((n, 3))
        force, att = np.zeros((n, 3)), np.zeros(n, np.bool_)
        eta_w = np.zeros((n, 3))
        last_fix = False
        y, valid = y_prev, np.ones(n, np.bool_)
        re, rd, rdd = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
        e1, e2, e3 = np.zeros((0, 0)), np.zeros((0, 0)), np.zeros((0, 3, 2))
        pose = np.empty((n, 3))
        while k < k1:
            t = k * dt
            t1 = (k + 1) * dt
            eps = 1e-9 * max(1.0, abs(t1))
            fix = not (t1 + eps < next_fix and valid_all)
            # a buffer of normals would run out in this period: stop before it (the caller draws more)
            if (gm_on and ig >= gmn.shape[0]) or (waves_on and iw >= wvn.shape[0]) \
                    or (gusts_on and iu >= gun.shape[0]) or (fix and isn >= sn.shape[0]) \
                    or (wsense and iwn >= wn.shape[0]):
                break
            j = j0 + k - k0
            for r in range(n):  # the reference rows: one shared by all vessels, or one each
                rr = 0 if r_eta.shape[1] == 1 else r
                for a in range(3):
                    re[r, a], rd[r, a], rdd[r, a] = r_eta[j, rr, a], r_dot[j, rr, a], r_ddot[j, rr, a]
            # PID.step: the feed-forwards (reference, measured wind) where it has them, then the law
            ffv = _feedforward_kernel(meas_eta, rd, rdd, w_speed, w_dir, *ffm) if ffk else ff
            cmd, integral_new = _pid_step(meas_eta, meas_nu, re, rd, ffv, integral, gk, dt)
            if not _within(x, bounds, cmd, (cmd,)):
                break  # the loop's divergence check takes this period
            thr, force = np.empty((n, m)), np.empty((n, 3))  # the Python path's outputs
            att, end, tau = np.empty(n, np.bool_), np.empty((n, m)), np.empty((n, 3))
            act = np.empty_like(active)
            if fixed:  # ThrusterActuation._step_fused: the directions stay
                ang = angle
                _fixed_qp_period(fa, fh, fs, flo, fhi, ft, scale, q, cmd, active, thrust_a, f_state, dzp, dzm,
                                 fmin, fmax, decay, frac, tol, fmaxit, thr, force, att, end, tau, act)
            else:
                ang = np.empty((n, m))
                _azimuth_qp_period(px, py, fmin, fmax, weight, az, rate_t, forbidden, turn_weight, q, scale, cmd,
                                   angle, thrust_a, active, f_state, dzp, dzm, decay, frac, dt, tol, iterations,
                                   maxit, thr, ang, force, att, end, tau, act)
            i = k - k0
            out_x[i] = x[:, :3]
            out_m[i] = meas_eta
            out_tau[i] = tau
            out_cmd[i] = cmd
            if keep:  # what the period hooks read
                out_thr[i] = thr
                out_att[i] = att
                out_end[i] = end
            if every > 0 and k % every == 0:  # the recorder's sample: the state at t, what the period gave
                sv_x[si] = x
                sv_tau[si] = tau
                sv_cmd[si] = cmd
                sv_thr[si] = thr
                sv_ang[si] = ang
                sv_end[si] = end
                sv_att[si] = att
                sv_y[si] = y
                sv_eta[si] = meas_eta
                sv_nu[si] = meas_nu
                si += 1
            integral, angle, thrust_a, active, f_state = integral_new, ang, thr, act, end
            # the plant, the sea's processes moved on and sampled at the new state
            if plain:
                x = _rk4_plain(vp, ep, x, tau, bias, t, h, substeps)
            else:
                sea = sea0.copy()
                if wind:
                    sea[:, 2] = speed
                x = _rk4_sea(vp, ep, x, tau, bias, t, h, substeps, wind, sea)
            bo_, xo_, go_ = _sea_advance(b if gm_on else e1, ga, gq, gmn[ig] if gm_on else e1,
                                         xi if waves_on else e3, phi, chol, wvn[iw] if waves_on else e2,
                                         gust if gusts_on else e2, ka, kq, gun[iu] if gusts_on else e2)
            if gm_on:
                b, ig = bo_, ig + 1
            if waves_on:
                xi, iw = xo_, iw + 1
            if gusts_on:
                gust, iu = go_, iu + 1
            bias, eta_w, speed = _sea_sample(b, x, xi if waves_on else e3, wrows if waves_on else e2,
                                             gust if gusts_on else e2, mean, waves_on, gusts_on)
            # the sensor (PositionSensor.step without dropout or fault), then the observer
            for r in range(n):
                for a in range(3):
                    pose[r, a] = x[r, a] + (eta_w[r, a] if waves_on else 0.0)
            if delay > 0:
                seen, hist_t, hist_p, hcount = _delayed(hist_t, hist_p, hcount, t1, pose, delay)
            else:
                seen = pose
            last_fix = fix
            if fix:
                z = sn[isn]
                isn += 1
                y = np.empty((n, 3))
                for r in range(n):
                    for a in range(3):
                        y[r, a] = seen[r, a] + z[r, a] * sensor_std[r, a]
                    y[r, 2] = (y[r, 2] + np.pi) % (2.0 * np.pi) - np.pi
                while next_fix <= t1 + eps:
                    next_fix += 1.0 / rate
                held = y
                valid_all = True
            else:
                y = held
            ho = t1 - t_obs
            if ho > 0:
                xo, eo, no, bo = _observer_rk4(op, xo, eo, no, bo, y, valid, tau, ho, wf)
            t_obs = t1
            meas_eta, meas_nu = eo.copy(), no.copy()
            if wsense:  # the wind sensor (Sensing.measure), its filter running from the first reading on
                wstate, w_speed, w_dir = _wind_reading(speed if speed.shape[0] == n else np.zeros(n), wdir,
                                                       wn[iwn], wstate, wpar[3] > 0.5, wpar[1], wpar[2], wpar[0])
                iwn += 1
            k += 1
        return (k, integral, angle, thrust_a, active, f_state, x, bias, b, xi, gust, eta_w, speed, ig, iw, iu, isn,
                next_fix, held, y, xo, eo, no, bo, t_obs, meas_eta, meas_nu, tau, force, att, last_fix, hist_t,
                hist_p, hcount, wstate, w_speed, w_dir, iwn, si)


class FusedPeriods:
    """The compiled multi-period path of :func:`~shipdp.sim.simulate` for one run (module docstring).

    :meth:`of` gives one when the run is of the case it covers, else None. :meth:`run` advances the loop's
    state from period ``k`` through as many whole periods as it can (the command, actuation, plant, sea,
    sensor, observer and wind sensor of each; the metrics, the recorder and the period hooks fed in blocks)
    and returns the first period it did not do.
    """

    @classmethod
    def of(cls, tr: Transition, controller: Any) -> FusedPeriods | None:
        return cls(tr) if _capable(tr, controller) else None

    def __init__(self, tr: Transition):
        from ..actuation.thrusters import lag_factors

        act: Any = tr.actuation  # a ThrusterActuation (checked by _capable)
        env = tr.plant.environment
        self.tr, self._act = tr, act
        if act._lag is None or act._lag[0] != tr.dt:  # as ThrusterActuation.step sets it
            act._lag = (tr.dt, lag_factors(act.params, tr.dt))
        self.stepper = st = tr.stepper
        assert st._packed is not None  # compiled: the parameters are packed
        self._plant = st._packed
        self._wind, self._plain = bool(st._wind), not (st._wind or st._current)
        self._sea0 = _accel.pack_sea(env, np.zeros(tr.n) if st._wind else None, tr.n)
        em = tr.environment
        if em._dt != tr.dt:
            em._transitions(tr.dt)
        e2 = np.zeros((0, 0))
        e3 = np.zeros((0, 3, 2))
        ev = (*(em._gm_step if em._gm else (e2, e2)), *((em._phi, em._chol) if em._has_waves else (e3, e3)),
              *(em._gust_step if em._has_gusts else (e2, e2)))
        # every array C-contiguous float, so that one compiled version serves every sea
        self._ev = tuple(np.ascontiguousarray(a, dtype=float) for a in ev)
        p = tr.sensor.params
        n = tr.n
        self._std = np.ascontiguousarray(np.stack([p.position_noise_std * np.ones(n), p.position_noise_std * np.ones(n),
                                                   p.heading_noise_std * np.ones(n)], axis=-1), dtype=float)
        self._rate, self._delay = float(p.rate), float(p.delay)
        mean = tr.environment._mean_speed  # a writable copy: a read-only array would take a compiled version of its own
        self._mean = np.array(mean, dtype=float) if mean is not None else np.zeros(0)
        ws = tr.wind_sensor
        if ws is not None:  # WindSensor.step's constants
            wp = ws.params
            filtered = wp.time_constant > 0
            self._wpar = np.array([math.exp(-tr.dt / wp.time_constant) if filtered else 0.0,
                                   wp.speed_noise_std, wp.direction_noise_std, float(filtered)])
            self._wdir = np.ascontiguousarray(tr.sensing._wind_direction, dtype=float)
        self._fixed = act.allocator._fixed is not None
        self._ap, self._fp = self._packed_actuation()

    def _packed_actuation(self) -> tuple[tuple, tuple]:
        """The allocation's parameters as the kernel takes them, for thrusters with azimuths or with fixed
        directions (the other's slot filled with empty arrays of its types)."""
        from ..actuation.allocation import ATTAIN_TOL

        act, n = self._act, self.tr.n
        qa, m = act.allocator, act.params.count
        decay, frac = act._lag[1]
        c = np.ascontiguousarray
        if qa._fixed is not None:  # ThrusterActuation._step_fused's arguments
            p = act.params
            s, lo, hi, a, h, t_full = (c(v, dtype=float) for v in qa._fixed)
            z = np.zeros((n, m))
            ap = (z, z, c(p.min_thrust, dtype=float), c(p.max_thrust, dtype=float), z, np.zeros(0, np.int64), z,
                  np.zeros((m, 0, 2)), float(qa.turn_weight), qa.slack_weight, c(qa.scale, dtype=float),
                  c(p.deadzone_plus, dtype=float), c(p.deadzone_minus, dtype=float), decay, frac, ATTAIN_TOL,
                  qa.iterations, 4 * m + 20)
            return ap, (a, h, s, lo, hi, t_full, 4 * m + 20)
        if act._packed is None:  # the layout as the kernel takes it: the Python path's packing
            act._step_azimuths(act.init(n), np.zeros((n, 3)), self.tr.dt)
        px, py, fmin, fmax, weight, az, rate, forbidden, scale, dzp, dzm = act._packed
        e2, e3 = np.zeros((0, 0)), np.zeros((0, 3, 0))
        return ((px, py, fmin, fmax, weight, az, rate, forbidden, qa.turn_weight, qa.slack_weight, scale, dzp, dzm,
                 decay, frac, ATTAIN_TOL, qa.iterations, 4 * (m + az.size) + 20),
                (e3, np.zeros((0, 0, 0)), e2, e2, e2, e3, 0))

    def run(self, k: int, kmax: int, state: TransitionState, cstate: Any, refs: Any, acc: Any, sk: Any,
            rec: Any) -> tuple[int, TransitionState, Any]:
        """Whole periods from ``k`` (at most to ``kmax - 1``); the first period not done, the state there and the
        controller's state. The metrics ``acc`` and ``sk`` and the recorder ``rec`` take the periods done."""
        from ..actuation.allocation import Allocation, AllocationState
        from ..actuation.system import ThrusterState
        from ..estimation.observers import PassiveObserverState
        from ..estimation.sensors import Reading, SensorState
        from ..estimation.wind_sensor import WindReading
        from .divergence import _LIMITS

        tr = self.tr
        n = tr.n
        sense, env = state.sensing, state.environment
        ostate, sstate = sense.observer, sense.sensor
        p = cstate.kernel_gains
        wsense = tr.wind_sensor is not None
        if k >= kmax or ostate is None or sstate is None or state.actuation.stopped is not None or p is None \
                or not (cstate.kp.base is p and cstate.kd.base is p and cstate.ki.base is p and cstate.tt.base is p
                        and cstate.limit.base is p) or not sstate.valid.all() or ostate.setup.packed is None \
                or (wsense and sense.wind is None) \
                or ((cstate.nominal is not None or cstate.windage is not None) and cstate.kernel_ff is None):
            return k, state, cstate
        start, ref = refs.wide(k)
        _, raw = refs.block(k)  # the same block, one row per vessel or one for all
        k1 = min(kmax, start + ref.eta.shape[0])
        gm_z, wv_z, gu_z = env.noise
        e2 = np.zeros((0, 0))
        streams = (gm_z, wv_z, gu_z, sense.noise, sense.wind_noise)
        bufs = [z.pending() if z is not None else np.zeros((0, 0, 0)) for z in streams]
        m = self._act.params.count
        kb = k1 - k
        out = [np.empty((kb, n, 3)) for _ in range(4)]
        hooked = bool(tr.hooks)
        kh = kb if hooked else 0
        hook_out = (np.empty((kh, n, m)), np.empty((kh, n), np.bool_), np.empty((kh, n, m)))
        every = rec.every or 0
        ks = np.arange(-(-k // every) * every, k1, every) if every else np.arange(0)
        ns = ks.shape[0]
        saves = (np.empty((ns, n, 6)), np.empty((ns, n, 3)), np.empty((ns, n, 3)), np.empty((ns, n, m)),
                 np.empty((ns, n, m)), np.empty((ns, n, m)), np.empty((ns, n), np.bool_), np.empty((ns, n, 3)),
                 np.empty((ns, n, 3)), np.empty((ns, n, 3)))
        if self._delay > 0:  # the poses the sensor has seen, in a buffer with room for a delay's worth more
            seen = len(sstate.history_t)
            hist_t = np.empty(seen + int(self._delay / tr.dt) + 4)
            hist_p = np.empty((hist_t.shape[0], n, 3))
            hist_t[:seen] = sstate.history_t
            for i, pose in enumerate(sstate.history_pose):
                hist_p[i] = pose
        else:
            seen, hist_t, hist_p = 0, np.zeros(0), np.zeros((0, n, 3))
        a = state.actuation
        ap, fp = self._ap, self._fp
        wrows = tr.environment._wave_rows
        mean = tr.environment._mean_speed
        sample = state.sample
        speed = sample.wind_speed if sample.wind_speed is not None else np.zeros(0)
        act0 = a.allocator.active if a.allocator.active is not None else np.zeros((n, m + ap[5].size), np.int8)
        ffm = cstate.kernel_ff if cstate.kernel_ff is not None else _NO_FF
        wread = state.measurement.wind
        res = _run(*_accel.kernel_args((  # inputs only: the output buffers below are fresh, contiguous arrays
                   k, k1, tr.dt, _LIMITS, raw.eta, raw.eta_dot, raw.eta_ddot, k - start, cstate.integral,
                   cstate.kernel_gains, np.zeros((1, 3)), cstate.kernel_ff is not None, ffm, self._fixed, ap, fp,
                   a.allocator.angle, a.allocator.thrust, act0,
                   a.thrust, *self._plant, state.x, sample.bias, self.stepper.h, self.stepper.substeps, self._sea0,
                   self._wind, self._plain, self._ev, env.b,
                   env.waves.xi if env.waves is not None else np.zeros((0, 3, 2)),
                   env.gusts.components if env.gusts is not None else e2, *bufs[:3],
                   self._mean, wrows if wrows is not None else e2,
                   env.waves is not None, env.gusts is not None, gm_z is not None, speed, self._std, self._rate,
                   sstate.next_fix, sstate.eta, bool(sstate.valid.all()), bufs[3], self._delay, hist_t, hist_p, seen,
                   ostate.setup.packed, ostate.xi, ostate.eta, ostate.nu, ostate.b, ostate.t, sense.reading.eta,
                   tr.observer.wave_filtering, wsense, sense.wind if wsense else e2,
                   self._wpar if wsense else np.zeros(4), self._wdir if wsense else np.zeros(0),
                   bufs[4] if wsense else np.zeros((0, 0, 2)), wread.speed if wsense else np.zeros(n),
                   wread.direction if wsense else np.zeros(n), state.measurement.eta, state.measurement.nu, every,
                   hooked, *out, *hook_out, *saves)))
        (k_end, integral, angle, thrust_a, active, f_state, x, bias, b, xi, gust, eta_w, speed, ig, iw, iu, isn,
         next_fix, held, y, xo, eo, no, bo, t_obs, meas_eta, meas_nu, tau, force, att, last_fix, hist_t, hist_p,
         hcount, wstate, w_speed, w_dir, iwn, si) = res
        done = k_end - k
        if done == 0:
            return k, state, cstate
        for z, used in zip(streams, (ig, iw, iu, isn, iwn)):
            if z is not None:
                z.skip(used)
        ox, om, otau, ocmd = (o[:done] for o in out)
        ref_eta = ref.eta[k - start:k_end - start]
        acc.track_many(ox, ref_eta)
        acc.force_many(otau, ocmd)
        if sk is not None:
            sk.track_many(ox, om, ref.setpoint[k - start:k_end - start])
        if si:  # the loop's record of each saved sample, in its order of names
            sx, stau, scmd, sthr, sang, send, satt, sy, seta, snu = (v[:si] for v in saves)
            j = ks[:si] - start
            rec.record_many(ks[:si], {"eta": sx[..., :3], "nu": sx[..., 3:], "eta_ref": ref.eta[j],
                                      "eta_ref_dot": ref.eta_dot[j], "tau": stau, "tau_cmd": scmd,
                                      "thrust_cmd": sthr, "thrust": send, "thruster_angle": sang,
                                      "attainable": satt.astype(float), "measured_eta": sy,
                                      "measured_valid": np.ones((si, n)), "estimated_eta": seta, "estimated_nu": snu})
        hooks = state.hooks
        if hooked:
            block = ActuationBlock(*(v[:done] for v in hook_out))
            hooks = tuple(getattr(hk, "apply_many")(hs, tr, state, block)  # noqa: B009 (checked by _capable)
                          for hk, hs in zip(tr.hooks, state.hooks))
        t1 = k_end * tr.dt
        valid = np.ones(n, dtype=bool)
        reading = Reading(t1, y, valid, np.full(n, bool(last_fix)))
        meas = Measurement(t1, meas_eta, meas_nu, WindReading(w_speed, w_dir) if wsense else None)
        history = (tuple(float(v) for v in hist_t[:hcount]), tuple(hist_p[i].copy() for i in range(hcount))) \
            if self._delay > 0 else ((), ())
        sense2 = SenseState(SensorState(held, valid.copy(), next_fix, *history, None),
                            PassiveObserverState(xo, eo, no, bo, t_obs, ostate.setup), reading, tau, sense.noise,
                            wstate if wsense else None, sense.wind_noise)
        env2 = EnvState(b, WaveState(xi) if env.waves is not None else None,
                        GustState(gust) if env.gusts is not None else None, env.k + done, env.noise)
        sample2 = EnvSample(bias, eta_w if env.waves is not None else 0.0, speed if mean is not None else None)
        astate = ThrusterState(AllocationState(angle, thrust_a, active), f_state,
                               Allocation(thrust_a, angle, force, att))
        new = TransitionState(k_end, x, astate, sample2, meas, tr.sensing.signals(sense2, meas), env2, sense2, hooks)
        return k_end, new, cstate._replace(integral=integral)
