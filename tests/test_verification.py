"""The registry of printed against derived forms, and the comparison engine."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st
from sympy.parsing.sympy_parser import parse_expr

from linetrack_analysis.paper import forms as paper
from linetrack_analysis.paper.verification import compare, derivations, residual, sample_point
from linetrack_analysis.symbolic.symbols import (
    K2,
    as_paper_symbols,
    c1,
    c3,
    f,
    h,
    omega,
    theta,
    u3,
    v3,
    y,
)


def test_registry_covers_eqs_1_to_16():
    assert [eq.id for eq in paper.PRINTED] == [str(i) for i in range(1, 17)]
    assert set(derivations()) == {str(i) for i in range(1, 17)}


def test_verdicts(report):
    verdicts = {c.id: c.verdict for c in report.comparisons}
    assert verdicts.pop("7") == "differs"
    assert verdicts.pop("13") == "typo"
    assert set(verdicts.values()) == {"agrees"}
    assert report.consistent


def test_eq7_counterexample_is_the_fig2_case_and_really_fails(report):
    eq7 = next(c for c in report.comparisons if c.id == "7")
    ce = eq7.counterexample
    assert ce["c1"] > 0 > ce["c3"]
    k1, k3, ff, hh = ce["c1"], ce["c3"], ce["f"], ce["h"]
    # independent numbers: Eq. (7) with Eqs. (8)-(9), against Eq. (4) with Eq. (3)
    dist = math.hypot(k1 * k3 / (k1 * k1 + 1), k3 / (k1 * k1 + 1))
    y7 = dist * np.sign(k1 * k3) * hh / ff
    y4 = -k3 * math.cos(-math.atan(k1)) * hh / ff
    assert y4 > 0 > y7
    assert math.isclose(ce["y_printed"], y7) and math.isclose(ce["y_derived"], y4)


def test_eq13_typo_names_the_correction(report):
    eq13 = next(c for c in report.comparisons if c.id == "13")
    assert eq13.intended is not None and "c2" not in str(eq13.intended)
    assert eq13.counterexample["c2"] != eq13.counterexample["c1"]


def _parse(text: str) -> sp.Basic:
    return as_paper_symbols(parse_expr(text))


@pytest.mark.parametrize("key", ["printed", "derived"])
def test_json_strings_parse_back(report, key):
    for comp, data in zip(report.comparisons, report.to_json()["equations"], strict=True):
        back = _parse(data[key])
        original = getattr(comp, key)
        assert isinstance(back, sp.Equality), (comp.id, data[key])
        lhs = (
            sp.Matrix(back.lhs) - sp.Matrix(original.lhs)
            if isinstance(original.lhs, sp.MatrixBase)
            else sp.Matrix([back.lhs - original.lhs])
        )
        rhs = (
            sp.Matrix(back.rhs) - sp.Matrix(original.rhs)
            if isinstance(original.rhs, sp.MatrixBase)
            else sp.Matrix([back.rhs - original.rhs])
        )
        assert lhs.applyfunc(sp.simplify) == sp.zeros(*lhs.shape), comp.id
        assert rhs.applyfunc(sp.simplify) == sp.zeros(*rhs.shape), comp.id


def test_json_conditions_parse_back(report):
    data = report.to_json()
    for comp, item in zip(report.comparisons, data["equations"], strict=True):
        if item["agrees_when"] is None:
            assert comp.verdict == "agrees"
        else:
            assert _parse(item["agrees_when"]) == comp.agrees_when
    json.dumps(data)  # serialisable


# Deliberately wrong formulas: each must be reported as differing, with a
# counterexample at which the candidate really fails.
WRONG = [
    ("3", sp.Eq(c1, sp.tan(theta))),
    ("4", sp.Eq(y, c3 * sp.cos(theta) * h / f)),
    ("5", sp.Eq(c3, -y * f / h)),
    ("8", sp.Eq(v3, -c3 / (c1**2 - 1))),
    ("9", sp.Eq(u3, c1 * c3 / (c1**2 + 1))),
    ("14", sp.Eq(omega, K2 * c1)),
    ("15", sp.Eq(sp.Symbol("dV_dt", real=True), -K2 * c1)),
    ("7", sp.Eq(y, sp.sqrt(u3**2 + v3**2) * sp.sign(c1) * h / f)),
]


@pytest.mark.parametrize(("eq_id", "wrong"), WRONG, ids=[w[0] for w in WRONG])
def test_wrong_formula_is_reported_with_a_real_counterexample(eq_id, wrong):
    wrong = as_paper_symbols(wrong)
    d = derivations()[eq_id]
    comp = compare(wrong, d)
    assert comp.verdict == "differs"
    point = {sym: comp.counterexample[sym.name] for sym in residual(wrong, d).free_symbols}
    values = [float(e.xreplace(point)) for e in residual(wrong, d)]
    assert max(abs(v) for v in values) > 1e-9


def test_counterexample_of_wrong_gradient_checked_against_numeric_projection():
    d = derivations()["3"]
    comp = compare(sp.Eq(c1, sp.tan(theta)), d)
    th = comp.counterexample["theta"]
    # the image of two floor points, by plain numpy, gives the true gradient
    pts = np.array([[lam * math.cos(th), lam * math.sin(th)] for lam in (0.0, 1.0)])
    true_c1 = (pts[0, 1] - pts[1, 1]) / (pts[1, 0] - pts[0, 0])
    assert not math.isclose(true_c1, math.tan(th))
    assert math.isclose(true_c1, -math.tan(th))


def test_intended_correction_that_does_not_fix_is_not_a_typo():
    d = derivations()["13"]
    c2 = sp.Symbol("c2", real=True)
    comp = compare(paper.printed("13").printed, d, intended={c2: -c3})
    assert comp.verdict == "differs"


def test_wrong_lyapunov_derivative_condition():
    d = derivations()["13"]
    c2 = sp.Symbol("c2", real=True)
    comp = compare(paper.printed("13").printed, d, intended={c2: c1})
    assert comp.verdict == "typo"
    cond = comp.agrees_when
    assert bool(cond.subs({c1: 0, c2: 5, omega: 1}))  # c1 = 0 makes both sides 0
    assert not bool(cond.subs({c1: 1, c2: 3, omega: 1}))


_AGREEING = [eq.id for eq in paper.PRINTED if eq.id not in ("7", "13")]


@given(st.sampled_from(_AGREEING), st.integers(min_value=0, max_value=2**31))
def test_agreeing_equations_hold_numerically(eq_id, seed):
    eq = paper.printed(eq_id)
    d = derivations()[eq_id]
    res = residual(eq.printed, d)
    variables = tuple(sorted(res.free_symbols | set(d.variables), key=lambda s: s.name))
    point = sample_point(variables, np.random.default_rng(seed))
    fn = sp.lambdify(variables, list(res), "math")
    values = fn(*[point[v] for v in variables])
    assert max(abs(v) for v in values) <= 1e-8 * (1 + max(abs(p) for p in point.values())) ** 4
