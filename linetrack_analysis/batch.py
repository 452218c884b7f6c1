r"""A batch simulator of the image closed loop, Eqs. (11) + (14): many loops at once, stiff-safe.

Every closed loop of a gain sweep is the same 2-state ODE with other
parameters. Wide gain ranges make it stiff: the fast pole :math:`-K_2/K_1`
can be :math:`10^4` times the slow one, where an explicit or fixed-step
integrator is either very slow or silently wrong. This module integrates each
loop with an adaptive, L-stable, stiffly accurate Rosenbrock method with error
control, RODAS4 (6 stages, order 4 with an embedded order-3 estimate; Hairer
and Wanner, *Solving Ordinary Differential Equations II*, Sec. IV.7, and their
``rodas.f``), compiled with numba and run over the loops in parallel threads.

The right-hand side, its Jacobian, the input :math:`\omega` (Eq. 14) and the
offset :math:`y` (Eq. 4 with Eq. 3) are sympy's derivations turned into
compiled functions by ``lambdify`` + ``numba.njit``: nothing is typed twice.

Two modes (each does only its own work):

``t_out`` given
    the trajectories at the output times, from the cubic Hermite
    interpolant of each step, shape ``(N, len(t_out), 2)``: for validation
    against a reference. Only ``status``, ``nsteps``, ``nreject`` and the
    final state are recorded as metrics in this mode.
metrics only
    steps are free; along the way each loop records its peaks, how far it
    crosses zero (c1, c3, y; theta follows from c1), the peak :math:`|\omega|`
    and the settling time (the last exit from the band, refined on the cubic
    Hermite interpolant of the step). Extremes between steps are found on the
    same interpolant. Memory is O(N).

Status codes per loop: 0 ok, 1 too many steps, 2 left the model's domain
(:math:`|c_1| > 10^6`, i.e. :math:`|\theta| \to \pi/2`), 3 a non-finite value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numba
import numpy as np
import sympy as sp

from . import geometry, kinematics, lyapunov
from .symbols import K1, K2, K3, c1, c3, f, h, omega, s

__all__ = [
    "METRIC_COLUMNS",
    "STATUS",
    "BatchResult",
    "rodas4_tableau",
    "simulate_batch",
]

#: Meaning of the status codes.
STATUS = {0: "ok", 1: "too_many_steps", 2: "left_domain", 3: "non_finite"}
#: Columns of :attr:`BatchResult.metrics`.
METRIC_COLUMNS = (
    "status",
    "nsteps",
    "nreject",
    "settling_time",
    "peak_c1",
    "peak_c3",
    "peak_y",
    "peak_omega",
    "cross_c1",
    "cross_c3",
    "cross_y",
    "final_c1",
    "final_c3",
)
_C1_LIMIT = 1e6
_FAST = {
    "contract",
    "arcp",
}  # fused multiply-add and reciprocal; no reassociation, NaN and inf kept
_ARGS = (c1, c3, K1, K2, K3, f, h, s)


def rodas4_tableau() -> dict[str, np.ndarray]:
    r"""The RODAS4 coefficients used to integrate Eqs. (11) + (14) (Hairer and Wanner's form).

    Stage :math:`i` solves
    :math:`(I/(h\gamma) - J)\,u_i = f(y + \sum_{j<i} a_{ij} u_j) + \sum_{j<i} (c_{ij}/h)\, u_j`;
    then :math:`y_{n+1} = y + \sum m_i u_i` (order 4) and the error estimate is
    :math:`\sum (m_i - \hat m_i) u_i = u_6` (the embedded solution has order 3).

    Returns
    -------
    dict
        ``gamma`` (0.25), ``a`` and ``c`` (6x6, strictly lower triangular),
        ``m`` and ``m_hat``.
    """
    a = np.zeros((6, 6))
    c = np.zeros((6, 6))
    a[1, 0] = 1.544
    a[2, :2] = [0.9466785280815826, 0.2557011698983284]
    a[3, :3] = [3.314825187068521, 2.896124015972201, 0.9986419139977817]
    a[4, :4] = [1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950]
    a[5, :5] = [*a[4, :4], 1.0]
    c[1, 0] = -5.6688
    c[2, :2] = [-2.430093356833875, -0.2063599157091915]
    c[3, :3] = [-0.1073529058151375, -9.594562251023355, -20.47028614809616]
    c[4, :4] = [7.496443313967647, -10.24680431464352, -33.99990352819905, 11.70890893206160]
    c[5, :5] = [
        8.083246795921522,
        -7.981132988064893,
        -31.52159432874371,
        16.31930543123136,
        -6.058818238834054,
    ]
    m = np.array([*a[4, :4], 1.0, 1.0])
    m_hat = np.array([*a[4, :4], 1.0, 0.0])
    return {"gamma": np.array(0.25), "a": a, "c": c, "m": m, "m_hat": m_hat}


def _compiled(expr_tuple: tuple[sp.Expr, ...]):
    fn = sp.lambdify(_ARGS, expr_tuple, "math", cse=True)
    return numba.njit(cache=False, error_model="numpy", fastmath=_FAST)(fn)


@cache
def _kernel():
    """Compile the batch kernel (once per process)."""
    # Eq. (11) with Eq. (14) substituted but not simplified: cse then shares omega
    # and its denominator between the two rates and the Jacobian (fewer divisions).
    loop = kinematics.image_dynamics().subs(omega, lyapunov.control_law())
    jac = loop.jacobian(sp.Matrix([c1, c3]))
    rhs_fn = _compiled((loop[0], loop[1]))
    jac_fn = _compiled((jac[0, 0], jac[0, 1], jac[1, 0], jac[1, 1]))
    omega_fn = _compiled((lyapunov.control_law(),))
    y_fn = _compiled((geometry.lateral_offset_from_image(),))
    tab = rodas4_tableau()
    gam = float(tab["gamma"])
    ta, tc, tm = tab["a"], tab["c"], tab["m"]
    te = tab["m"] - tab["m_hat"]
    ns = ta.shape[0]

    @numba.njit(cache=False, error_model="numpy", fastmath=_FAST)
    def hermite(s_, y0, f0, y1, f1, hh):
        s2 = s_ * s_
        s3 = s2 * s_
        return (
            (2 * s3 - 3 * s2 + 1) * y0
            + (s3 - 2 * s2 + s_) * hh * f0
            + (-2 * s3 + 3 * s2) * y1
            + (s3 - s2) * hh * f1
        )

    @numba.njit(cache=False, error_model="numpy", fastmath=_FAST)
    def span(y0, f0, y1, f1, hh):
        """Smallest and largest value of the step's cubic Hermite interpolant."""
        lo, hi = min(y0, y1), max(y0, y1)
        a = 6 * y0 + 3 * hh * f0 - 6 * y1 + 3 * hh * f1
        b = -6 * y0 - 4 * hh * f0 + 6 * y1 - 2 * hh * f1
        c = hh * f0
        if abs(a) < 1e-300:
            if abs(b) > 1e-300:
                r = -c / b
                if 0.0 < r < 1.0:
                    v = hermite(r, y0, f0, y1, f1, hh)
                    lo, hi = min(lo, v), max(hi, v)
            return lo, hi
        disc = b * b - 4 * a * c
        if disc >= 0:
            sq = math.sqrt(disc)
            for r in ((-b - sq) / (2 * a), (-b + sq) / (2 * a)):
                if 0.0 < r < 1.0:
                    v = hermite(r, y0, f0, y1, f1, hh)
                    lo, hi = min(lo, v), max(hi, v)
        return lo, hi

    @numba.njit(cache=False, error_model="numpy", fastmath=_FAST)
    def lane(p, y0a, y0b, t_end, t_out, store, rtol, atol, band_frac, max_steps, traj, met):
        k1_, k2_, k3_, ff, hh_, ss = p[0], p[1], p[2], p[3], p[4], p[5]
        ya, yb = y0a, y0b
        sgn1 = 1.0 if ya > 0 else (-1.0 if ya < 0 else 0.0)
        sgn3 = 1.0 if yb > 0 else (-1.0 if yb < 0 else 0.0)
        (yv0,) = y_fn(ya, yb, k1_, k2_, k3_, ff, hh_, ss)
        sgny = 1.0 if yv0 > 0 else (-1.0 if yv0 < 0 else 0.0)
        band = band_frac * max(abs(ya), abs(yb))
        peak1, peak3, peaky = abs(ya), abs(yb), abs(yv0)
        (w0,) = omega_fn(ya, yb, k1_, k2_, k3_, ff, hh_, ss)
        peakw = abs(w0)
        cross1, cross3, crossy = 0.0, 0.0, 0.0
        fa, fb = rhs_fn(ya, yb, k1_, k2_, k3_, ff, hh_, ss)
        ua = np.zeros(ns)
        ub = np.zeros(ns)
        # initial step (Hairer-Wanner's heuristic)
        sc_a, sc_b = atol + rtol * abs(ya), atol + rtol * abs(yb)
        d0 = math.sqrt(0.5 * ((ya / sc_a) ** 2 + (yb / sc_b) ** 2))
        d1 = math.sqrt(0.5 * ((fa / sc_a) ** 2 + (fb / sc_b) ** 2))
        hstep = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
        hstep = min(hstep, t_end)
        t = 0.0
        iout = 0
        if store:
            traj[0, 0] = ya
            traj[0, 1] = yb
            iout = 1
        status = 0
        nsteps = 0
        nrej = 0
        settled_at = 0.0 if band == 0.0 else -1.0  # -1: outside; >= 0: inside since
        exit_t0 = 0.0
        exit_h = 0.0
        exit_y0a = exit_y0b = exit_f0a = exit_f0b = 0.0
        exit_y1a = exit_y1b = exit_f1a = exit_f1b = 0.0
        have_exit = False
        outside = band > 0.0
        while t < t_end * (1 - 1e-15):
            if nsteps >= max_steps:
                status = 1
                break
            hcur = min(hstep, t_end - t)
            last_to_target = hcur == t_end - t
            j00, j01, j10, j11 = jac_fn(ya, yb, k1_, k2_, k3_, ff, hh_, ss)
            # E = I/(h gamma) - J and its inverse (2x2)
            dg = 1.0 / (hcur * gam)
            e00, e01, e10, e11 = dg - j00, -j01, -j10, dg - j11
            det = e00 * e11 - e01 * e10
            i00, i01, i10, i11 = e11 / det, -e01 / det, -e10 / det, e00 / det
            for i in range(ns):
                za, zb = ya, yb
                ra, rb = 0.0, 0.0
                for j in range(i):
                    za += ta[i, j] * ua[j]
                    zb += ta[i, j] * ub[j]
                    ra += tc[i, j] * ua[j]
                    rb += tc[i, j] * ub[j]
                if i == 0:
                    fza, fzb = fa, fb
                else:
                    fza, fzb = rhs_fn(za, zb, k1_, k2_, k3_, ff, hh_, ss)
                ra = fza + ra / hcur
                rb = fzb + rb / hcur
                ua[i] = i00 * ra + i01 * rb
                ub[i] = i10 * ra + i11 * rb
            na, nb, ea, eb = ya, yb, 0.0, 0.0
            for i in range(ns):
                na += tm[i] * ua[i]
                nb += tm[i] * ub[i]
                ea += te[i] * ua[i]
                eb += te[i] * ub[i]
            sc_a = atol + rtol * max(abs(ya), abs(na))
            sc_b = atol + rtol * max(abs(yb), abs(nb))
            err = math.sqrt(0.5 * ((ea / sc_a) ** 2 + (eb / sc_b) ** 2))
            if not (math.isfinite(err) and math.isfinite(na) and math.isfinite(nb)):
                nrej += 1
                hstep = 0.25 * hcur
                if hstep < 1e-14 * max(1.0, t):
                    status = 3
                    break
                continue
            fac = 0.9 * err ** (-0.25) if err > 0 else 5.0
            if err > 1.0:
                nrej += 1
                hstep = hcur * max(0.2, fac)
                continue
            # accepted
            nsteps += 1
            nfa, nfb = rhs_fn(na, nb, k1_, k2_, k3_, ff, hh_, ss)
            if not store:  # the metrics (trajectory mode only records the states)
                lo1, hi1 = span(ya, fa, na, nfa, hcur)
                lo3, hi3 = span(yb, fb, nb, nfb, hcur)
                cross1 = max(cross1, -sgn1 * lo1, -sgn1 * hi1)
                cross3 = max(cross3, -sgn3 * lo3, -sgn3 * hi3)
                peak1 = max(peak1, -lo1, hi1)
                peak3 = max(peak3, -lo3, hi3)
                (yv,) = y_fn(na, nb, k1_, k2_, k3_, ff, hh_, ss)
                peaky = max(peaky, abs(yv))
                crossy = max(crossy, -sgny * yv)
                if (
                    ya * na < 0
                ):  # c1 crosses 0 in this step: y is extremal there (dy/dt = s sin(theta))
                    lo, hi = 0.0, 1.0
                    for _ in range(60):
                        mid = 0.5 * (lo + hi)
                        if hermite(mid, ya, fa, na, nfa, hcur) * ya > 0:
                            lo = mid
                        else:
                            hi = mid
                    c3m = hermite(0.5 * (lo + hi), yb, fb, nb, nfb, hcur)
                    (ym,) = y_fn(0.0, c3m, k1_, k2_, k3_, ff, hh_, ss)
                    peaky = max(peaky, abs(ym))
                    crossy = max(crossy, -sgny * ym)
                (wv,) = omega_fn(na, nb, k1_, k2_, k3_, ff, hh_, ss)
                peakw = max(peakw, abs(wv))
                end_out = max(abs(na), abs(nb)) > band
                if outside and not end_out:
                    have_exit = True
                    exit_t0, exit_h = t, hcur
                    exit_y0a, exit_y0b, exit_f0a, exit_f0b = ya, yb, fa, fb
                    exit_y1a, exit_y1b, exit_f1a, exit_f1b = na, nb, nfa, nfb
                outside = end_out
            t_new = t_end if last_to_target else t + hcur
            if store:  # dense output: the cubic Hermite interpolant of the step
                while iout < t_out.size and t_out[iout] <= t_new:
                    sfr = (t_out[iout] - t) / hcur
                    traj[iout, 0] = hermite(sfr, ya, fa, na, nfa, hcur)
                    traj[iout, 1] = hermite(sfr, yb, fb, nb, nfb, hcur)
                    iout += 1
            t = t_new
            ya, yb, fa, fb = na, nb, nfa, nfb
            if abs(ya) > _C1_LIMIT:
                status = 2
                break
            hstep = hcur * min(5.0, max(0.2, fac))
        if band > 0.0 and not outside and have_exit:
            lo, hi = 0.0, 1.0  # outside at lo, inside at hi
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                va = hermite(mid, exit_y0a, exit_f0a, exit_y1a, exit_f1a, exit_h)
                vb = hermite(mid, exit_y0b, exit_f0b, exit_y1b, exit_f1b, exit_h)
                if max(abs(va), abs(vb)) > band:
                    lo = mid
                else:
                    hi = mid
            settled_at = exit_t0 + hi * exit_h
        elif band > 0.0 and not outside:
            settled_at = 0.0
        else:
            settled_at = -1.0 if band > 0.0 else 0.0
        if status != 0:
            settled_at = -1.0
        met[0] = status
        met[1] = nsteps
        met[2] = nrej
        met[3] = settled_at
        met[4] = peak1
        met[5] = peak3
        met[6] = peaky
        met[7] = peakw
        met[8] = cross1
        met[9] = cross3
        met[10] = crossy
        met[11] = ya
        met[12] = yb

    @numba.njit(parallel=True, cache=False, error_model="numpy", fastmath=_FAST)
    def run(params, c0, t_end, t_out, store, rtol, atol, band_frac, max_steps, traj, met):
        for i in numba.prange(params.shape[0]):
            lane(
                params[i],
                c0[i, 0],
                c0[i, 1],
                t_end,
                t_out,
                store,
                rtol,
                atol,
                band_frac,
                max_steps,
                traj[i],
                met[i],
            )

    return run


@dataclass(frozen=True)
class BatchResult:
    """Results of :func:`simulate_batch` (the image closed loop, Eqs. 11 + 14).

    Attributes
    ----------
    metrics : numpy.ndarray
        ``(N, len(METRIC_COLUMNS))``; ``settling_time`` is -1 where the loop
        did not settle.
    trajectories : numpy.ndarray or None
        ``(N, T, 2)`` values of ``(c1, c3)`` at ``t_out``, if requested.
    t_out : numpy.ndarray or None
        The output times.
    """

    metrics: np.ndarray
    trajectories: np.ndarray | None
    t_out: np.ndarray | None

    def column(self, name: str) -> np.ndarray:
        """One metric column by name (see :data:`METRIC_COLUMNS`; Eqs. 11, 14)."""
        return self.metrics[:, METRIC_COLUMNS.index(name)]


def simulate_batch(
    params: np.ndarray,
    c0: np.ndarray,
    horizon: float,
    *,
    t_out: np.ndarray | None = None,
    rtol: float = 1e-8,
    atol: float = 5e-10,
    settle_fraction: float = 0.02,
    max_steps: int = 200_000,
    threads: int | None = None,
) -> BatchResult:
    """Integrate N closed loops, Eqs. (11) + (14), with error control.

    Parameters
    ----------
    params : numpy.ndarray
        ``(N, 6)``: ``K1, K2, K3, f, h, s`` per loop.
    c0 : numpy.ndarray
        ``(N, 2)``: initial ``(c1, c3)`` per loop.
    horizon : float
        Integration time, > 0.
    t_out : numpy.ndarray, optional
        Increasing output times in ``(0, horizon]`` (0 may be included); if
        given, trajectories are returned at them.
    rtol, atol : float
        Tolerances of the error control (per step, on ``c1`` and ``c3``).
    settle_fraction : float
        The settling band as a fraction of ``max(|c1(0)|, |c3(0)|)``.
    max_steps : int
        Accepted steps per loop before giving up (status 1).
    threads : int, optional
        Threads (default: all of numba's).

    Returns
    -------
    BatchResult
        Metrics per loop, and trajectories if ``t_out`` was given.
    """
    params = np.ascontiguousarray(params, dtype=np.float64)
    c0 = np.ascontiguousarray(c0, dtype=np.float64)
    n = params.shape[0]
    if params.ndim != 2 or params.shape[1] != 6 or c0.shape != (n, 2):
        raise ValueError(f"params must be (N, 6) and c0 (N, 2); got {params.shape} and {c0.shape}")
    if not horizon > 0:
        raise ValueError(f"horizon = {horizon!r}: must be > 0")
    store = t_out is not None
    if store:
        t_req = np.asarray(t_out, dtype=np.float64)
        has_zero = t_req.size > 0 and t_req[0] == 0.0
        grid = t_req[1:] if has_zero else t_req
        if grid.size == 0 or np.any(np.diff(grid) <= 0) or grid[0] <= 0 or grid[-1] > horizon:
            raise ValueError("t_out must increase within (0, horizon]")
        t_grid = np.ascontiguousarray(np.concatenate([[0.0], grid]))
        traj = np.zeros((n, t_grid.size, 2))
        kernel_out = t_grid
        t_end = float(grid[-1])
    else:
        traj = np.zeros((n, 1, 2))
        kernel_out = np.zeros(1)
        t_end = float(horizon)
    met = np.zeros((n, len(METRIC_COLUMNS)))
    run = _kernel()
    old = numba.get_num_threads()
    numba.set_num_threads(threads or numba.config.NUMBA_NUM_THREADS)
    try:
        run(params, c0, t_end, kernel_out, store, rtol, atol, settle_fraction, max_steps, traj, met)
    finally:
        numba.set_num_threads(old)
    if store:
        trajectories = traj if has_zero else traj[:, 1:, :]
        return BatchResult(met, trajectories, t_req)
    return BatchResult(met, None, None)
