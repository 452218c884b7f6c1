"""The Lyapunov design, Eqs. (12)-(16): identities, assumptions and bounds."""

from __future__ import annotations

import math

import sympy as sp
from conftest import positives, reals
from hypothesis import given

from linetrack_analysis.paper.forms import printed
from linetrack_analysis.symbolic import lyapunov
from linetrack_analysis.symbolic.symbols import K1, K2, K3, V, c1, c3, f, h, s

_ARGS = (c1, c3, K1, K2, K3, f, h, s)
_loop = sp.lambdify(_ARGS, list(lyapunov.closed_loop()), "math")
_law = sp.lambdify(_ARGS, lyapunov.control_law(), "math")


def test_eq13_equals_printed_with_c2_read_as_c1():
    eq13 = printed("13").printed.rhs.subs(sp.Symbol("c2", real=True), c1)
    assert sp.expand(lyapunov.lyapunov_derivative() - eq13) == 0


def test_eq13_as_printed_is_not_the_derivative():
    assert sp.expand(lyapunov.lyapunov_derivative() - printed("13").printed.rhs) != 0


def test_control_law_is_printed_eq14():
    assert sp.simplify(lyapunov.control_law() - printed("14").printed.rhs) == 0


def test_law_turns_eq13_into_eq15():
    assert lyapunov.closed_loop_lyapunov_derivative() == -K2 * c1**2


def test_limit_eq16():
    assert sp.simplify(lyapunov.limit_on_c1_zero() - printed("16").printed.rhs) == 0
    assert lyapunov.invariant_set_on_c1_zero() == [0]


def test_denominator_is_bounded_below_by_k1():
    diff = sp.expand(lyapunov.control_denominator() - K1)
    pos = {sym: sp.Symbol(sym.name, positive=True) for sym in (K1, K3)}
    assert diff.xreplace(pos).is_nonnegative


def test_assumptions_named():
    names = [a.name for a in lyapunov.ASSUMPTIONS]
    assert {"domain", "positive gains", "denominator", "moving", "invariance"} <= set(names)


@given(reals, reals, positives, positives, positives, positives, positives, reals)
def test_closed_loop_vdot_is_minus_k2_c1_squared(a, b, k1, k2, k3, ff, hh, ss):
    d1, d3 = _loop(a, b, k1, k2, k3, ff, hh, ss)
    vdot = k1 * a * d1 + k3 * b * d3
    assert math.isclose(vdot, -k2 * a * a, rel_tol=1e-8, abs_tol=1e-9 * (1 + k2 * a * a))


@given(reals, reals, positives, positives, positives, positives, positives, reals)
def test_control_law_is_finite_everywhere(a, b, k1, k2, k3, ff, hh, ss):
    assert math.isfinite(_law(a, b, k1, k2, k3, ff, hh, ss))


@given(reals, reals, positives, positives)
def test_heading_and_lateral_bounds_hold_at_the_start(a, b, k1, k3):
    v0 = 0.5 * k1 * a * a + 0.5 * k3 * b * b
    theta_max = float(lyapunov.heading_bound(V).subs({V: v0, K1: k1}))
    assert abs(math.atan(a)) <= theta_max + 1e-12 < math.pi / 2 + 1e-12
    y_max = float(lyapunov.lateral_bound(V).subs({V: v0, K3: k3, f: 1, h: 1}))
    assert abs(b) / math.sqrt(1 + a * a) <= y_max + 1e-12
