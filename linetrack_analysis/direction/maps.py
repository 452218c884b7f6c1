r"""Maps over initial poses: every directed-line controller from every ``(y0, theta0)``, in batch.

Two compiled kernels run one lane per initial pose and controller, in
parallel threads (``numba.prange``), with the laws of :mod:`.laws`:

:func:`run_continuous`
    the continuous loop (Eq. 10 with the law), classical RK4 at a fixed step.
    The laws are bounded by the actuator limit and the filter is only
    piecewise smooth, so an adaptive step buys little; the step is checked
    against a tight DOP853 reference by :func:`validate` (scipy), as every
    fast path of the toolkit is. The largest and smallest ``y`` are refined
    between steps on the cubic Hermite interpolant of each step.
:func:`run_sampled`
    the camera's loop: a frame every ``1/frame_rate``, two image points
    measured with Gaussian pixel noise (a counter-based generator keyed by
    seed, lane, frame and coordinate, so the result does not depend on the
    threads), the feature ``(rho, phi)`` and so ``(y, theta)`` recovered from
    them, the input applied ``latency_frames`` later and held (the unicycle's
    exact arc over a frame). Extremes of ``y`` are exact on the arcs. It
    counts the sign changes of ``omega`` near the reversed heading
    (``|theta| > 3 pi / 4``): chattering.

Each lane records the window peaks of its tail (the amplitude
``max(|y| / band_y, |theta| / band_theta)``), classified by
:func:`..numeric.outcome.classify_peaks_batch`; lanes whose fate is not
settled are run again over a record twice as long, up to
``outcome.max_look`` horizons; so are bounded runs still outside the band (a
run may be mid-manoeuvre when its first record ends) and runs that settle only
inside the tail of their record, up to ``direction.bounded_max_look`` horizons
(:func:`run_map`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache, partial

import numba
import numpy as np

from ..defaults import get_default
from ..numeric import maps as engine
from ..numeric.counter_noise import normal
from ..numeric.outcome import Outcome, classify_peaks_batch, unsettled_batch
from ..numeric.rodas import JIT_OPTIONS
from ..numeric.status import MAP_CODES, Status
from . import laws

__all__ = [
    "MapResult",
    "run_continuous",
    "run_map",
    "run_sampled",
    "trajectory",
    "validate",
]

WINDOWS = 4
#: a lane's status codes (:data:`..numeric.status.MAP_CODES`): the law undefined, a non-finite step
OK, UNDEFINED, NON_FINITE = (
    MAP_CODES.index(s) for s in (Status.OK, Status.LEFT_DOMAIN, Status.NON_FINITE)
)


def _kernels():
    """The two map kernels for the registered laws (compiled once per registry state)."""
    return _kernels_for(laws.kernel())


@cache
def _kernels_for(omega_of):
    points = laws.compiled()["points"]

    @numba.njit(**JIT_OPTIONS)
    def amplitude(yv, th, band_y, band_th):
        thw = math.atan2(math.sin(th), math.cos(th))
        return max(abs(yv) / band_y, abs(thw) / band_th)

    @numba.njit(**JIT_OPTIONS)
    def hermite_extremes(ya, yb, ma, mb, lo, hi):
        """Extremes of the cubic Hermite interpolant on [0, 1] (m = step * slope)."""
        qa = 6.0 * ya + 3.0 * ma - 6.0 * yb + 3.0 * mb
        qb = -6.0 * ya - 4.0 * ma + 6.0 * yb - 2.0 * mb
        qc = ma
        roots = np.empty(2)
        nr = 0
        if abs(qa) < 1e-300:
            if abs(qb) > 1e-300:
                roots[0] = -qc / qb
                nr = 1
        else:
            disc = qb * qb - 4.0 * qa * qc
            if disc >= 0.0:
                sq = math.sqrt(disc)
                roots[0] = (-qb - sq) / (2.0 * qa)
                roots[1] = (-qb + sq) / (2.0 * qa)
                nr = 2
        for i in range(nr):
            tau = roots[i]
            if 0.0 < tau < 1.0:
                t2 = tau * tau
                t3 = t2 * tau
                yv = (
                    (2 * t3 - 3 * t2 + 1) * ya
                    + (t3 - 2 * t2 + tau) * ma
                    + (-2 * t3 + 3 * t2) * yb
                    + (t3 - t2) * mb
                )
                lo = min(lo, yv)
                hi = max(hi, yv)
        return lo, hi

    @numba.njit(**JIT_OPTIONS)
    def record(peaks, k, t, yv, th, band_y, band_th, last_out, tail0, wlen):
        """After a step to time t: the last time outside the band, and the tail's window peaks."""
        a = amplitude(yv, th, band_y, band_th)
        if a > 1.0:
            last_out = t
        if t > tail0:
            j = min(peaks.shape[1] - 1, int((t - tail0) / wlen))
            peaks[k, j] = max(peaks[k, j], a)
        return last_out

    @numba.njit(**JIT_OPTIONS)
    def store(out_f, out_i, k, yv, th, last_out, w_peak, lo, hi, status, flips, big):
        out_f[k, 0] = yv
        out_f[k, 1] = th
        out_f[k, 2] = last_out
        out_f[k, 3] = w_peak
        out_f[k, 4] = lo
        out_f[k, 5] = hi
        out_i[k, 0] = status
        out_i[k, 1] = flips
        out_i[k, 2] = big

    @numba.njit(parallel=True, **JIT_OPTIONS)
    def continuous(ctrl, y0, th0, p, horizon, dt, band_y, band_th, out_f, out_i, peaks):
        n = y0.shape[0]
        s = p[0]
        nsteps = int(horizon / dt + 0.5)
        tail0 = horizon * 0.5
        wlen = tail0 / peaks.shape[1]
        for k in numba.prange(n):
            yv = y0[k]
            th = th0[k]
            c = ctrl[k]
            status = 0
            mem = 0
            last_out = -1.0 if amplitude(yv, th, band_y, band_th) <= 1.0 else 0.0
            w_peak = 0.0
            lo = yv
            hi = yv
            for j in range(peaks.shape[1]):
                peaks[k, j] = 0.0
            for i in range(nsteps):
                w1, ok1, mem_new = omega_of(c, yv, th, p, mem)
                d1 = s * math.sin(th)
                w2, ok2, _ = omega_of(c, yv + 0.5 * dt * d1, th + 0.5 * dt * w1, p, mem_new)
                d2 = s * math.sin(th + 0.5 * dt * w1)
                w3, ok3, _ = omega_of(c, yv + 0.5 * dt * d2, th + 0.5 * dt * w2, p, mem_new)
                d3 = s * math.sin(th + 0.5 * dt * w2)
                w4, ok4, _ = omega_of(c, yv + dt * d3, th + dt * w3, p, mem_new)
                mem = mem_new
                d4 = s * math.sin(th + dt * w3)
                if not (ok1 and ok2 and ok3 and ok4):
                    status = UNDEFINED
                    break
                y_new = yv + dt / 6.0 * (d1 + 2 * d2 + 2 * d3 + d4)
                th_new = th + dt / 6.0 * (w1 + 2 * w2 + 2 * w3 + w4)
                if not (math.isfinite(y_new) and math.isfinite(th_new)):
                    status = NON_FINITE
                    break
                w_peak = max(w_peak, abs(w1), abs(w2), abs(w3), abs(w4))
                ma = dt * d1
                mb = dt * s * math.sin(th_new)
                lo, hi = hermite_extremes(yv, y_new, ma, mb, min(lo, y_new), max(hi, y_new))
                yv = y_new
                th = th_new
                t = (i + 1) * dt
                last_out = record(peaks, k, t, yv, th, band_y, band_th, last_out, tail0, wlen)
            store(out_f, out_i, k, yv, th, last_out, w_peak, lo, hi, status, 0, 0)

    @numba.njit(parallel=True, **JIT_OPTIONS)
    def sampled(
        ctrl, y0, th0, lane_id, p, horizon, period, latency, noise, spacing, seed,
        band_y, band_th, out_f, out_i, peaks,
    ):  # fmt: skip
        n = y0.shape[0]
        s = p[0]
        f = p[4]
        hh = p[5]
        nframes = int(horizon / period + 0.5)
        tail0 = horizon * 0.5
        wlen = tail0 / peaks.shape[1]
        for k in numba.prange(n):
            yv = y0[k]
            th = th0[k]
            c = ctrl[k]
            status = 0
            last_out = -1.0 if amplitude(yv, th, band_y, band_th) <= 1.0 else 0.0
            w_peak = 0.0
            lo = yv
            hi = yv
            flips = 0
            big = 0
            prev = 0.0
            buf = np.zeros(latency + 1)
            th_est = 0.0
            mem = 0
            for j in range(peaks.shape[1]):
                peaks[k, j] = 0.0
            for i in range(nframes):
                u1, v1, u2, v2 = points(spacing, yv, th, f, hh)
                if noise > 0.0:
                    u1 += noise * normal(seed, lane_id[k], i, 0)
                    v1 += noise * normal(seed, lane_id[k], i, 1)
                    u2 += noise * normal(seed, lane_id[k], i, 2)
                    v2 += noise * normal(seed, lane_id[k], i, 3)
                ph = math.atan2(v2 - v1, u2 - u1)
                rho = math.cos(ph) * v1 - math.sin(ph) * u1
                y_m = hh * rho / f
                if i == 0:
                    th_est = ph
                else:  # the heading tracked continuously (Samson's law needs it unwrapped)
                    dph = ph - th_est
                    th_est += math.atan2(math.sin(dph), math.cos(dph))
                w, ok, mem = omega_of(c, y_m, th_est, p, mem)
                if not ok:
                    status = UNDEFINED
                    break
                buf[i % (latency + 1)] = w
                w_app = buf[(i - latency) % (latency + 1)] if i >= latency else 0.0
                w_peak = max(w_peak, abs(w_app))
                thw = math.atan2(math.sin(th), math.cos(th))
                if abs(thw) > 0.75 * math.pi and w_app * prev < 0.0:
                    flips += 1
                    if min(abs(w_app), abs(prev)) >= 0.1 * p[1]:
                        big += 1
                if w_app != 0.0:
                    prev = w_app
                # the exact arc over the frame, and its extremes of y (where sin(theta) = 0)
                th_new = th + w_app * period
                if abs(w_app) > 1e-12:
                    r = s / w_app
                    y_new = yv + r * (math.cos(th) - math.cos(th_new))
                    a0 = min(th, th_new)
                    a1 = max(th, th_new)
                    m = math.ceil(a0 / math.pi)
                    while m * math.pi < a1:
                        ye = yv + r * (math.cos(th) - math.cos(m * math.pi))
                        lo = min(lo, ye)
                        hi = max(hi, ye)
                        m += 1
                else:
                    y_new = yv + s * math.sin(th) * period
                lo = min(lo, y_new)
                hi = max(hi, y_new)
                yv = y_new
                th = th_new
                t = (i + 1) * period
                last_out = record(peaks, k, t, yv, th, band_y, band_th, last_out, tail0, wlen)
            store(out_f, out_i, k, yv, th, last_out, w_peak, lo, hi, status, flips, big)

    return continuous, sampled


def _bands(p: np.ndarray) -> tuple[float, float]:
    frac = get_default("direction.settle_fraction")
    return frac * min(-p[2], p[3]), math.radians(get_default("direction.settle_heading_deg"))


def _run(mode, ctrl, starts, lane_id, p, horizon, step, sampled, carry, start):
    """One chunk of lanes on one kernel call: the engine's entry (:class:`..numeric.maps.MapKind`)."""
    continuous, sampled_kernel = _kernels()
    n = len(ctrl)
    out_f, out_i = np.zeros((n, 6)), np.zeros((n, 3), dtype=np.int64)
    peaks = np.zeros((n, WINDOWS))
    band_y, band_th = _bands(p)
    y0 = np.ascontiguousarray(starts[:, 0], dtype=float)
    th0 = np.ascontiguousarray(starts[:, 1], dtype=float)
    ctrl = np.ascontiguousarray(ctrl, dtype=np.int64)
    if mode == "continuous":
        continuous(
            ctrl, y0, th0, p, float(horizon), float(step), band_y, band_th, out_f, out_i, peaks
        )
    else:
        frame_rate, latency, noise, spacing, seed = sampled
        sampled_kernel(
            ctrl, y0, th0, np.ascontiguousarray(lane_id, dtype=np.int64), p, float(horizon),
            1.0 / float(frame_rate), int(latency), float(noise), float(spacing), int(seed),
            band_y, band_th, out_f, out_i, peaks,
        )  # fmt: skip
    return out_f, out_i, peaks


def _classify(out_i, peaks, look):
    centres = (look[:, None] * 0.5) * (1.0 + (np.arange(WINDOWS) + 0.5) / WINDOWS)
    outcome, rate = classify_peaks_batch(centres, peaks, 1.0, linear_stable=True)
    outcome = np.where(out_i[:, 0] == UNDEFINED, Outcome.LEFT_DOMAIN.value, outcome)
    outcome = np.where(out_i[:, 0] == NON_FINITE, Outcome.FAILED.value, outcome).astype(object)
    return outcome, rate


def _judge(out_f, out_i, peaks, look, horizon):
    """Each lane's outcome from its tail, and which lanes to run over a longer record."""
    outcome, rate = _classify(out_i, peaks, look)
    # a bounded run still outside the band may be mid-manoeuvre: look again, a few times
    outside = (outcome == "bounded") & (peaks[:, -1] > 1.0)
    # a run that settles only inside the tail of its record is judged on a longer one
    late = (out_i[:, 0] == OK) & (out_f[:, 2] > 0.5 * look)
    bounded_look = float(get_default("direction.bounded_max_look"))
    outside = (outside | late) & (look * 2 <= bounded_look * horizon)
    max_look = float(get_default("outcome.max_look"))
    again = unsettled_batch(outcome, rate, look) & (look * 2 <= max_look * horizon)
    return outcome, rate, again | outside


#: The directed line's maps for the one engine (:mod:`..numeric.maps`).
KIND = engine.MapKind(
    name="directed",
    path=f"{__name__}:KIND",
    table="direction",
    n_float=6,
    n_int=3,
    n_peaks=WINDOWS,
    carries=False,
    carry_shape=lambda latency: (0, 0),
    run=_run,
    judge=_judge,
)


def run_continuous(ctrl, y0, th0, p, horizon: float, dt: float):
    """Run the continuous loops (Eq. 10 with each law) from the given poses (RK4).

    Parameters
    ----------
    ctrl : numpy.ndarray
        ``(n,)`` controller indices (:data:`.laws.controller_names()`).
    y0, th0 : numpy.ndarray
        ``(n,)`` initial offsets and headings.
    p : numpy.ndarray
        The parameters (:func:`.laws.parameters`).
    horizon, dt : float
        Length of the record and the step [s].

    Returns
    -------
    tuple of numpy.ndarray
        ``(floats, ints, peaks)``: per lane final ``y``, ``theta``, the last
        time outside the band (-1: never), peak ``|omega|``, least and
        largest ``y``; status, and (0, 0) sign changes (all, large); the tail's window peaks.
    """
    starts = np.stack([np.asarray(y0, dtype=float), np.asarray(th0, dtype=float)], axis=1)
    return _run("continuous", ctrl, starts, None, p, horizon, dt, None, None, 0)


def run_sampled(ctrl, y0, th0, lane_id, p, horizon: float, settings):
    """Run the camera's loops: noisy image points, latency, inputs held over frames (Eqs. 1, 10).

    Parameters
    ----------
    ctrl : numpy.ndarray
        ``(n,)`` controller indices.
    y0, th0 : numpy.ndarray
        ``(n,)`` initial offsets and headings.
    lane_id : numpy.ndarray
        ``(n,)`` integers keying each lane's noise (the same pose gets the same noise).
    p : numpy.ndarray
        The parameters.
    horizon : float
        Length of the record [s].
    settings : tuple
        ``(frame_rate, latency_frames, noise, spacing, seed)``.

    Returns
    -------
    tuple of numpy.ndarray
        As :func:`run_continuous`; the second and third integer columns count
        the sign changes of ``omega`` near the reversed heading: all, and those
        between inputs of at least 10 % of ``omega_max`` on both sides.
    """
    starts = np.stack([np.asarray(y0, dtype=float), np.asarray(th0, dtype=float)], axis=1)
    return _run("sampled", ctrl, starts, lane_id, p, horizon, None, settings, None, 0)


@dataclass(frozen=True)
class MapResult:
    """Every lane of a map, after the longer looks.

    Attributes
    ----------
    ctrl, y0, theta0 : numpy.ndarray
        Controller index and initial pose of each lane.
    final_y, final_theta : numpy.ndarray
        The state at the end of the record.
    settling_time : numpy.ndarray
        The last time outside the band: 0 if the run never left it, the
        record's end if it never entered it.
    peak_omega, y_low, y_high : numpy.ndarray
        Peak ``|omega|`` and the extremes of ``y``.
    status : numpy.ndarray
        ``ok``, ``left_domain`` (the law undefined) or ``non_finite``
        (:data:`..numeric.status.MAP_CODES`).
    outcome : numpy.ndarray
        The outcome of each lane (:class:`..numeric.outcome.Outcome` names).
    growth_rate : numpy.ndarray
        The tail's growth rate [1/s].
    horizon : numpy.ndarray
        The record's length each lane was judged on [s].
    flips : numpy.ndarray
        Sign changes of ``omega`` near the reversed heading (sampled loop only).
    large_flips : numpy.ndarray
        Those between inputs of at least 10 % of ``omega_max`` on both sides: chattering.
    """

    ctrl: np.ndarray
    y0: np.ndarray
    theta0: np.ndarray
    final_y: np.ndarray
    final_theta: np.ndarray
    settling_time: np.ndarray
    peak_omega: np.ndarray
    y_low: np.ndarray
    y_high: np.ndarray
    status: np.ndarray
    outcome: np.ndarray
    growth_rate: np.ndarray
    horizon: np.ndarray
    flips: np.ndarray
    large_flips: np.ndarray


def run_map(
    ctrl, y0, th0, p, horizon: float, *, dt=None, sampled=None, pose_id=None, progress=None,
    client=None,
):  # fmt: skip
    """Run and classify every lane, looking longer where its fate is not settled (Eqs. 10, 14).

    Parameters
    ----------
    ctrl, y0, th0 : numpy.ndarray
        ``(n,)`` controller indices and initial poses.
    p : numpy.ndarray
        The parameters.
    horizon : float
        The first record's length [s].
    dt : float, optional
        RK4 step of the continuous loop.
    sampled : tuple, optional
        ``(frame_rate, latency_frames, noise, spacing, seed)``: run the camera's loop instead.
    pose_id : numpy.ndarray, optional
        ``(n,)`` keys of the noise: lanes with the same key see the same noise
        (the same pose under each controller); default each lane its own.
    progress : callable, optional
        Called with the number of lanes done after each chunk.
    client : distributed.Client, optional
        Run the chunks on this Dask cluster (the same numbers as in this process).

    Returns
    -------
    MapResult
        Every lane; a lane that is still settling when ``outcome.max_look``
        horizons are used keeps its last verdict.
    """
    y0 = np.asarray(y0, dtype=float)
    th0 = np.asarray(th0, dtype=float)
    lanes = engine.run_lanes(
        KIND, ctrl, np.stack([y0, th0], axis=1), p, horizon, dt=dt, sampled=sampled,
        pose_id=pose_id, progress=progress, client=client,
    )  # fmt: skip
    out_f, out_i = lanes.out_f, lanes.out_i
    last = out_f[:, 2]
    return MapResult(
        ctrl=np.asarray(ctrl, dtype=np.int64),
        y0=y0,
        theta0=th0,
        final_y=out_f[:, 0],
        final_theta=out_f[:, 1],
        settling_time=np.where(last < 0, 0.0, last),
        peak_omega=out_f[:, 3],
        y_low=out_f[:, 4],
        y_high=out_f[:, 5],
        status=np.array([str(s) for s in MAP_CODES], dtype=object)[out_i[:, 0]],
        outcome=lanes.outcome,
        growth_rate=lanes.rate,
        horizon=lanes.look,
        flips=out_i[:, 1],
        large_flips=out_i[:, 2],
    )


def _reference(c, start, row, rtol, atol, *, p, horizon):
    """One lane by DOP853 with the extremes of ``y`` located as events; its errors against ``row``."""
    from scipy.integrate import solve_ivp

    fn = laws.kernel()
    s = p[0]
    mem = [0]

    def rhs(_t, q):
        w, _ok, mem[0] = fn(c, q[0], q[1], p, mem[0])
        return [s * math.sin(q[1]), w]

    def parallel(_t, q):  # y' = s sin(theta) = 0: the extremes of y, located exactly
        return math.sin(q[1])

    sol = solve_ivp(
        rhs, (0.0, horizon), list(start), method="DOP853", rtol=rtol, atol=atol,
        events=parallel,
    )  # fmt: skip
    ev = np.asarray(sol.y_events[0]).reshape(-1, 2)
    yy = np.concatenate([[start[0], sol.y[0, -1]], ev[:, 0]])
    return {
        "max_state_error": max(abs(sol.y[0, -1] - row[0]), abs(sol.y[1, -1] - row[1])),
        "max_extreme_error": max(abs(yy.min() - row[4]), abs(yy.max() - row[5])),
    }


def validate(ctrl, y0, th0, p, horizon: float, dt: float) -> dict[str, float]:
    """The RK4 kernel against a tight DOP853 reference (scipy) on sample lanes (Eq. 10).

    Parameters
    ----------
    ctrl, y0, th0 : numpy.ndarray
        ``(n,)`` sample lanes.
    p : numpy.ndarray
        The parameters.
    horizon, dt : float
        Record and RK4 step [s].

    Returns
    -------
    dict
        ``max_state_error`` (final ``y`` [m] and ``theta`` [rad]),
        ``max_extreme_error`` (the extremes of ``y`` [m]), ``lanes``, and the
        reference's tolerances.
    """
    reference = partial(_reference, p=p, horizon=horizon)
    starts = np.stack([np.asarray(y0, dtype=float), np.asarray(th0, dtype=float)], axis=1)
    return engine.validate_lanes(
        KIND, ctrl, starts, p, horizon, dt, reference, ("max_state_error", "max_extreme_error")
    )


def trajectory(ctrl: int, y0: float, th0: float, p: np.ndarray, horizon: float, dt: float):
    """One run on the floor, for plots and warm starts: RK4 on ``(x, y, theta)`` (Eq. 10 with the law).

    Parameters
    ----------
    ctrl : int
        Controller index.
    y0, th0 : float
        Initial offset and heading (``x`` starts at 0).
    p : numpy.ndarray
        The parameters.
    horizon, dt : float
        Length and step [s].

    Returns
    -------
    dict
        ``t, x, y, theta, omega`` arrays (shorter if the law became undefined).
    """
    fn = laws.kernel()
    s = p[0]

    def f(q, mem, _first):
        w, ok, mem = fn(ctrl, q[1], q[2], p, mem)
        return np.array([s * math.cos(q[2]), s * math.sin(q[2]), w]), (w,), ok, mem

    return engine.rk4_run(
        f, (0.0, y0, th0), horizon, dt, lambda t, q, out: (t, q[0], q[1], q[2], out[0]),
        ("t", "x", "y", "theta", "omega"),
    )  # fmt: skip
