r"""The end-point laws, compiled: lambdified from :mod:`..symbolic.endpoint` into numba.

One kernel, :func:`inputs_kernel`, gives every controller's ``(s, omega)``
from the image features ``(p, q, phi)`` (the end point ahead of and to the
right of the robot, in metres on the floor, and the line's direction), with
a small integer memory per lane: the textbook law's direction of travel
(fixed at the start, as the book prescribes), ours' mode (approach or
spin, with a hysteresis of a factor 2 on the park radius) and the spin's
direction, chosen once when the spin starts (the shorter way round) and
kept while the heading is more than 90 degrees off: near the reversed
heading, noise on the measured heading would otherwise flip the turn every
frame and hold the robot there. Both inputs are
then scaled by one common factor into ``|s| <= s_max``,
``|omega| <= omega_max``: the system has no drift, so the path is kept
(proof ``driftless``).

It builds on Eqs. (1) and (10).
"""

from __future__ import annotations

import math
from functools import cache

import numba
import numpy as np
import sympy as sp

from ..numeric.rodas import JIT_OPTIONS
from ..numeric.scenario import Scenario
from ..symbolic import endpoint as sym

__all__ = ["CONTROLLER_NAMES", "PARAMS", "inputs", "inputs_kernel", "parameters"]

CONTROLLER_NAMES = tuple(sym.CONTROLLERS)
#: The layout of the parameter vector of every kernel.
PARAMS = (
    "s_max", "omega_max", "f_over_h", "p_min", "p_max", "q_min", "q_max",
    "siegwart_k_rho", "siegwart_k_alpha", "siegwart_k_beta",
    "corke_k_rho", "corke_k_alpha", "corke_k_beta",
    "aicardi_gamma", "aicardi_k", "aicardi_h",
    "ours_k", "ours_lambda", "ours_k_theta", "park_radius",
)  # fmt: skip
MEM_FORWARD, MEM_BACKWARD = 1, 2  # the textbook law's direction
MEM_APPROACH, MEM_SPIN, MEM_SPIN_BACK = 1, 2, 3  # ours' mode: the spin turns left, or right


def parameters(scenario: Scenario, rect: tuple[float, float, float, float]) -> np.ndarray:
    """The parameter vector of the kernels (Eqs. 1, 10).

    Parameters
    ----------
    scenario : Scenario
        With ``[limits]`` ``s_max``, ``omega_max`` and the ``[endpoint]`` gains.
    rect : tuple of float
        ``(p_min, p_max, q_min, q_max)``: the image rectangle on the floor [m].

    Returns
    -------
    numpy.ndarray
        In the order of :data:`PARAMS`.
    """
    ep, lim = scenario.endpoint, scenario.limits
    assert lim is not None and lim.s_max is not None
    values = {
        "s_max": lim.s_max,
        "omega_max": lim.omega_max,
        "f_over_h": scenario.f / scenario.h,
        "p_min": rect[0],
        "p_max": rect[1],
        "q_min": rect[2],
        "q_max": rect[3],
        **{k: getattr(ep, k) for k in PARAMS[7:]},
    }
    return np.array([float(values[k]) for k in PARAMS])


@numba.njit(**JIT_OPTIONS)
def _sinc(z):
    return 1.0 - z * z / 6.0 if abs(z) < 1e-6 else math.sin(z) / z


def _compile(args, exprs):
    fn = sp.lambdify(args, exprs, modules=[{"sinc": _sinc}, "math"], cse=True)
    return numba.njit(**JIT_OPTIONS)(fn)


@cache
def compiled():
    """Each law of :mod:`..symbolic.endpoint` as a numba function (no equation typed twice).

    Returns
    -------
    dict
        ``textbook(rho, alpha, beta, k_rho, k_alpha, k_beta)``,
        ``aicardi(rho, alpha, theta_A, gamma, k, h)``,
        ``approach(e, alpha, sigma, k, lambda)``, ``spin(phi, k_theta)``:
        each returns ``(s, omega)`` (``spin`` only ``omega``).
    """
    v, w = sym.textbook_law()
    u, wa = sym.aicardi_law()
    so, wo = sym.ours_approach()
    return {
        "textbook": _compile(
            [sym.rho, sym.alpha, sym.beta, sym.k_rho, sym.k_alpha, sym.k_beta], (v, w)
        ),
        "aicardi": _compile([sym.rho, sym.alpha, sym.th_a, sym.gamma, sym.k_a, sym.h_a], (u, wa)),
        "approach": _compile([sym.e, sym.alpha, sym.sigma, sym.k, sym.lam], (so, wo)),
        "spin": _compile([sym.phi, sym.k_theta], sym.ours_spin()),
    }


@cache
def inputs_kernel():
    """The compiled ``inputs(ctrl, p, q, phi, prm, mem, update) -> (s, omega, mem)`` (Eqs. 1, 10).

    Returns
    -------
    numba function
        ``update`` lets the memory change (at the start of a step or a frame).
    """
    c = compiled()
    textbook, aicardi, approach, spin = c["textbook"], c["aicardi"], c["approach"], c["spin"]

    @numba.njit(**JIT_OPTIONS)
    def wrap(a):
        return math.atan2(math.sin(a), math.cos(a))

    @numba.njit(**JIT_OPTIONS)
    def inputs(ctrl, pp, qq, phi, prm, mem, update):
        e = math.sqrt(pp * pp + qq * qq)
        al = math.atan2(-qq, pp) if e > 0.0 else 0.0
        th = wrap(phi)
        if ctrl <= 1:  # the textbook law, the book's or Corke's gains
            base = 7 + 3 * ctrl
            if mem == 0:
                mem = MEM_FORWARD if abs(al) <= 0.5 * math.pi else MEM_BACKWARD
            if mem == MEM_FORWARD:
                a_ = al
                sign = 1.0
            else:  # drive backwards: the robot's back is its front
                a_ = wrap(al + math.pi)
                sign = -1.0
            b_ = wrap(-th - a_)
            v, w = textbook(e, a_, b_, prm[base], prm[base + 1], prm[base + 2])
            s = sign * v
        elif ctrl == 2:
            s, w = aicardi(e, al, wrap(al + th), prm[13], prm[14], prm[15])
        else:
            if mem == 0:
                mem = MEM_APPROACH
            if update:
                if mem == MEM_APPROACH and e <= prm[19]:
                    # the spin's direction, chosen once: the shorter way round
                    mem = MEM_SPIN if th <= 0.0 else MEM_SPIN_BACK
                elif mem != MEM_APPROACH and e > 2.0 * prm[19]:
                    mem = MEM_APPROACH
            if mem == MEM_APPROACH:
                s, w = approach(e, al, 1.0 if pp >= 0.0 else -1.0, prm[16], prm[17])
            else:
                s = 0.0
                if abs(th) <= 0.5 * math.pi:
                    w = spin(th, prm[18])
                else:  # keep turning the chosen way: noise at the reversed heading cannot flip it
                    w = prm[18] * abs(th) * (1.0 if mem == MEM_SPIN else -1.0)
        scale = 1.0
        if abs(s) * scale > prm[0]:
            scale = prm[0] / abs(s)
        if abs(w) * scale > prm[1]:
            scale = prm[1] / abs(w)
        return s * scale, w * scale, mem

    return inputs


def inputs(ctrl: int, p: float, q: float, phi: float, prm: np.ndarray, mem: int = 0):
    """One controller's inputs from the image features, for tests and plots (Eqs. 1, 10).

    Parameters
    ----------
    ctrl : int
        Index into :data:`CONTROLLER_NAMES`.
    p, q, phi : float
        The end point ahead of and to the right of the robot [m], the heading [rad].
    prm : numpy.ndarray
        From :func:`parameters`.
    mem : int
        The lane's memory (0 at the start).

    Returns
    -------
    tuple
        ``(s, omega, mem)`` after the common scaling.
    """
    return inputs_kernel()(int(ctrl), float(p), float(q), float(phi), prm, int(mem), True)
