"""Study 4, sampling and delay: the linearised loop closed once per camera frame, with latency.

python-control discretises the linearised plant of Eq. (11) (zero-order hold,
:func:`..numeric.linearization.feedback_form`) and the law (14) is applied
from a buffer of whole frames. This gives the largest stable delay and the
lowest stable frame rate as functions of the gains, then checked on the
nonlinear sampled loop (:func:`.sampled.simulate_sampled`) just inside and
just outside each margin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..defaults import get_default
from ..numeric import linearization, metrics
from ..numeric.scenario import Scenario
from ..numeric.status import Status
from ..records import Record
from .config import RobustnessConfig
from .sampled import SampledRun, simulate_sampled

__all__ = [
    "DelayMargins",
    "SampledFigures",
    "SamplingStudy",
    "discrete_loop",
    "max_stable_delay",
    "min_stable_frame_rate",
    "sampled_figures",
    "sampling_analysis",
    "stable_sampled",
]


def discrete_loop(sc: Scenario, period: float, delay: int):
    """The linearised Eqs. (11) + (14) sampled at ``period`` with ``delay`` frames of latency.

    Parameters
    ----------
    sc : Scenario
        Gains, ``f``, ``h``, ``s``.
    period : float
        The frame period [s].
    delay : int
        Frames between a measurement and the input computed from it.

    Returns
    -------
    control.StateSpace
        The autonomous discrete loop on ``(c1, c3, buffered inputs)``.
    """
    import control as ct

    A0, B, K = linearization.feedback_matrices((sc.K1, sc.K2, sc.K3, sc.f, sc.h, sc.s))
    plant = ct.sample_system(ct.ss(A0, B, np.eye(2), np.zeros((2, 1))), period, method="zoh")
    Ad, Bd = np.asarray(plant.A), np.asarray(plant.B)
    n = 2 + delay
    M = np.zeros((n, n))
    M[:2, :2] = Ad
    if delay == 0:
        M[:2, :2] = Ad + Bd @ K  # omega = K c, held over the frame
    else:
        M[:2, 2:3] = Bd  # the oldest buffered input acts now
        for i in range(2, n - 1):
            M[i, i + 1] = 1.0
        M[n - 1, :2] = K[0]
    return ct.ss(M, np.zeros((n, 1)), np.eye(n), np.zeros((n, 1)), period)


def stable_sampled(sc: Scenario, period: float, delay: int) -> bool:
    """Whether the sampled, delayed, linearised Eqs. (11) + (14) is asymptotically stable.

    Parameters
    ----------
    sc : Scenario
        The loop.
    period : float
        The frame period [s].
    delay : int
        Latency in frames.

    Returns
    -------
    bool
        Every pole of :func:`discrete_loop` strictly inside the unit circle.
    """
    import control as ct

    return bool(np.max(np.abs(ct.poles(discrete_loop(sc, period, delay)))) < 1.0)


def max_stable_delay(sc: Scenario, frame_rate: float) -> int | None:
    """The largest whole-frame latency the linearised sampled Eqs. (11) + (14) tolerates.

    Parameters
    ----------
    sc : Scenario
        The loop.
    frame_rate : float
        Frames per second.

    Returns
    -------
    int or None
        Frames (searched up to ``robustness.max_delay_frames``); None when the
        loop is unstable even without delay.
    """
    period = 1.0 / frame_rate
    if not stable_sampled(sc, period, 0):
        return None
    d = 0
    while d < get_default("robustness.max_delay_frames") and stable_sampled(sc, period, d + 1):
        d += 1
    return d


def min_stable_frame_rate(sc: Scenario) -> float | None:
    """The lowest frame rate at which the linearised sampled Eqs. (11) + (14) is stable (no delay).

    Parameters
    ----------
    sc : Scenario
        The loop.

    Returns
    -------
    float or None
        Frames per second, by bisection (in log) within
        ``robustness.frame_rate_bracket``; None if even its top is unstable.
    """
    lo, hi = get_default("robustness.frame_rate_bracket")
    if not stable_sampled(sc, 1 / hi, 0):
        return None
    for _ in range(get_default("robustness.frame_rate_bisections")):
        mid = math.sqrt(lo * hi)
        if stable_sampled(sc, 1 / mid, 0):
            hi = mid
        else:
            lo = mid
    return hi


@dataclass(frozen=True)
class SampledFigures(Record):
    """How a run of the sampled loop went (Eqs. 6, 10, 14 at the frame rate).

    Attributes
    ----------
    converged : bool
        ``ok`` and settled into the band within the record.
    settling_time : float or None
        Entry into the band for good; None if not settled.
    final_abs_y : float or None
        ``|y|`` at the last frame; None if the run did not reach its end.
    status : Status
        How the run ended.
    """

    converged: bool
    settling_time: float | None
    final_abs_y: float | None
    status: Status


def sampled_figures(run: SampledRun, sc: Scenario) -> SampledFigures:
    """Settling and the final offset of a sampled run (Eqs. 6, 10, 14).

    Parameters
    ----------
    run : SampledRun
        From :func:`.sampled.simulate_sampled`.
    sc : Scenario
        The settling band.

    Returns
    -------
    SampledFigures
        The figures.
    """
    if run.status != Status.OK or run.frames < 2:
        return SampledFigures(False, None, None, run.status)
    settle = metrics.settling_time(run.t, run.c.T, sc.settle_fraction)
    return SampledFigures(settle is not None, settle, float(abs(run.q[-1, 1])), Status.OK)


@dataclass(frozen=True)
class DelayMargins(Record):
    """The sampling margins of one value of ``K2`` (linearised Eqs. 11 + 14).

    Attributes
    ----------
    K2 : float
        The gain.
    max_stable_delay_frames : int or None
        Largest stable latency [frames]; None if unstable without delay.
    max_stable_delay_s : float or None
        The same in seconds at the config's frame rate.
    min_stable_frame_rate : float or None
        Lowest stable frame rate without delay; None if none in the bracket.
    undefined : dict
        Why each None field is undefined.
    """

    K2: float
    max_stable_delay_frames: int | None
    max_stable_delay_s: float | None
    min_stable_frame_rate: float | None
    undefined: dict[str, str]


@dataclass(frozen=True)
class SamplingStudy(Record):
    """The sampling and delay study (Eqs. 6, 10, 11, 14 sampled).

    Attributes
    ----------
    frame_rate : float
        The config's frame rate.
    margins : DelayMargins
        At the scenario's own gains.
    by_K2 : tuple of DelayMargins
        For each ``K2`` of ``delay_K2`` and the scenario's.
    nonlinear_at_max_delay : SampledFigures
        The nonlinear sampled loop with the largest stable delay.
    nonlinear_one_frame_more : SampledFigures
        With one frame more.
    frame_rate_factor : float
        The factor of the two runs around the lowest stable frame rate.
    nonlinear_faster : SampledFigures or None
        At ``min_stable_frame_rate * frame_rate_factor``, no delay.
    nonlinear_slower : SampledFigures or None
        At ``min_stable_frame_rate / frame_rate_factor``, no delay.
    """

    frame_rate: float
    margins: DelayMargins
    by_K2: tuple[DelayMargins, ...]
    nonlinear_at_max_delay: SampledFigures
    nonlinear_one_frame_more: SampledFigures
    frame_rate_factor: float
    nonlinear_faster: SampledFigures | None
    nonlinear_slower: SampledFigures | None

    def plot(self):
        """Largest stable delay and lowest stable frame rate against ``K2`` (Eqs. 11 + 14 sampled).

        Returns
        -------
        matplotlib.figure.Figure
            Two panels.
        """
        from matplotlib.figure import Figure

        fig = Figure(figsize=(10, 3.6), layout="constrained")
        a1, a2 = fig.subplots(1, 2)
        k2 = [r.K2 for r in self.by_K2]
        delays = [
            np.nan if r.max_stable_delay_frames is None else r.max_stable_delay_frames
            for r in self.by_K2
        ]
        a1.semilogx(k2, delays, "o-")
        a1.set(
            xlabel="K2",
            ylabel="frames (gaps: unstable even without delay)",
            title=f"Largest stable delay at {self.frame_rate:g} fps",
        )
        rates = [
            np.nan if r.min_stable_frame_rate is None else r.min_stable_frame_rate
            for r in self.by_K2
        ]
        a2.loglog(k2, rates, "o-")
        a2.set(xlabel="K2", ylabel="frames per second", title="Lowest stable frame rate (no delay)")
        return fig


def _margins(sc: Scenario, frame_rate: float) -> DelayMargins:
    dmax = max_stable_delay(sc, frame_rate)
    rate = min_stable_frame_rate(sc)
    why = {}
    if dmax is None:
        reason = f"the sampled loop is unstable at {frame_rate:g} fps even without delay"
        why |= {"max_stable_delay_frames": reason, "max_stable_delay_s": reason}
    if rate is None:
        top = get_default("robustness.frame_rate_bracket")[1]
        why["min_stable_frame_rate"] = f"unstable at every frame rate up to {top:g} fps"
    return DelayMargins(
        K2=sc.K2,
        max_stable_delay_frames=dmax,
        max_stable_delay_s=None if dmax is None else dmax / frame_rate,
        min_stable_frame_rate=rate,
        undefined=why,
    )


def sampling_analysis(sc: Scenario, cfg: RobustnessConfig) -> SamplingStudy:
    """Largest stable delay and lowest stable frame rate of the sampled, linearised Eqs. (11) + (14).

    Parameters
    ----------
    sc : Scenario
        The loop.
    cfg : RobustnessConfig
        The frame rate and the ``K2`` values of the delay study.

    Returns
    -------
    SamplingStudy
        The margins at the scenario's gains and for each ``K2``, and the
        nonlinear loop just inside and outside the delay margin and around
        the lowest stable frame rate.
    """
    fps = cfg.frame_rate
    by_k2 = tuple(_margins(replace(sc, K2=k2), fps) for k2 in sorted({*cfg.delay_K2, sc.K2}))
    own = next(m for m in by_k2 if m.K2 == sc.K2)
    dmax = own.max_stable_delay_frames
    inside = sampled_figures(simulate_sampled(sc, fps, dmax or 0), sc)
    outside = sampled_figures(simulate_sampled(sc, fps, (-1 if dmax is None else dmax) + 1), sc)
    factor = get_default("robustness.frame_rate_factor")
    fr = own.min_stable_frame_rate
    faster = slower = None
    if fr is not None:
        faster = sampled_figures(simulate_sampled(sc, fr * factor, 0), sc)
        slower = sampled_figures(simulate_sampled(sc, fr / factor, 0), sc)
    return SamplingStudy(
        frame_rate=fps,
        margins=own,
        by_K2=by_k2,
        nonlinear_at_max_delay=inside,
        nonlinear_one_frame_more=outside,
        frame_rate_factor=factor,
        nonlinear_faster=faster,
        nonlinear_slower=slower,
    )
