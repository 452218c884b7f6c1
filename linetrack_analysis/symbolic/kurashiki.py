r"""Kurashiki's sign expression, Eq. (7), against the projection's Eq. (5).

Eq. (7) writes the lateral offset as the distance of the image line from the
image centre, scaled by :math:`h/f`, with the sign of :math:`c_3 c_1`:

.. math:: y = \sqrt{u_3^2 + v_3^2}\ \mathrm{sign}(c_3 c_1)\ \frac{h}{f}.

The projection gives (Eqs. 3-5 on :math:`|\theta| < \pi/2`)
:math:`y = -c_3 h / (f\sqrt{1 + c_1^2})`, and the nearest point (Eqs. 8-9)
gives :math:`\sqrt{u_3^2 + v_3^2} = |c_3| / \sqrt{1 + c_1^2}`, so the sign that
makes a formula of the form (7) right everywhere is
:math:`-\mathrm{sign}(c_3)` (:func:`corrected_sign_factor`). Eq. (7)'s
:math:`\mathrm{sign}(c_3 c_1) = \mathrm{sign}(c_1)\,\mathrm{sign}(c_3)` equals it
exactly when :math:`c_1 < 0` (heading :math:`\theta > 0`) or :math:`c_3 = 0`
(the robot on the line); it has the wrong sign for :math:`c_1 > 0,\ c_3 \ne 0`
(the paper's Fig. 2) and gives 0 for :math:`c_1 = 0,\ c_3 \ne 0`.

So Eq. (5) is recovered from Eq. (7) in the case split :math:`c_1 < 0`, where
:math:`\mathrm{sign}(c_3 c_1) = -\mathrm{sign}(c_3)` and
:math:`\sqrt{u_3^2+v_3^2}\,\mathrm{sign}(c_3 c_1) = -c_3\cos\theta`: Eq. (4),
hence Eq. (5). The other case, :math:`c_1 > 0`, gives :math:`+c_3\cos\theta\,h/f`,
the negative of Eq. (4); with the mirrored image axes
(:mod:`.geometry`) the roles of the two half-planes swap, so no image-axis
convention makes Eq. (7) right on both (:func:`conventions_for_eq7`).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .geometry import (
    CONVENTIONS,
    PAPER_CONVENTION,
    CameraConvention,
    lateral_offset_from_image,
    line_coefficients,
    nearest_point,
)
from .regions import SignRegion, region_condition, sign_regions
from .symbols import c1, c3, f, h, theta, u3, v3, y

__all__ = [
    "SignAnalysis",
    "analyse_sign_formula",
    "conventions_for_eq7",
    "corrected_relation",
    "corrected_sign_factor",
    "distance_to_line",
    "recovery_case_split",
]


def distance_to_line() -> sp.Expr:
    r"""The image distance from the centre to the line, :math:`\sqrt{u_3^2 + v_3^2}` (Eqs. 8-9).

    Returns
    -------
    sympy.Expr
        :math:`|c_3| / \sqrt{c_1^2 + 1}`.
    """
    u_3, v_3 = nearest_point()
    return sp.simplify(sp.sqrt(u_3**2 + v_3**2))


def corrected_sign_factor(convention: CameraConvention = PAPER_CONVENTION) -> sp.Expr:
    r"""The sign :math:`\sigma` with :math:`y = \sqrt{u_3^2 + v_3^2}\,\sigma\,h/f` everywhere (Eq. 7 corrected).

    Parameters
    ----------
    convention : CameraConvention
        Image-axis orientation.

    Returns
    -------
    sympy.Expr
        The sign of the projection's ``y`` (Eqs. 3-5), since the distance
        is non-negative; ``-sign(c3)`` for the paper's convention.
    """
    # The distance is >= 0 (zero only with y), so the factor is the sign of the true y.
    if not distance_to_line().is_nonnegative:
        raise ArithmeticError(
            f"sympy cannot show that the distance {distance_to_line()} is non-negative"
        )
    return sp.sign(lateral_offset_from_image(convention))


def corrected_relation(convention: CameraConvention = PAPER_CONVENTION) -> sp.Equality:
    r"""Eq. (7) with the sign that makes it agree with Eq. (5) everywhere.

    Parameters
    ----------
    convention : CameraConvention
        Image-axis orientation.

    Returns
    -------
    sympy.Equality
        ``Eq(y, sqrt(u3**2 + v3**2) * sigma * h / f)`` with
        :math:`\sigma` from :func:`corrected_sign_factor`.
    """
    return sp.Eq(y, sp.sqrt(u3**2 + v3**2) * corrected_sign_factor(convention) * h / f)


@dataclass(frozen=True)
class SignAnalysis:
    """Where a sign formula of the form (7) agrees with the projection.

    Attributes
    ----------
    regions : list of SignRegion
        Agreement in each sign cell of ``(c1, c3)``.
    agrees_when : sympy.Basic
        The condition for agreement (``sympy.true`` if everywhere).
    differs_when : sympy.Basic
        Its complement, as a condition.
    """

    regions: list[SignRegion]
    agrees_when: sp.Basic
    differs_when: sp.Basic


def analyse_sign_formula(
    formula: sp.Expr, convention: CameraConvention = PAPER_CONVENTION
) -> SignAnalysis:
    r"""Compare ``y = formula`` with the projection's ``y`` in every sign cell of ``(c1, c3)``.

    Parameters
    ----------
    formula : sympy.Expr
        A right-hand side for ``y`` in terms of ``u3, v3, c1, c3, f, h``,
        e.g. Eq. (7)'s.
    convention : CameraConvention
        Image-axis orientation that defines the true ``y`` (Eqs. 3-5).

    Returns
    -------
    SignAnalysis
        The cells, and the conditions where it agrees and differs.
    """
    u_3, v_3 = nearest_point()
    residual = formula.subs({u3: u_3, v3: v_3}) - lateral_offset_from_image(convention)
    variables = (c1, c3)
    regions = sign_regions(residual, variables)
    return SignAnalysis(
        regions=regions,
        agrees_when=region_condition(regions, variables, vanishing=True),
        differs_when=region_condition(regions, variables, vanishing=False),
    )


def recovery_case_split(formula: sp.Expr) -> dict[str, sp.Expr]:
    r"""What ``formula`` (Eq. 7's right-hand side) reduces to in each case of :math:`\mathrm{sign}(c_1)`.

    Parameters
    ----------
    formula : sympy.Expr
        A right-hand side for ``y`` in ``u3, v3, c1, c3, f, h``.

    Returns
    -------
    dict
        ``{"c1 < 0": ..., "c1 > 0": ...}``: the formula with
        :math:`\mathrm{sign}(c_1)` fixed, written in ``c3, theta``
        (:math:`\sqrt{1 + c_1^2} = 1/\cos\theta`). For Eq. (7) the first is
        :math:`-c_3\cos\theta\,h/f`, Eq. (4); the second its negative.
    """
    u_3, v_3 = nearest_point()
    out = {}
    for label, sig in (("c1 < 0", -1), ("c1 > 0", 1)):
        p = sp.Symbol("p", positive=True)
        expr = formula.subs({u3: u_3, v3: v_3}).subs(c1, sig * p)
        expr = sp.simplify(expr.rewrite(sp.Abs))
        # sign(c3)*Abs(c3) = c3 for real c3
        expr = sp.simplify(expr.subs(sp.sign(c3), c3 / sp.Abs(c3)))
        expr = expr.subs(p, sp.tan(sig * -theta)).subs(
            sp.sqrt(sp.tan(theta) ** 2 + 1), 1 / sp.cos(theta)
        )
        out[label] = sp.simplify(expr)
    return out


def conventions_for_eq7(formula: sp.Expr) -> list[tuple[CameraConvention, sp.Basic]]:
    """Where Eq. (7) agrees, under each convention with a valid line image.

    Parameters
    ----------
    formula : sympy.Expr
        Eq. (7)'s right-hand side.

    Returns
    -------
    list of tuple
        ``(convention, agrees_when)`` for each convention whose image line is
        not parallel to the v axis at ``theta = 0`` (Eq. 2's assumption).
    """
    rows = []
    for conv in CONVENTIONS:
        if sp.simplify(line_coefficients(conv)[1].subs(theta, 0)) == 0:
            continue
        rows.append((conv, analyse_sign_formula(formula, conv).agrees_when))
    return rows
