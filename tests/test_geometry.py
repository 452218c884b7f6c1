"""Projection geometry, Eqs. (1)-(6), (8)-(9): symbolic identities and numeric properties."""

from __future__ import annotations

import math

import numpy as np
import sympy as sp
from conftest import close, headings, positives, reals
from hypothesis import assume, given

from linetrack_analysis.paper.forms import printed
from linetrack_analysis.symbolic import geometry
from linetrack_analysis.symbolic.symbols import c1, c3, f, h, lam, theta, u, v, x, y

_POSE = (x, y, theta, f, h)
_project = sp.lambdify(
    (*_POSE, lam), list(geometry.project_floor_point(lam, sp.Integer(0))), "math"
)
_coeffs = sp.lambdify(_POSE, list(geometry.normalised_line()), "math")
_two_point = sp.lambdify(
    sp.symbols("u1 v1 u2 v2", real=True), list(geometry.two_point_observation()), "math"
)


def test_paper_convention_reproduces_eq3_and_eq5_symbolically():
    k1, k3 = geometry.normalised_line()
    assert sp.simplify(k1 - printed("3").printed.rhs) == 0
    assert sp.simplify(k3 - printed("5").printed.rhs) == 0


def test_exactly_one_convention_reproduces_both():
    table = geometry.convention_table()
    assert len(table) == 8
    both = [r.convention for r in table if r.reproduces_eq3 and r.reproduces_eq5]
    assert both == [geometry.PAPER_CONVENTION]
    # half the conventions put the line parallel to v at theta = 0: outside Eq. (2)
    assert sum(not r.line_valid for r in table) == 4


def test_mirrored_image_flips_the_gradient_sign():
    mirrored = geometry.CameraConvention(0, True)
    k1, _ = geometry.normalised_line(mirrored)
    assert sp.simplify(k1 - sp.tan(theta)) == 0


def test_eq4_is_eq5_solved_for_y():
    eq4 = geometry.lateral_offset_relation()
    assert sp.simplify(eq4.rhs - printed("4").printed.rhs) == 0


def test_lateral_offset_from_image_inverts_the_projection():
    k1, k3 = geometry.normalised_line()
    y_img = geometry.lateral_offset_from_image().subs({c1: k1, c3: k3})
    for th in (-1.2, -0.3, 0.0, 0.7, 1.4):
        assert abs(float((y_img - y).subs({theta: th, y: 0.8, f: 1.3, h: 0.6}))) < 1e-12


@given(headings, reals, reals, positives, positives, reals)
def test_projected_floor_points_lie_on_the_derived_line(th, xx, yy, ff, hh, lm):
    """Every image of a floor-line point satisfies c1*u + v + c3 = 0 (Eq. 2)."""
    uu, vv = _project(xx, yy, th, ff, hh, lm)
    k1, k3 = _coeffs(xx, yy, th, ff, hh)
    scale = 1 + abs(uu) + abs(vv) + abs(k3)
    assert abs(k1 * uu + vv + k3) <= 1e-9 * scale


@given(headings, reals, reals, positives, positives, reals, reals)
def test_two_point_observation_recovers_the_coefficients(th, xx, yy, ff, hh, la, lb):
    """Eq. (6) applied to two projected floor points gives the pose's (c1, c3)."""
    assume(abs(la - lb) > 1e-2)
    ua, va = _project(xx, yy, th, ff, hh, la)
    ub, vb = _project(xx, yy, th, ff, hh, lb)
    k1, k3 = _coeffs(xx, yy, th, ff, hh)
    got1, got3 = _two_point(ua, va, ub, vb)
    assert close(got1, k1, 1e-7) and close(got3, k3, 1e-7)


@given(reals, reals)
def test_nearest_point_is_on_the_line_and_closest(k1, k3):
    u3, v3 = (float(e.subs({c1: k1, c3: k3})) for e in geometry.nearest_point())
    assert abs(k1 * u3 + v3 + k3) < 1e-9 * (1 + abs(k3))
    # any other point of the line is at least as far from the image centre
    for du in (-1.0, -0.1, 0.1, 1.0):
        uu = u3 + du
        vv = -k1 * uu - k3
        assert uu**2 + vv**2 >= u3**2 + v3**2 - 1e-12


def test_line_image_is_eq1_with_derived_coefficients():
    eq = geometry.line_image()
    pu, pv = geometry.project_floor_point(lam, sp.Integer(0))
    assert sp.simplify(eq.lhs.subs({u: pu, v: pv})) == 0


def test_two_point_observation_matches_the_printed_form_symbolically():
    derived = geometry.two_point_observation()
    printed6 = printed("6").printed.rhs
    assert (derived - sp.Matrix(printed6)).applyfunc(sp.simplify) == sp.zeros(2, 1)


def test_two_point_observation_needs_distinct_points():
    p = sp.Matrix([1, 2])
    result = geometry.line_through_points(p, p)
    assert any(e.has(sp.nan, sp.zoo) or e is sp.nan for e in result)


def test_camera_axes_are_orthonormal_and_right_handed():
    for conv in geometry.CONVENTIONS:
        ex, ey, ez = geometry.camera_axes(conv)
        gram = sp.Matrix.hstack(ex, ey, ez)
        assert (gram.T * gram).applyfunc(sp.simplify) == sp.eye(3)
        det = sp.simplify(gram.det())
        assert det == (-1 if conv.mirrored else 1)


def test_convention_rejects_bad_turns():
    import pytest

    with pytest.raises(ValueError, match="quarter_turns"):
        geometry.CameraConvention(4, False)


def test_projection_is_a_pinhole_numerically():
    """A floor point straight ahead at distance d projects to u = f d / h, v = 0."""
    d, ff, hh, th = 0.7, 2.0, 1.5, 0.4
    px, py = d * math.cos(th), d * math.sin(th)
    expr = geometry.project_floor_point(sp.Float(px), sp.Float(py))
    uu, vv = (float(e.subs({x: 0, y: 0, theta: th, f: ff, h: hh})) for e in expr)
    np.testing.assert_allclose([uu, vv], [ff * d / hh, 0.0], atol=1e-12)
