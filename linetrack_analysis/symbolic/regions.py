r"""Sign-region analysis: where does an expression with ``sign``/``Abs`` vanish?

An identity such as Kurashiki's Eq. (7) against Eq. (5) holds in some sign
regions of its variables and not in others. :func:`sign_regions` splits the
space of the named variables into the :math:`3^n` cells of their signs
(negative, zero, positive), substitutes :math:`c = \sigma p` with a positive
symbol :math:`p` in each cell, and decides symbolically whether the
expression vanishes there. :func:`region_condition` merges the cells into a
compact sympy condition (unions of per-variable sign sets, as in a ternary
Quine-McCluskey reduction).

Used by :mod:`.verification` for Eq. (7); no equation of the paper is
implemented here.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import sympy as sp

__all__ = ["SignRegion", "region_condition", "sign_regions", "vanishes_identically"]

_SIGNS = (-1, 0, 1)


@dataclass(frozen=True)
class SignRegion:
    """One sign cell of the analysed variables.

    Attributes
    ----------
    signs : tuple of int
        The sign (-1, 0 or 1) of each variable, in the order given.
    vanishes : bool
        Whether the expression is identically zero in this cell.
    """

    signs: tuple[int, ...]
    vanishes: bool


def _factor_radicands(expr: sp.Expr) -> sp.Expr:
    """Factor the base of every fractional power, so ``sqrt((p**2+1)**2)`` becomes ``p**2+1``."""
    return expr.replace(
        lambda e: isinstance(e, sp.Pow) and not e.exp.is_Integer,
        lambda e: sp.Pow(sp.factor(e.base), e.exp),
    )


def vanishes_identically(expr: sp.Expr) -> bool:
    """Decide whether ``expr`` simplifies to zero.

    Targeted steps first (cancel, trigonometric expansion), ``simplify`` last.

    Parameters
    ----------
    expr : sympy.Expr
        The expression.

    Returns
    -------
    bool
        True if some simplification reaches 0.
    """
    if expr == 0:
        return True
    for step in (
        sp.cancel,
        lambda e: sp.cancel(_factor_radicands(e)),
        lambda e: sp.cancel(sp.expand_trig(e)),
        lambda e: sp.trigsimp(sp.cancel(e)),
        sp.simplify,
    ):
        try:
            if step(expr) == 0:
                return True
        except (TypeError, NotImplementedError, sp.PolynomialError):
            continue
    return False


def sign_regions(expr: sp.Expr, variables: Sequence[sp.Symbol]) -> list[SignRegion]:
    """Whether ``expr`` vanishes in each sign cell of ``variables``.

    Parameters
    ----------
    expr : sympy.Expr
        An expression in ``variables`` (and other symbols, kept symbolic).
    variables : sequence of sympy.Symbol
        The variables whose signs split the space.

    Returns
    -------
    list of SignRegion
        All :math:`3^n` cells, in lexicographic order of the signs.
    """
    positive = [sp.Dummy(f"{var.name}_abs", positive=True) for var in variables]
    regions = []
    for signs in itertools.product(_SIGNS, repeat=len(variables)):
        subs = {var: sig * p for var, sig, p in zip(variables, signs, positive, strict=True)}
        cell = _factor_radicands(expr.subs(subs))
        regions.append(SignRegion(tuple(signs), vanishes_identically(cell)))
    return regions


def _term_condition(var: sp.Symbol, allowed: frozenset[int]) -> sp.Basic:
    table: dict[frozenset[int], sp.Basic] = {
        frozenset({-1}): var < 0,
        frozenset({0}): sp.Eq(var, 0),
        frozenset({1}): var > 0,
        frozenset({-1, 0}): var <= 0,
        frozenset({0, 1}): var >= 0,
        frozenset({-1, 1}): sp.Ne(var, 0),
        frozenset(_SIGNS): sp.true,
    }
    return table[allowed]


def region_condition(
    regions: Iterable[SignRegion], variables: Sequence[sp.Symbol], *, vanishing: bool = True
) -> sp.Basic:
    """A compact sympy condition for the cells where the expression vanishes (or not).

    Parameters
    ----------
    regions : iterable of SignRegion
        From :func:`sign_regions`.
    variables : sequence of sympy.Symbol
        The same variables, in the same order.
    vanishing : bool
        True: the condition for the vanishing cells; False: for the others.

    Returns
    -------
    sympy.Basic
        ``sympy.true``, ``sympy.false`` or an ``Or`` of ``And`` of sign
        conditions, e.g. ``(c1 < 0) | Eq(c3, 0)``.
    """
    cells = {r.signs for r in regions if r.vanishes == vanishing}
    if not cells:
        return sp.false
    n = len(variables)
    terms = {tuple(frozenset({s}) for s in cell) for cell in cells}
    grown = True
    while grown:  # merge terms that differ in one position, to closure
        grown = False
        for a, b in itertools.combinations(list(terms), 2):
            diff = [i for i in range(n) if a[i] != b[i]]
            if len(diff) == 1:
                i = diff[0]
                merged = (*a[:i], a[i] | b[i], *a[i + 1 :])
                if merged not in terms:
                    terms.add(merged)
                    grown = True

    def covers(t: tuple[frozenset[int], ...], cell: tuple[int, ...]) -> bool:
        return all(cell[i] in t[i] for i in range(n))

    def inside(t: tuple[frozenset[int], ...]) -> bool:
        return all(c in cells for c in itertools.product(*[sorted(x) for x in t]))

    primes = [t for t in terms if inside(t)]
    primes = [
        t for t in primes if not any(o != t and all(t[i] <= o[i] for i in range(n)) for o in primes)
    ]
    primes.sort(key=lambda t: (-sum(len(x) for x in t), [sorted(x) for x in t]))
    chosen: list[tuple[frozenset[int], ...]] = []
    left = set(cells)
    for t in primes:  # greedy cover, largest terms first
        if any(covers(t, c) for c in left):
            chosen.append(t)
            left = {c for c in left if not covers(t, c)}
    return sp.Or(
        *[sp.And(*[_term_condition(v, t[i]) for i, v in enumerate(variables)]) for t in chosen]
    )
