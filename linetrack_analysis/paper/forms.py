r"""The paper's equations (1)-(16), typed once, as printed, typos included.

Each :class:`PrintedEquation` holds the printed form as a sympy object (built
unevaluated where sympy would otherwise reorder it) and the printed LaTeX,
copied from the paper. These are only ever *compared* with what the toolkit
derives (:mod:`.verification`); nothing is computed from them.

Where the printed form has a misprint whose intended form is evident,
``intended`` holds the substitution that corrects it, typed here once too:
the verification checks that the corrected form agrees with the derivation
before calling the difference a ``typo``.

The paper: "Trajectory Tracking Control for Nonholonomic Mobile Robots by an
Image-Based Approach" (``shared/paper.md``); Eq. (7) quotes Kurashiki et al.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import sympy as sp

from ..symbolic.symbols import (
    K1,
    K2,
    K3,
    V,
    a1,
    a2,
    a3,
    c1,
    c2,
    c3,
    dc1_dt,
    dc3_dt,
    dtheta_dt,
    dV_dt,
    dx_dt,
    dy_dt,
    f,
    h,
    omega,
    s,
    theta,
    u,
    u1,
    u2,
    u3,
    v,
    v1,
    v2,
    v3,
    y,
)

__all__ = ["PRINTED", "PrintedEquation", "printed"]


@dataclass(frozen=True)
class PrintedEquation:
    """One equation of the paper as printed.

    Attributes
    ----------
    id : str
        The equation number, ``"1"`` to ``"16"``.
    title : str
        What it states, in a few words.
    printed : sympy.Equality
        The printed form over :mod:`.symbols`.
    latex : str
        The printed LaTeX, as in the paper.
    intended : Mapping
        A substitution correcting a misprint (empty if none).
    printed_conditions : str
        Side conditions printed with it (e.g. a range of ``theta``).
    """

    id: str
    title: str
    printed: sp.Equality
    latex: str
    intended: Mapping[sp.Symbol, sp.Expr] = field(default_factory=dict)
    printed_conditions: str = ""


def _eq(lhs: sp.Basic, rhs: sp.Basic) -> sp.Equality:
    return sp.Eq(lhs, rhs, evaluate=False)


PRINTED: tuple[PrintedEquation, ...] = (
    PrintedEquation(
        "1",
        "image of a straight line",
        _eq(a1 * u + a2 * v + a3, 0),
        r"a_1 u + a_2 v + a_3 = 0",
    ),
    PrintedEquation(
        "2",
        "line normalised by a2",
        _eq(c1 * u + v + c3, 0),
        r"c_1 u + v + c_3 = 0, \left(c_1 = \frac{a_1}{a_2}, c_3 = \frac{a_3}{a_2}\right)",
        printed_conditions="c1 = a1/a2, c3 = a3/a2, a2 != 0",
    ),
    PrintedEquation(
        "3",
        "gradient coefficient and heading",
        _eq(c1, -sp.tan(theta)),
        r"c_1 = -\tan\theta, \left(-\frac{\pi}{2} < \theta < \frac{\pi}{2}\right)",
        printed_conditions="-pi/2 < theta < pi/2",
    ),
    PrintedEquation(
        "4",
        "lateral offset from the intercept",
        _eq(y, -c3 * sp.cos(theta) * h / f),
        r"y = -c_3 \cos \theta \cdot \frac{h}{f}",
    ),
    PrintedEquation(
        "5",
        "intercept from the lateral offset",
        _eq(c3, -1 / sp.cos(theta) * y * f / h),
        r"c_3 = -\frac{1}{\cos\theta} \cdot \frac{yf}{h}",
    ),
    PrintedEquation(
        "6",
        "two-point observation of (c1, c3)",
        _eq(
            sp.Matrix([c1, c3]),
            sp.Matrix([v1 - v2, -u2 * v1 + u1 * v2]) / (u2 - u1),
        ),
        r"\begin{bmatrix} c_1 \\ c_3 \end{bmatrix} = \frac{1}{u_2 - u_1} "
        r"\begin{bmatrix} v_1 - v_2 \\ -u_2 v_1 + u_1 v_2 \end{bmatrix}",
        printed_conditions="u2 - u1 != 0",
    ),
    PrintedEquation(
        "7",
        "Kurashiki's signed offset",
        _eq(y, sp.sqrt(u3**2 + v3**2) * sp.sign(c3 * c1) * h / f),
        r"y = \sqrt{u_3^2 + v_3^2} \cdot \operatorname{sign}(c_3 c_1) \cdot \frac{h}{f}",
    ),
    PrintedEquation(
        "8",
        "nearest point, v coordinate",
        _eq(v3, -c3 / (c1**2 + 1)),
        r"v_3 = -\frac{c_3}{c_1^2 + 1}",
    ),
    PrintedEquation(
        "9",
        "nearest point, u coordinate",
        _eq(u3, -c1 * c3 / (c1**2 + 1)),
        r"u_3 = -\frac{c_1 c_3}{c_1^2 + 1}",
    ),
    PrintedEquation(
        "10",
        "unicycle kinematics",
        _eq(
            sp.Matrix([dx_dt, dy_dt, dtheta_dt]),
            sp.Matrix([[sp.cos(theta), 0], [sp.sin(theta), 0], [0, 1]]) * sp.Matrix([s, omega]),
        ),
        r"\frac{d}{dt} \begin{bmatrix} x\\ y\\ \theta \end{bmatrix} = \begin{bmatrix} "
        r"\cos\theta & 0\\ \sin\theta & 0\\ 0 & 1 \end{bmatrix} "
        r"\begin{bmatrix} s\\ \omega \end{bmatrix}",
        printed_conditions="s = sqrt(dx/dt^2 + dy/dt^2), omega = dtheta/dt",
    ),
    PrintedEquation(
        "11",
        "image dynamics",
        _eq(
            sp.Matrix([dc1_dt, dc3_dt]),
            f * s / h * sp.Matrix([0, c1]) - sp.Matrix([c1**2 + 1, c1 * c3]) * omega,
        ),
        r"\frac{d}{dt} \begin{bmatrix} c_1 \\ c_3 \end{bmatrix} = \frac{fs}{h} "
        r"\begin{bmatrix} 0 \\ c_1 \end{bmatrix} - \begin{bmatrix} c_1^2 + 1 \\ c_1 c_3 "
        r"\end{bmatrix} \omega",
    ),
    PrintedEquation(
        "12",
        "Lyapunov function",
        _eq(V, K1 / 2 * c1**2 + K3 / 2 * c3**2),
        r"V = \frac{K_1}{2}c_1^2 + \frac{K_3}{2}c_3^2",
        printed_conditions="K1 > 0, K3 > 0",
    ),
    PrintedEquation(
        "13",
        "its time derivative",
        _eq(dV_dt, f * s / h * K3 * c1 * c3 - c1 * (K1 * (c2**2 + 1) + K3 * c3**2) * omega),
        r"\frac{dV}{dt} = \frac{fs}{h} K_3 c_1 c_3 - c_1 \{ K_1 (c_2^2 + 1) + K_3 c_3^2 \} \omega",
        intended={c2: c1},
    ),
    PrintedEquation(
        "14",
        "control law",
        _eq(omega, (K1 * (c1**2 + 1) + K3 * c3**2) ** -1 * (f * s / h * K3 * c3 + K2 * c1)),
        r"\omega = \{K_1(c_1^2 + 1) + K_3c_3^2\}^{-1} \left(\frac{fs}{h}K_3c_3 + K_2c_1\right)",
        printed_conditions="K2 > 0",
    ),
    PrintedEquation(
        "15",
        "closed-loop dV/dt",
        _eq(dV_dt, -K2 * c1**2),
        r"\frac{dV}{dt} = -K_2 c_1^2 \le 0",
        printed_conditions="-K2 c1^2 <= 0",
    ),
    PrintedEquation(
        "16",
        "limit of dc1/dt once c1 -> 0",
        _eq(dc1_dt, -((K1 + K3 * c3**2) ** -1) * f * s / h * K3 * c3),
        r"\lim_{t \to \infty} \dot{c_1} = -\lim_{t \to \infty} (K_1 + K_3 c_3^2)^{-1} "
        r"\frac{fs}{h} K_3 c_3 = 0",
        printed_conditions="evaluated on c1 = 0 (t -> infinity); the limit is 0",
    ),
)

_BY_ID = {eq.id: eq for eq in PRINTED}


def printed(eq_id: str) -> PrintedEquation:
    """The printed equation with number ``eq_id``.

    Parameters
    ----------
    eq_id : str
        ``"1"`` to ``"16"``.

    Returns
    -------
    PrintedEquation
        The record (Eqs. 1-16 of the paper).

    Raises
    ------
    KeyError
        For an unknown number, naming it.
    """
    try:
        return _BY_ID[eq_id]
    except KeyError:
        raise KeyError(f"no equation {eq_id!r} in the paper (1-16)") from None
