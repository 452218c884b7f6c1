r"""The predictive reference: the least time to the settling band, with hard limits (CasADi Opti + IPOPT).

For an initial pose, a minimum-time optimal control problem over the
unicycle (Eq. 10, RK4 on ``N`` equal intervals of a free final time ``T``)
with the hard bounds ``y_min <= y <= y_max`` at the nodes and
``|omega| <= omega_max``, ending inside the settling band of the maps
(``|y| <= band_y`` and the heading within ``band_theta`` of a multiple of
``2 pi``: turning either way is tried). Its ``T`` is what any controller,
predictive or not, could achieve from that pose: the numerical reference the
controllers' settling times are measured against. (The predictive
controller run in closed loop would need one such problem per frame; on a
map of :math:`10^5` poses that is out of reach here, and the open-loop
optimum is the bound it would approach.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["MinimumTime", "minimum_time"]


@dataclass(frozen=True)
class MinimumTime:
    """The least time from one pose to the settling band.

    Attributes
    ----------
    y0, theta0 : float
        The initial pose.
    time : float or None
        The least time [s]; None where IPOPT found no feasible path.
    turns : int
        The multiple of ``2 pi`` the heading ends at (the direction turned).
    """

    y0: float
    theta0: float
    time: float | None
    turns: int


def minimum_time(
    y0: float,
    theta0: float,
    *,
    s: float,
    omega_max: float,
    y_min: float,
    y_max: float,
    band_y: float,
    band_theta: float,
    intervals: int = 40,
    guess=None,
) -> MinimumTime:
    """Solve the minimum-time problem from one pose (Eq. 10 with hard limits; Section VII).

    Parameters
    ----------
    y0, theta0 : float
        Initial offset [m] and heading [rad].
    s : float
        Speed [m/s].
    omega_max : float
        Actuator limit [rad/s].
    y_min, y_max : float
        Lateral limits [m].
    band_y, band_theta : float
        The settling band [m, rad].
    intervals : int
        RK4 intervals of the free final time.
    guess : tuple, optional
        ``(t, y, theta)`` of a run that reaches the band (a controller's), the
        warm start of the direction it turns; the other direction starts from
        a straight interpolation.

    Returns
    -------
    MinimumTime
        The least time over both directions of turning, or None if neither is feasible.
    """
    import casadi as ca

    best: tuple[float, int] | None = None
    warm_turns = None
    if guess is not None:
        tg, yg, thg = (np.asarray(a, dtype=float) for a in guess)
        warm_turns = round(float(thg[-1]) / (2 * math.pi))
    options = {0, int(math.copysign(1, theta0)) if theta0 != 0 else 0}
    if warm_turns is not None:
        options.add(warm_turns)
    starts = [(turns, False) for turns in sorted(options)]
    if warm_turns is not None:
        starts.append((warm_turns, True))  # the problem is not convex: both starts, the best wins
    for turns, warm in starts:
        goal = 2 * math.pi * turns
        opti = ca.Opti()
        X = opti.variable(2, intervals + 1)
        U = opti.variable(1, intervals)
        T = opti.variable()
        h = T / intervals

        def f(q, w):
            return ca.vertcat(s * ca.sin(q[1]), w)

        for k in range(intervals):
            q, w = X[:, k], U[0, k]
            k1 = f(q, w)
            k2 = f(q + h / 2 * k1, w)
            k3 = f(q + h / 2 * k2, w)
            k4 = f(q + h * k3, w)
            opti.subject_to(X[:, k + 1] == q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
        opti.subject_to(X[:, 0] == ca.vertcat(y0, theta0))
        opti.subject_to(opti.bounded(y_min, X[0, :], y_max))
        opti.subject_to(opti.bounded(-omega_max, U, omega_max))
        opti.subject_to(opti.bounded(-band_y, X[0, -1], band_y))
        opti.subject_to(opti.bounded(goal - band_theta, X[1, -1], goal + band_theta))
        opti.subject_to(opti.bounded(1e-3, T, 1e3))
        if warm:
            nodes = np.linspace(0.0, tg[-1], intervals + 1)
            opti.set_initial(T, float(tg[-1]))
            opti.set_initial(X[0, :], np.interp(nodes, tg, yg))
            opti.set_initial(X[1, :], np.interp(nodes, tg, thg))
            opti.set_initial(
                U,
                np.clip(
                    np.diff(np.interp(nodes, tg, thg)) / (tg[-1] / intervals), -omega_max, omega_max
                ),
            )
        else:
            span = abs(goal - theta0) / omega_max + abs(y0) / max(abs(s), 1e-9) + 1.0
            opti.set_initial(T, span)
            opti.set_initial(X[0, :], np.linspace(y0, 0.0, intervals + 1))
            opti.set_initial(X[1, :], np.linspace(theta0, goal, intervals + 1))
        opti.minimize(T)
        opti.solver(
            "ipopt",
            {"print_time": False, "expand": True},
            {"print_level": 0, "sb": "yes", "max_iter": 500},
        )
        try:
            sol = opti.solve()
        except RuntimeError:
            continue
        t_opt = float(sol.value(T))
        if best is None or t_opt < best[0]:
            best = (t_opt, turns)
    if best is None:
        return MinimumTime(float(y0), float(theta0), None, 0)
    return MinimumTime(float(y0), float(theta0), best[0], best[1])
