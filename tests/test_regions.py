"""The sign-region analysis and its merging of cells into conditions."""

from __future__ import annotations

import sympy as sp

from linetrack_analysis.symbolic.regions import (
    SignRegion,
    region_condition,
    sign_regions,
    vanishes_identically,
)

a, b = sp.symbols("a b", real=True)


def test_sign_of_product_against_product_of_signs():
    regions = sign_regions(sp.sign(a * b) - sp.sign(a) * sp.sign(b), (a, b))
    assert all(r.vanishes for r in regions)
    assert region_condition(regions, (a, b)) == sp.true


def test_abs_identity_holds_only_for_nonnegative():
    regions = sign_regions(sp.Abs(a) - a, (a,))
    assert [r.vanishes for r in regions] == [False, True, True]
    assert region_condition(regions, (a,)) == (a >= 0)
    assert region_condition(regions, (a,), vanishing=False) == (a < 0)


def test_merging_hand_made_cells():
    cells = {(-1, -1), (-1, 0), (-1, 1), (0, 0), (1, 0)}
    regions = [SignRegion((i, j), (i, j) in cells) for i in (-1, 0, 1) for j in (-1, 0, 1)]
    cond = region_condition(regions, (a, b))
    assert cond == sp.Or(a < 0, sp.Eq(b, 0))
    # the condition holds on exactly the given cells
    for i in (-1, 0, 1):
        for j in (-1, 0, 1):
            assert bool(cond.subs({a: i, b: j})) == ((i, j) in cells)


def test_empty_region_is_false():
    regions = [SignRegion((i,), False) for i in (-1, 0, 1)]
    assert region_condition(regions, (a,)) == sp.false


def test_vanishes_identically_sees_through_radicals():
    p = sp.Symbol("p", positive=True)
    assert vanishes_identically(sp.sqrt(p**4 + 2 * p**2 + 1) - p**2 - 1)
    assert not vanishes_identically(sp.sqrt(p**4 + 1) - p**2)
