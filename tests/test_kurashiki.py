"""Kurashiki's Eq. (7) against Eq. (5): the region, the counterexample, the fix."""

from __future__ import annotations

import math

import sympy as sp
from conftest import reals
from hypothesis import given
from hypothesis import strategies as st

from linetrack_analysis.paper.forms import printed
from linetrack_analysis.symbolic import kurashiki
from linetrack_analysis.symbolic.symbols import c1, c3, f, h, theta, u3, v3

EQ7 = printed("7").printed.rhs
AGREES_WHEN = kurashiki.analyse_sign_formula(EQ7).agrees_when


def _eq7_numeric(k1: float, k3: float) -> float:
    u = -k1 * k3 / (k1 * k1 + 1)
    v = -k3 / (k1 * k1 + 1)
    return math.hypot(u, v) * math.copysign(1.0, k1 * k3) * (k1 * k3 != 0)


def _y_true(k1: float, k3: float) -> float:
    """y from Eq. (4) with theta from Eq. (3), f = h = 1."""
    th = -math.atan(k1)
    return -k3 * math.cos(th)


def test_corrected_sign_factor_is_minus_sign_c3():
    assert kurashiki.corrected_sign_factor() == -sp.sign(c3)


def test_region_of_agreement():
    analysis = kurashiki.analyse_sign_formula(EQ7)
    assert analysis.agrees_when == sp.Or(c1 < 0, sp.Eq(c3, 0))
    assert analysis.differs_when == sp.And(c1 >= 0, sp.Ne(c3, 0))


def test_corrected_formula_agrees_everywhere():
    analysis = kurashiki.analyse_sign_formula(kurashiki.corrected_relation().rhs)
    assert analysis.agrees_when == sp.true
    assert all(r.vanishes for r in analysis.regions)


#: Zero or clearly signed, so that products do not underflow to a false zero.
signed = st.one_of(st.just(0.0), st.floats(1e-3, 5.0), st.floats(-5.0, -1e-3))


@given(signed, signed)
def test_eq7_agrees_exactly_where_the_region_says(k1, k3):
    agrees = math.isclose(_eq7_numeric(k1, k3), _y_true(k1, k3), rel_tol=1e-9, abs_tol=0.0)
    assert agrees == bool(AGREES_WHEN.subs({c1: k1, c3: k3}))


@given(reals, reals)
def test_corrected_formula_numerically(k1, k3):
    rhs = kurashiki.corrected_relation().rhs
    u = -k1 * k3 / (k1 * k1 + 1)
    v = -k3 / (k1 * k1 + 1)
    val = float(rhs.subs({u3: u, v3: v, c3: k3, f: 1, h: 1}))
    assert math.isclose(val, _y_true(k1, k3), rel_tol=1e-12, abs_tol=1e-12)


def test_fig2_case_is_a_counterexample():
    """c1 > 0, c3 < 0 (the paper's Fig. 2): y > 0 but Eq. (7) gives y < 0."""
    k1, k3 = 2.0, -1.0
    assert _y_true(k1, k3) > 0 > _eq7_numeric(k1, k3)


def test_recovery_case_split():
    split = kurashiki.recovery_case_split(EQ7)
    eq4 = printed("4").printed.rhs
    assert sp.simplify(split["c1 < 0"] - eq4) == 0
    assert sp.simplify(split["c1 > 0"] + eq4) == 0
    assert split["c1 < 0"].free_symbols <= {c3, theta, f, h}


def test_no_convention_makes_eq7_right_everywhere():
    rows = kurashiki.conventions_for_eq7(EQ7)
    assert len(rows) == 4
    assert all(cond != sp.true for _, cond in rows)


def test_distance_to_line():
    assert sp.simplify(kurashiki.distance_to_line() - sp.Abs(c3) / sp.sqrt(c1**2 + 1)) == 0
