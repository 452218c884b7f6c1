r"""Gain, phase and delay margins of the loop broken at :math:`\omega` (Eqs. 11 + 14 linearised).

The linearised plant of Eq. (11) is :math:`\dot c = A_0 c + B\,\omega` and the
linearised law (14) is :math:`\omega = K c`
(:func:`.linearization.feedback_matrices`). Broken at the input, the loop
transfer function in python-control's negative-feedback convention is
:math:`L(s) = -K (sI - A_0)^{-1} B`. Its margins come from
``control.stability_margins``: the gain margin, the phase margin at the gain
crossover :math:`\omega_{gc}`, and the delay margin :math:`PM/\omega_{gc}` in
seconds and in frames. With a frame rate, the plant is also sampled with a
zero-order hold, and the discrete loop's margins are given beside the
continuous ones (MATLAB's ``allmargin`` reports the same figures).

Examples
--------
>>> from linetrack_analysis.numeric.scenario import paper_scenario
>>> m = loop_margins(paper_scenario(), frame_rate=30.0)
>>> round(m.continuous.phase_margin_deg, 2), round(m.discrete.delay_margin_s, 4)
(88.41, 0.0326)
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..records import Record
from . import linearization
from .scenario import Scenario

__all__ = ["LoopMargins", "Margins", "loop_margins", "loop_transfer"]


@dataclass(frozen=True)
class Margins(Record):
    """The margins of one loop (continuous or sampled).

    Attributes
    ----------
    gain_margin : float or None
        Factor by which the loop gain can grow before the loop is unstable
        (the smallest over the phase crossovers above the static range,
        the Nyquist frequency included); None when infinite.
    phase_margin_deg : float or None
        Phase margin [deg]; None without a gain crossover.
    gain_crossover : float or None
        :math:`\\omega_{gc}` [rad/s].
    delay_margin_s : float or None
        :math:`PM/\\omega_{gc}` [s].
    delay_margin_frames : float or None
        The same in frames at the frame rate (None without one).
    undefined : dict
        Why each None field is undefined.
    """

    gain_margin: float | None
    phase_margin_deg: float | None
    gain_crossover: float | None
    delay_margin_s: float | None
    delay_margin_frames: float | None
    undefined: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class LoopMargins(Record):
    """The loop broken at omega: continuous and, with a frame rate, sampled (Eqs. 11 + 14).

    Attributes
    ----------
    frame_rate : float or None
        The camera's frame rate [1/s].
    continuous : Margins
        Of :math:`L(s)`.
    discrete : Margins or None
        Of the loop sampled with a zero-order hold at the frame rate.
    """

    frame_rate: float | None
    continuous: Margins
    discrete: Margins | None


def loop_transfer(sc: Scenario, frame_rate: float | None = None):
    """The loop transfer function broken at omega, :math:`L = -K(sI - A_0)^{-1}B` (Eqs. 11 + 14).

    Parameters
    ----------
    sc : Scenario
        Gains, ``f``, ``h``, ``s``.
    frame_rate : float, optional
        Sample the plant with a zero-order hold at this rate.

    Returns
    -------
    control.StateSpace
        Continuous, or discrete with ``dt = 1/frame_rate``.
    """
    import control as ct

    A0, B, K = linearization.feedback_matrices((sc.K1, sc.K2, sc.K3, sc.f, sc.h, sc.s))
    loop = ct.ss(A0, B, -K, np.zeros((1, 1)))
    if frame_rate is None:
        return loop
    return ct.sample_system(loop, 1.0 / frame_rate, method="zoh")


def _margins(loop, frame_rate: float | None) -> Margins:
    import control as ct

    # the plant's two integrators make the phase -180 deg as omega -> 0: not a margin, so
    # phase crossovers below a thousandth of the gain crossover are ignored
    with warnings.catch_warnings(), np.errstate(invalid="ignore", divide="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)  # s = 0: a loop without gain crossover
        _, pm, _, _, wgc, _ = ct.stability_margins(loop)
        gms, _, _, wpcs, _, _ = ct.stability_margins(loop, returnall=True)
    low = 1e-3 * float(wgc) if np.isfinite(wgc) else 0.0
    candidates = [
        float(g) for g, w in zip(np.atleast_1d(gms), np.atleast_1d(wpcs), strict=True) if w > low
    ]
    if (
        loop.isdtime()
    ):  # python-control's polynomial method misses a crossing at the Nyquist frequency
        at_nyquist = complex(loop(-1.0))
        if at_nyquist.real < 0 and abs(at_nyquist.imag) <= 1e-9 * abs(at_nyquist):
            candidates.append(1.0 / abs(at_nyquist))
    upper = [g for g in candidates if g > 1.0 and np.isfinite(g)]
    why = {}
    gain = min(upper) if upper else None
    if gain is None:
        why["gain_margin"] = "infinite: no phase crossover of -180 deg limits the loop gain"
    phase = float(pm) if np.isfinite(pm) and np.isfinite(wgc) else None
    cross = float(wgc) if phase is not None else None
    delay = math.radians(phase) / cross if phase is not None and cross > 0 else None
    if phase is None:
        for key in ("phase_margin_deg", "gain_crossover", "delay_margin_s"):
            why[key] = "the loop gain never crosses 1"
    frames = None if delay is None or frame_rate is None else delay * frame_rate
    if frames is None:
        why["delay_margin_frames"] = (
            "no frame rate given" if delay is not None else "no delay margin"
        )
    return Margins(gain, phase, cross, delay, frames, why)


def loop_margins(sc: Scenario, frame_rate: float | None = None) -> LoopMargins:
    """Gain, phase and delay margins of the loop broken at omega (Eqs. 11 + 14 linearised).

    Parameters
    ----------
    sc : Scenario
        Gains, ``f``, ``h``, ``s``.
    frame_rate : float, optional
        The camera's frame rate: adds the sampled loop and the margins in frames.

    Returns
    -------
    LoopMargins
        The continuous and the sampled loop's margins.
    """
    return LoopMargins(
        frame_rate=frame_rate,
        continuous=_margins(loop_transfer(sc), frame_rate),
        discrete=None
        if frame_rate is None
        else _margins(loop_transfer(sc, frame_rate), frame_rate),
    )
