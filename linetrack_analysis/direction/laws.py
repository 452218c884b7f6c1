r"""The directed-line controllers as compiled functions, generated from their declarations.

Every law is declared once (:class:`..symbolic.controllers.Controller`; the built-ins in
:mod:`..symbolic.directed`: the paper's Eq. 14 in ``(y, theta)``, Samson's, the guiding
vector field, the barrier Lyapunov law, ours) and registered. From the registry,
:func:`kernel` generates the compiled input of every law: each law is ``lambdify``-ed with its
parameters read from their slots of one float array (laid out from the declared names,
:func:`param_names`), wrapped in what its declaration asks for (the heading it reads, the
paper's half-plane domain, the barrier law's clipped limit, the safety filter), and chained
into one dispatch on the lane's index; the actuator limit is applied last. Nothing is typed
twice, and a law registered later (:func:`..symbolic.controllers.extra`) runs in the maps
with nothing else edited.

Ours' filter enforces, of the two barriers of the limit it moves towards (turn forward, turn
to the reversed heading), the one that matches the nominal law's turn, or, where that one is
negative, the larger of the two (the least violated, after a disturbance), and keeps the one
it enforces while that one is above minus half the margin (hysteresis: with a late input the
heading would otherwise straddle the kink): the feasible set is their union, each is
invariant while it is enforced and non-negative, and the choice follows the sign of a smooth
law, so pixel noise at the kink ``|theta| = pi/2`` does not switch it back and forth.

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
from ..numeric.slots import lambdify_slots, layout, slot_values
from ..symbolic import directed as d
from ..symbolic.controllers import Controller, names, registered
from ..symbolic.geometry import project_floor_point
from ..symbolic.symbols import f, h, lam, omega_max, s, theta, y

__all__ = [
    "BASE_PARAMS",
    "barrier_values",
    "compiled",
    "controller_names",
    "controllers",
    "kernel",
    "omega",
    "omega_numpy",
    "param_names",
    "parameters",
]

#: The slots every parameter array starts with (the robot, the limits, the camera), in order;
#: the laws' own parameters follow (:func:`param_names`), then ``domain_margin``.
BASE_PARAMS: tuple[str, ...] = ("s", "omega_max", "y_min", "y_max", "f", "h")
#: The symbols of the scenario a directed law may use besides its features and parameters.
_SCENARIO_SYMBOLS = {
    s: "s",
    omega_max: "omega_max",
    d.y_min: "y_min",
    d.y_max: "y_max",
    f: "f",
    h: "h",
}


def controllers() -> tuple[Controller, ...]:
    """The registered directed-line laws, in table order (no equation: each declares its own).

    Returns
    -------
    tuple of Controller
        :func:`..symbolic.controllers.registered` of kind ``directed``.
    """
    return registered("directed")


def controller_names() -> tuple[str, ...]:
    """The registered laws' names, in index order: a lane's ``ctrl`` indexes this (no equation).

    Returns
    -------
    tuple of str
        :func:`..symbolic.controllers.names` of kind ``directed``.
    """
    return names("directed")


def _slots(laws: tuple[Controller, ...]) -> tuple[tuple[str, str], ...]:
    """``(slot name, key)`` of every slot, in layout order."""
    return layout(laws, BASE_PARAMS, {"domain_margin": "model.domain_margin"})


def param_names() -> tuple[str, ...]:
    """The layout of the parameter array of :func:`parameters`, from the declarations (no equation).

    Returns
    -------
    tuple of str
        :data:`BASE_PARAMS`, each law's parameters and filter parameters in registration
        order (a name shared by two laws is one slot), then ``domain_margin``.
    """
    return tuple(name for name, _ in _slots(controllers()))


def parameters(scenario: Scenario, y_min: float, y_max: float) -> np.ndarray:
    """The parameter array of the compiled laws (layout :func:`param_names`; Eqs. 10, 14).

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
        ``(len(param_names()),)`` float64.
    """
    assert scenario.limits is not None
    base = {
        "s": scenario.s,
        "omega_max": scenario.limits.omega_max,
        "y_min": y_min,
        "y_max": y_max,
        "f": scenario.f,
        "h": scenario.h,
    }
    tables = {"gains": scenario, "robot": scenario, "camera": scenario}
    tables |= {"direction": scenario.direction, "limits": scenario.limits}
    laws = controllers()
    return np.array(slot_values(_slots(laws), laws, base, tables))


def _jit(fn):
    return numba.njit(**JIT_OPTIONS)(fn)


@cache
def compiled():
    """The compiled pieces shared by every law: the filter's bounds and barriers, the image points (Eq. 1).

    Returns
    -------
    dict
        ``name -> numba function``: the four filter bounds ``bound_<branch>(y, theta, y_min,
        y_max, R, alpha, omega_max)`` and barriers ``h_<branch>(...)``; ``points(spacing, y,
        theta, f, h)`` the images of the floor points ``+-spacing`` along the line from the
        robot.
    """
    out = {}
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


def _compiled_law(c: Controller, layout: tuple[str, ...]):
    """The law of a declaration as a numba function ``(y, theta[, b], p)``: every symbol but the
    features (and the barrier's distance) read from its slot of the parameter array."""
    slot = {name: i for i, name in enumerate(layout)}
    slots = {sym: slot[name] for sym, name in _SCENARIO_SYMBOLS.items()}
    slots |= {par.symbol: slot[par.name] for par in c.parameters}
    features = (y, theta, c.barrier) if c.barrier is not None else (y, theta)
    return lambdify_slots(features, c.omega, slots, name=c.name)


def _branch(c: Controller, layout: tuple[str, ...], safety):
    """One law's lane of the dispatch: ``(y, theta, wrapped theta, p, mem) -> (omega, ok, mem)``,
    with what its declaration asks around the law (domain, barrier, heading, filter)."""
    law = _compiled_law(c, layout)
    slot = {name: i for i, name in enumerate(layout)}
    i_dm = slot["domain_margin"]
    wrapped = c.heading == "wrapped"

    if c.at_barrier == "clip":

        @numba.njit(inline="always", **JIT_OPTIONS)
        def evaluate(yv, a, p):
            bb = p[3] if yv >= 0.0 else -p[2]
            if abs(yv) >= bb:  # at or past the barrier: the clipped law's limit there
                return (-p[1] if yv * p[0] > 0.0 else p[1]), True
            return law(yv, a, bb, p), False

    else:

        @numba.njit(inline="always", **JIT_OPTIONS)
        def evaluate(yv, a, p):
            return law(yv, a, p), False

    if c.safety_filter:
        i_alpha, i_margin = (slot[par.name] for par in c.engine_parameters)

        @numba.njit(inline="always", **JIT_OPTIONS)
        def guard(yv, thw, w, p, mem):
            return safety(yv, thw, w, p, mem, p[i_alpha], p[i_margin])

    else:

        @numba.njit(inline="always", **JIT_OPTIONS)
        def guard(yv, thw, w, p, mem):
            return w, mem

    half_plane = c.domain == "half_plane"

    @numba.njit(inline="always", **JIT_OPTIONS)
    def branch(yv, th, thw, p, mem):
        if half_plane and abs(thw) >= 0.5 * math.pi - p[i_dm]:
            return 0.0, False, mem
        w, final = evaluate(yv, thw if wrapped else th, p)
        if final:
            return w, True, mem
        w, mem = guard(yv, thw, w, p, mem)
        return w, True, mem

    return branch


def _chain(branches):
    """``dispatch(ctrl, ...)``: the ``ctrl``-th branch (the last for any larger index)."""
    head = branches[0]
    if len(branches) == 1:

        @numba.njit(inline="always", **JIT_OPTIONS)
        def dispatch(ctrl, yv, th, thw, p, mem):
            return head(yv, th, thw, p, mem)

        return dispatch
    rest = _chain(branches[1:])

    @numba.njit(inline="always", **JIT_OPTIONS)
    def dispatch(ctrl, yv, th, thw, p, mem):
        if ctrl == 0:
            return head(yv, th, thw, p, mem)
        return rest(ctrl - 1, yv, th, thw, p, mem)

    return dispatch


@cache
def _safety_filter():
    c = compiled()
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

    @numba.njit(inline="always", **JIT_OPTIONS)
    def safety(yv, thw, w, p, mem, alpha_, margin):
        """The closed-form safety filter on the nominal ``w`` (Section VII): of the two barriers
        of the limit the robot moves towards, enforce the one chosen by :func:`choose`; mem is
        the enforced barrier (0 none, 1/2 the upper limit's forward/reverse one, 3/4 the lower
        limit's), kept while it is above minus half the margin."""
        w_max = p[1]
        sv = p[0]
        lo = p[2] + margin
        hi = p[3] - margin
        r = sv / w_max
        st = math.sin(thw)
        eps = 0.5 * margin + 1e-9  # hysteresis: half the margin
        if st > 1e-12:  # moving towards the upper limit
            hf = h_uf(yv, thw, lo, hi, r, alpha_, w_max)
            hr = h_ur(yv, thw, lo, hi, r, alpha_, w_max)
            fwd = choose(mem, 1, hf, hr, eps, w <= 0.0)
            mem = 1 if fwd else 2
            if fwd:
                w = min(w, b_uf(yv, thw, lo, hi, r, alpha_, w_max))
            else:
                w = max(w, b_ur(yv, thw, lo, hi, r, alpha_, w_max))
        elif st < -1e-12:  # towards the lower limit
            hf = h_lf(yv, thw, lo, hi, r, alpha_, w_max)
            hr = h_lr(yv, thw, lo, hi, r, alpha_, w_max)
            fwd = choose(mem, 3, hf, hr, eps, w >= 0.0)
            mem = 3 if fwd else 4
            if fwd:
                w = max(w, b_lf(yv, thw, lo, hi, r, alpha_, w_max))
            else:
                w = min(w, b_lr(yv, thw, lo, hi, r, alpha_, w_max))
        return w, mem

    return safety


@cache
def _kernel_for(laws: tuple[Controller, ...]):
    layout = tuple(name for name, _ in _slots(laws))
    safety = _safety_filter()
    dispatch = _chain([_branch(c, layout, safety) for c in laws])

    @numba.njit(**JIT_OPTIONS)
    def omega_of(ctrl, yv, th, p, mem):
        """(omega, ok, mem): ok is False where the law is undefined (the paper's beyond
        |theta| = pi/2); mem is the safety filter's enforced barrier, kept across calls."""
        w_max = p[1]
        thw = math.atan2(math.sin(th), math.cos(th))
        w, ok, mem = dispatch(ctrl, yv, th, thw, p, mem)
        if not ok:
            return 0.0, False, mem
        if not math.isfinite(w):
            return 0.0, False, mem
        return min(w_max, max(-w_max, w)), True, mem

    return omega_of


def kernel():
    """The compiled input of every registered law, generated from the declarations (Eq. 14, Section VII).

    The parameter layout comes from the declared names (:func:`param_names`) and the dispatch
    from the registry: lane ``ctrl`` runs the ``ctrl``-th registered law, with the domain,
    barrier, heading and safety filter its declaration asks for, under the actuator limit.

    Returns
    -------
    numba function
        ``omega_of(ctrl, y, theta, p, mem) -> (omega, ok, mem)``, compiled once per registry
        state.
    """
    return _kernel_for(controllers())


def _omega_kernel():
    return kernel()


def omega(ctrl: int, y_: float, theta_: float, p: np.ndarray) -> tuple[float, bool]:
    """One controller's input under the actuator limit (Eq. 14 and Section VII's laws).

    Parameters
    ----------
    ctrl : int
        The controller's index in :func:`controller_names`.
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
