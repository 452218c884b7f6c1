r"""The directed-line controllers as compiled functions, from their sympy forms.

Every law of :mod:`..symbolic.directed` (the paper's Eq. 14 in ``(y, theta)``,
Samson's, the guiding vector field, the barrier Lyapunov law, ours) and the
safety filter's bounds are turned into ``numba`` functions by ``lambdify``:
nothing is typed twice. :func:`omega` dispatches on a controller's index (its
place in :data:`..symbolic.directed.CONTROLLERS`) and applies the actuator
limit. Ours' filter enforces, of the two barriers of the limit it moves
towards (turn forward, turn to the reversed heading), the one that matches the
nominal law's turn, or, where that one is negative, the larger of the two
(the least violated, after a disturbance), and keeps the one it enforces while
that one is above minus half the margin (hysteresis: with a late input the
heading would otherwise straddle the kink): the feasible set is their union, each is invariant while it is enforced and
non-negative, and the choice follows the sign of a smooth law, so pixel noise
at the kink ``|theta| = pi/2`` does not switch it back and forth; the parameters travel as one float array laid out as :data:`PARAMS`.

The laws read ``(y, theta)``, which the image gives exactly as
``(h rho / f, phi)`` (:func:`..symbolic.directed.directed_feature`); the
noisy loop of :mod:`.maps` measures them from two image points.
"""

from __future__ import annotations

import math
from functools import cache

import numba
import numpy as np
import sympy as sp

from ..numeric.rodas import JIT_OPTIONS
from ..numeric.scenario import Scenario
from ..symbolic import directed as d
from ..symbolic.geometry import project_floor_point
from ..symbolic.symbols import K1, K2, K3, f, h, lam, omega_max, s, theta, y

__all__ = [
    "CONTROLLER_NAMES",
    "PARAMS",
    "barrier_values",
    "compiled",
    "omega",
    "omega_numpy",
    "parameters",
]

#: Controller names in index order.
CONTROLLER_NAMES: tuple[str, ...] = tuple(d.CONTROLLERS)
#: The layout of the parameter array of :func:`parameters`.
PARAMS: tuple[str, ...] = (
    "s", "omega_max", "y_min", "y_max", "f", "h", "K1", "K2", "K3",
    "samson_k2", "samson_k3", "gvf_ke", "gvf_kd", "blf_k", "blf_kh",
    "ours_ke", "ours_kd", "ours_alpha", "margin", "domain_margin",
)  # fmt: skip
_I = {name: i for i, name in enumerate(PARAMS)}
PAPER, SAMSON, GVF, BLF, OURS = range(5)


def parameters(scenario: Scenario, y_min: float, y_max: float) -> np.ndarray:
    """The parameter array of the compiled laws (layout :data:`PARAMS`; Eqs. 10, 14).

    Parameters
    ----------
    scenario : Scenario
        Speed, camera, the paper's gains, ``limits.omega_max`` and the
        ``[direction]`` gains.
    y_min, y_max : float
        The effective lateral limits (the tighter of ``[limits]`` and the camera's).

    Returns
    -------
    numpy.ndarray
        ``(len(PARAMS),)`` float64.
    """
    from ..defaults import get_default

    dr = scenario.direction
    assert scenario.limits is not None
    vals = {
        "s": scenario.s,
        "omega_max": scenario.limits.omega_max,
        "y_min": y_min,
        "y_max": y_max,
        "f": scenario.f,
        "h": scenario.h,
        "K1": scenario.K1,
        "K2": scenario.K2,
        "K3": scenario.K3,
        "samson_k2": dr.samson_k2,
        "samson_k3": dr.samson_k3,
        "gvf_ke": dr.gvf_ke,
        "gvf_kd": dr.gvf_kd,
        "blf_k": dr.blf_k,
        "blf_kh": dr.blf_kh,
        "ours_ke": dr.ours_ke,
        "ours_kd": dr.ours_kd,
        "ours_alpha": dr.ours_alpha,
        "margin": dr.margin,
        "domain_margin": get_default("model.domain_margin"),
    }
    return np.array([float(vals[k]) for k in PARAMS])


def _jit(fn):
    return numba.njit(**JIT_OPTIONS)(fn)


@cache
def compiled():
    """The compiled pieces: each law, the filter's bounds and barriers, the image points (Eqs. 1, 14).

    Returns
    -------
    dict
        ``name -> numba function``: ``paper(y, theta, K1, K2, K3, f, h, s)``,
        ``samson(y, theta, k2, k3, s)``, ``gvf(y, theta, k_e, k_d, s)``,
        ``blf(y, theta, k_b, k_h, b, s)``, ``ours(y, theta, k_e, k_d, s)``; the
        four filter bounds ``bound_<branch>(y, theta, y_min, y_max, R, alpha,
        omega_max)`` and barriers ``h_<branch>(...)``; ``points(spacing, y,
        theta, f, h)`` the images of the floor points ``+-spacing`` along the
        line from the robot.
    """
    out = {}
    out["paper"] = _jit(sp.lambdify((y, theta, K1, K2, K3, f, h, s), d.law("paper"), "math"))
    out["samson"] = _jit(sp.lambdify((y, theta, d.k2, d.k3, s), d.law("samson"), "math"))
    out["gvf"] = _jit(sp.lambdify((y, theta, d.k_e, d.k_d, s), d.law("gvf"), "math"))
    out["blf"] = _jit(sp.lambdify((y, theta, d.k_b, d.k_h, d.b, s), d.law("blf"), "math"))
    out["ours"] = _jit(sp.lambdify((y, theta, d.k_e, d.k_d, s), d.law("ours"), "math"))
    args = (y, theta, d.y_min, d.y_max, d.R, d.alpha, omega_max)
    for branch, expr in d.barrier_branches().items():
        out[f"h_{branch}"] = _jit(sp.lambdify(args, expr.subs(s, d.R * omega_max), "math"))
        out[f"bound_{branch}"] = _jit(sp.lambdify(args, d.filter_bound(branch), "math"))
    sp_sym = sp.Symbol("spacing", positive=True)
    p1 = project_floor_point(-sp_sym, sp.Integer(0)).subs(sp.Symbol("x", real=True), 0)
    p2 = project_floor_point(sp_sym, sp.Integer(0)).subs(sp.Symbol("x", real=True), 0)
    out["points"] = _jit(sp.lambdify((sp_sym, y, theta, f, h), (*p1, *p2), "math"))
    _ = lam
    return out


@cache
def _omega_kernel():
    c = compiled()
    paper, samson, gvf, blf, ours = c["paper"], c["samson"], c["gvf"], c["blf"], c["ours"]
    b_uf, b_ur = c["bound_upper_forward"], c["bound_upper_reverse"]
    b_lf, b_lr = c["bound_lower_forward"], c["bound_lower_reverse"]
    h_uf, h_ur = c["h_upper_forward"], c["h_upper_reverse"]
    h_lf, h_lr = c["h_lower_forward"], c["h_lower_reverse"]

    @numba.njit(**JIT_OPTIONS)
    def choose(mem, forward_code, hf, hr, eps, nominal_forward):
        """Whether to enforce the forward barrier: keep the one enforced (code forward_code or
        forward_code + 1) while it is above -eps; else the nominal's turn if its barrier holds,
        else the larger barrier."""
        if mem == forward_code and hf >= -eps:
            return True
        if mem == forward_code + 1 and hr >= -eps:
            return False
        if (hf if nominal_forward else hr) < 0.0:
            return hf >= hr
        return nominal_forward

    @numba.njit(**JIT_OPTIONS)
    def omega_of(ctrl, yv, th, p, mem):
        """(omega, ok, mem): ok is False where the law is undefined (the paper's beyond
        |theta| = pi/2); the barrier law at or beyond its barrier takes its clipped limit,
        -sign(y s) omega_max. mem is ours' enforced barrier (0 none, 1/2 the upper limit's
        forward/reverse one, 3/4 the lower limit's), kept while it is above -eps."""
        w_max = p[1]
        sv = p[0]
        thw = math.atan2(math.sin(th), math.cos(th))
        if ctrl == 0:
            if abs(thw) >= 0.5 * math.pi - p[19]:
                return 0.0, False, mem
            w = paper(yv, thw, p[6], p[7], p[8], p[4], p[5], sv)
        elif ctrl == 1:
            w = samson(yv, th, p[9], p[10], sv)
        elif ctrl == 2:
            w = gvf(yv, thw, p[11], p[12], sv)
        elif ctrl == 3:
            bb = p[3] if yv >= 0.0 else -p[2]
            if abs(yv) >= bb:  # at or past the barrier: the clipped law's limit there
                return -w_max if yv * sv > 0.0 else w_max, True, mem
            w = blf(yv, thw, p[13], p[14], bb, sv)
        else:
            w = ours(yv, thw, p[15], p[16], sv)
            lo = p[2] + p[18]
            hi = p[3] - p[18]
            r = sv / w_max
            st = math.sin(thw)
            eps = 0.5 * p[18] + 1e-9  # hysteresis: half the margin
            if st > 1e-12:  # moving towards the upper limit
                hf = h_uf(yv, thw, lo, hi, r, p[17], w_max)
                hr = h_ur(yv, thw, lo, hi, r, p[17], w_max)
                fwd = choose(mem, 1, hf, hr, eps, w <= 0.0)
                mem = 1 if fwd else 2
                if fwd:
                    w = min(w, b_uf(yv, thw, lo, hi, r, p[17], w_max))
                else:
                    w = max(w, b_ur(yv, thw, lo, hi, r, p[17], w_max))
            elif st < -1e-12:  # towards the lower limit
                hf = h_lf(yv, thw, lo, hi, r, p[17], w_max)
                hr = h_lr(yv, thw, lo, hi, r, p[17], w_max)
                fwd = choose(mem, 3, hf, hr, eps, w >= 0.0)
                mem = 3 if fwd else 4
                if fwd:
                    w = max(w, b_lf(yv, thw, lo, hi, r, p[17], w_max))
                else:
                    w = min(w, b_lr(yv, thw, lo, hi, r, p[17], w_max))
        if not math.isfinite(w):
            return 0.0, False, mem
        return min(w_max, max(-w_max, w)), True, mem

    return omega_of


def omega(ctrl: int, y_: float, theta_: float, p: np.ndarray) -> tuple[float, bool]:
    """One controller's input under the actuator limit (Eq. 14 and Section VII's laws).

    Parameters
    ----------
    ctrl : int
        The controller's index in :data:`CONTROLLER_NAMES`.
    y_, theta_ : float
        Offset [m] and heading [rad] (unwrapped for Samson's law; the others wrap it).
    p : numpy.ndarray
        The parameters (:func:`parameters`).

    Returns
    -------
    tuple
        ``(omega, defined)``: ``defined`` is False where the law is not (the
        paper's at ``|theta| >= pi/2``). The barrier law at or beyond its
        barrier takes the limit of its clipped form, ``-sign(y s) omega_max``.
    """
    w, ok, _ = _omega_kernel()(ctrl, y_, theta_, p, 0)
    return float(w), bool(ok)


def omega_numpy(ctrl: int, y_: np.ndarray, theta_: np.ndarray, p: np.ndarray) -> np.ndarray:
    """:func:`omega` over arrays (NaN where undefined), for plots and tests (Eq. 14).

    Parameters
    ----------
    ctrl : int
        Controller index.
    y_, theta_ : numpy.ndarray
        Offsets and headings, the same shape.
    p : numpy.ndarray
        The parameters.

    Returns
    -------
    numpy.ndarray
        ``omega`` elementwise.
    """
    fn = _omega_kernel()
    out = np.empty(np.shape(y_))
    for i, (yy, tt) in enumerate(zip(np.ravel(y_), np.ravel(theta_), strict=True)):
        w, ok, _ = fn(ctrl, float(yy), float(tt), p, 0)
        out.flat[i] = w if ok else np.nan
    return out


def barrier_values(y_: np.ndarray, theta_: np.ndarray, y_min: float, y_max: float, R: float):
    """The feasible set's barriers ``h_u, h_l`` over arrays (Eq. 10; Section VII).

    Parameters
    ----------
    y_, theta_ : numpy.ndarray
        Offsets and headings.
    y_min, y_max : float
        The lateral limits.
    R : float
        The turning radius ``s / omega_max``.

    Returns
    -------
    tuple of numpy.ndarray
        ``(h_u, h_l)``: the distance to each limit less the least excursion
        of a max-rate turn; the feasible set is where both are positive.
    """
    hfun = _barriers_numpy()
    yv = np.asarray(y_, dtype=float)
    th = np.arctan2(np.sin(theta_), np.cos(theta_))
    st, ct = np.sin(th), np.cos(th)
    args = (yv, th, y_min, y_max, R)
    hu = np.where(
        st > 0,
        np.where(ct >= 0, hfun["upper_forward"](*args), hfun["upper_reverse"](*args)),
        y_max - yv,
    )
    hl = np.where(
        st < 0,
        np.where(ct >= 0, hfun["lower_forward"](*args), hfun["lower_reverse"](*args)),
        yv - y_min,
    )
    return hu, hl


@cache
def _barriers_numpy():
    args = (y, theta, d.y_min, d.y_max, d.R)
    return {k: sp.lambdify(args, e, "numpy") for k, e in d.barrier_branches().items()}
