r"""Printed against derived: the verdict on every equation (1)-(16).

For each equation the registry :data:`DERIVATIONS` holds what the toolkit
derives (:mod:`.geometry`, :mod:`.kinematics`, :mod:`.lyapunov`,
:mod:`.kurashiki`) and a *truth* map that expresses every dependent symbol
of the equation (``c1``, ``y``, ``dV_dt``, ``u1`` ...) through independent
variables (the pose, the image coefficients, the gains). A candidate equation
``Eq(lhs, rhs)`` is compared by its *residual*
:math:`(\mathrm{lhs} - \mathrm{rhs})|_{\text{truth}}`, which vanishes
identically exactly when the candidate holds on the model. The verdicts:

``agrees``
    the printed form's residual simplifies to zero;
``typo``
    it does not, but the printed form with its ``intended`` correction
    (:mod:`.paper`) does;
``differs``
    neither; ``agrees_when`` gives the condition where the residual vanishes
    and ``counterexample`` a point where it really does not.

The same :func:`compare` serves the tests, which feed it deliberately wrong
formulas. :func:`verify` runs every comparison and the toolkit's own
consistency checks (the two derivations of Eq. 11, the camera conventions,
LaSalle's invariant set): the exit status of ``linetrack check``.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import sympy as sp

from ..symbolic import geometry, interaction, kinematics, kurashiki, lyapunov
from ..symbolic.regions import region_condition, sign_regions, vanishes_identically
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
    lam,
    lam1,
    lam2,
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
    x,
    y,
)
from . import forms as paper

__all__ = [
    "DOMAIN",
    "Comparison",
    "ConsistencyCheck",
    "Derivation",
    "VerificationReport",
    "compare",
    "derivations",
    "in_domain",
    "residual",
    "sample_point",
    "verify",
]

#: Where each independent variable lives (the model's domain).
DOMAIN: dict[sp.Symbol, sp.Interval] = {
    theta: sp.Interval.open(-sp.pi / 2, sp.pi / 2),
    f: sp.Interval.open(0, sp.oo),
    h: sp.Interval.open(0, sp.oo),
    K1: sp.Interval.open(0, sp.oo),
    K2: sp.Interval.open(0, sp.oo),
    K3: sp.Interval.open(0, sp.oo),
}
#: Pairwise conditions of the domain: two distinct points for Eq. (6).
_CONSTRAINTS: tuple[sp.Basic, ...] = (sp.Ne(lam1, lam2),)
_NICE = [sp.Integer(n) for n in (2, -1, 1, -2, 3)] + [sp.Rational(1, 2), sp.Rational(-1, 2)]
_MAX_TRIES = 20000


def in_domain(point: Mapping[sp.Symbol, Any]) -> bool:
    """Whether a point satisfies :data:`DOMAIN` and the pairwise constraints.

    The domain is the model's: ``|theta| < pi/2`` (Eq. 3), ``f, h > 0``,
    positive gains (Eqs. 12, 14), two distinct points for Eq. (6).

    Parameters
    ----------
    point : Mapping
        Values for some symbols (numbers).

    Returns
    -------
    bool
        True when every value lies in its interval and every constraint
        whose symbols are all given holds.
    """
    for sym, value in point.items():
        if sym in DOMAIN and not DOMAIN[sym].contains(sp.nsimplify(value)):
            return False
    for cond in _CONSTRAINTS:
        if cond.free_symbols <= set(point) and not bool(cond.subs(point)):
            return False
    return True


def sample_point(variables: tuple[sp.Symbol, ...], rng: Any) -> dict[sp.Symbol, float]:
    """A random point of the domain, for numeric checks of Eqs. (1)-(16).

    Parameters
    ----------
    variables : tuple of sympy.Symbol
        The variables to draw.
    rng : numpy.random.Generator
        The source of randomness.

    Returns
    -------
    dict
        ``theta`` uniform in (-1.4, 1.4); positive variables log-uniform in
        (0.1, 10); the others uniform in (-3, 3).
    """
    while True:
        point: dict[sp.Symbol, float] = {}
        for sym in variables:
            if sym == theta:
                point[sym] = float(rng.uniform(-1.4, 1.4))
            elif sym in DOMAIN:
                point[sym] = float(10 ** rng.uniform(-1, 1))
            else:
                point[sym] = float(rng.uniform(-3, 3))
        if in_domain(point):
            return point


@dataclass(frozen=True)
class Derivation:
    """What the toolkit derives for one equation, and how to test a candidate against it.

    Attributes
    ----------
    id : str
        The equation number.
    derived : sympy.Equality
        The derived form, of the same shape as the printed one.
    truth : Mapping
        Dependent symbols expressed through the independent ``variables``.
    variables : tuple of sympy.Symbol
        The independent variables of the residual.
    note : str
        One line on how it is derived.
    sign_variables : tuple of sympy.Symbol
        Variables whose sign cells decide a residual with ``sign``/``Abs``.
    prefer : sympy.Basic
        Where a counterexample is looked for first (e.g. the paper's Fig. 2).
    """

    id: str
    derived: sp.Equality
    truth: Mapping[sp.Symbol, sp.Expr]
    variables: tuple[sp.Symbol, ...]
    note: str
    sign_variables: tuple[sp.Symbol, ...] = ()
    prefer: sp.Basic = sp.true


def residual(candidate: sp.Equality, derivation: Derivation) -> sp.Matrix:
    """The residual of a candidate for one of Eqs. (1)-(16) on the model.

    Parameters
    ----------
    candidate : sympy.Equality
        ``Eq(lhs, rhs)`` (scalars or column matrices) over :mod:`.symbols`.
    derivation : Derivation
        The equation's derivation.

    Returns
    -------
    sympy.Matrix
        A column of ``lhs - rhs`` with the truth substituted: identically zero
        on the domain exactly when the candidate holds.
    """
    lhs, rhs = candidate.lhs, candidate.rhs
    diff = (
        (sp.Matrix(lhs) - sp.Matrix(rhs))
        if isinstance(lhs, sp.MatrixBase)
        else sp.Matrix([lhs - rhs])
    )
    return diff.xreplace(dict(derivation.truth))


def _vanishes(expr: sp.Expr, derivation: Derivation) -> bool:
    if derivation.sign_variables and expr.has(sp.sign, sp.Abs):
        return all(r.vanishes for r in sign_regions(expr, derivation.sign_variables))
    return vanishes_identically(expr)


def _positive_version(expr: sp.Expr) -> sp.Expr:
    pos = {
        sym: sp.Symbol(sym.name, positive=True)
        for sym in expr.free_symbols
        if sym in DOMAIN and sym != theta
    }
    return expr.xreplace(pos)


def _agrees_when(res: sp.Matrix, derivation: Derivation) -> sp.Basic:
    """The condition where every component of ``res`` vanishes."""
    conditions = []
    for comp in res:
        if _vanishes(comp, derivation):
            continue
        if derivation.sign_variables and comp.has(sp.sign, sp.Abs):
            regions = sign_regions(comp, derivation.sign_variables)
            conditions.append(region_condition(regions, derivation.sign_variables))
            continue
        numer, _ = sp.fraction(sp.together(sp.expand(comp)))
        _, factors = sp.factor_list(numer)
        eqs = []
        for fac, _mult in factors:
            if _positive_version(fac).is_nonzero:
                continue  # a gain, f or h: never zero on the domain
            eqs.append(sp.Eq(fac, 0))
        conditions.append(sp.Or(*eqs) if eqs else sp.false)
    return sp.And(*conditions)


def _candidates(
    variables: tuple[sp.Symbol, ...], prefer: sp.Basic
) -> Iterator[dict[sp.Symbol, sp.Expr]]:
    def values(sym: sp.Symbol) -> list[sp.Expr]:
        if sym == theta:
            return [
                sp.Rational(1, 2),
                sp.Rational(-1, 3),
                sp.Integer(1),
                sp.Integer(-1),
                sp.Integer(0),
            ]
        if sym in DOMAIN:
            return [sp.Integer(1), sp.Integer(2), sp.Rational(1, 2)]
        return list(_NICE)

    grids = [values(sym) for sym in variables]
    for pass_prefer in (True, False):
        for tries, combo in enumerate(itertools.product(*grids)):
            if tries >= _MAX_TRIES:
                break
            point = dict(zip(variables, combo, strict=True))
            preferred = bool(prefer.subs(point)) if prefer is not sp.true else True
            if preferred == pass_prefer and in_domain(point):
                yield point
        if prefer is sp.true:
            return


def _number(value: sp.Expr) -> int | float:
    value = sp.nsimplify(value) if value.is_Rational else value
    if value.is_Integer:
        return int(value)
    return float(sp.N(value, 17))


def _counterexample(
    candidate: sp.Equality, res: sp.Matrix, derivation: Derivation
) -> dict[str, int | float] | None:
    free = tuple(sorted(res.free_symbols, key=lambda sym: sym.name))
    for point in _candidates(free, derivation.prefer):
        values = [sp.N(comp.xreplace(point), 30) for comp in res]
        if any(not val.is_real for val in values):
            continue
        if any(abs(val) > 1e-12 for val in values):
            # Variables that cancel from the residual still enter the two sides.
            lhs = candidate.lhs
            sides = candidate.rhs.xreplace(dict(derivation.truth)).free_symbols
            for sym in sorted(sides - set(point), key=lambda sym: sym.name):
                point[sym] = next(iter(_candidates((sym,), sp.true)))[sym]
            out: dict[str, int | float] = {sym.name: _number(val) for sym, val in point.items()}
            if isinstance(lhs, sp.Symbol) and lhs in derivation.truth:
                out[f"{lhs.name}_printed"] = _number(
                    sp.N(candidate.rhs.xreplace(dict(derivation.truth)).xreplace(point), 30)
                )
                out[f"{lhs.name}_derived"] = _number(
                    sp.N(derivation.truth[lhs].xreplace(point), 30)
                )
            out["residual"] = _number(max(values, key=abs))
            return out
    return None


@dataclass(frozen=True)
class Comparison:
    """The verdict on one equation.

    Attributes
    ----------
    id : str
        Equation number.
    title : str
        What it states.
    verdict : str
        ``"agrees"``, ``"typo"``, ``"differs"`` or ``"undecided"`` (neither
        proved zero nor refuted at a test point: a failure of the toolkit).
    printed : sympy.Equality
        The candidate compared (the paper's printed form, or a test's).
    derived : sympy.Equality
        The toolkit's derivation.
    intended : sympy.Equality or None
        The printed form with its misprint corrected (for ``typo``).
    agrees_when : sympy.Basic or None
        Where the printed form holds; None when it holds everywhere.
    counterexample : dict or None
        A domain point where the printed form fails, with the values.
    note : str
        One line on the finding.
    """

    id: str
    title: str
    verdict: str
    printed: sp.Equality
    derived: sp.Equality
    intended: sp.Equality | None
    agrees_when: sp.Basic | None
    counterexample: dict[str, int | float] | None
    note: str

    def to_json(self) -> dict[str, Any]:
        """The JSON object of ``linetrack check --json`` for this equation (one of Eqs. 1-16).

        Returns
        -------
        dict
            ``id, title, verdict, printed, derived, intended, agrees_when,
            counterexample, note``; expressions as strings that
            ``sympy.parse_expr`` reads back with the names of :mod:`.symbols`.
        """
        return {
            "id": self.id,
            "title": self.title,
            "verdict": self.verdict,
            "printed": _string(self.printed),
            "derived": _string(self.derived),
            "intended": None if self.intended is None else _string(self.intended),
            "agrees_when": None if self.agrees_when is None else _string(self.agrees_when),
            "counterexample": self.counterexample,
            "note": self.note,
        }


def _string(expr: sp.Basic) -> str:
    """One-line ``sstr`` (matrices print over several lines by default)."""
    return " ".join(sp.sstr(expr).split())


def compare(
    candidate: sp.Equality,
    derivation: Derivation,
    *,
    intended: Mapping[sp.Symbol, sp.Expr] | None = None,
    title: str = "",
    note: str = "",
) -> Comparison:
    """Compare a candidate for one of Eqs. (1)-(16) with its derivation.

    Parameters
    ----------
    candidate : sympy.Equality
        The form to judge (the paper's printed form, or any other).
    derivation : Derivation
        What the toolkit derives for that equation.
    intended : Mapping, optional
        A misprint correction; when the candidate differs but the corrected
        form agrees, the verdict is ``typo``.
    title, note : str
        Carried into the result.

    Returns
    -------
    Comparison
        The verdict, condition and counterexample.
    """
    res = residual(candidate, derivation)
    intended_eq = None
    if all(_vanishes(comp, derivation) for comp in res):
        verdict, agrees_when, counter = "agrees", None, None
    else:
        agrees_when = _agrees_when(res, derivation)
        counter = _counterexample(candidate, res, derivation)
        verdict = "differs" if counter is not None else "undecided"
        if intended:
            intended_eq = candidate.xreplace(dict(intended))
            fixed = residual(intended_eq, derivation)
            if counter is not None and all(_vanishes(comp, derivation) for comp in fixed):
                verdict = "typo"
    return Comparison(
        id=derivation.id,
        title=title,
        verdict=verdict,
        printed=candidate,
        derived=derivation.derived,
        intended=intended_eq,
        agrees_when=agrees_when,
        counterexample=counter,
        note=note,
    )


def _eq(lhs: sp.Basic, rhs: sp.Basic) -> sp.Equality:
    return sp.Eq(lhs, rhs, evaluate=False)


@cache
def derivations() -> dict[str, Derivation]:
    """The registry of derivations, keyed by equation number ``"1"`` to ``"16"``.

    Returns
    -------
    dict
        ``{id: Derivation}`` for Eqs. (1)-(16), built from the geometry,
        kinematics and control modules.
    """
    a = geometry.line_coefficients()
    k1, k3 = geometry.normalised_line()
    pu, pv = geometry.project_floor_point(lam, sp.Integer(0))
    p1 = geometry.project_floor_point(lam1, sp.Integer(0))
    p2 = geometry.project_floor_point(lam2, sp.Integer(0))
    nu, nv = geometry.nearest_point()
    y_img = geometry.lateral_offset_from_image()
    uni = kinematics.unicycle()
    dyn = kinematics.image_dynamics()
    pose = (x, y, theta, f, h)
    image = (c1, c3, f, h)
    items = [
        Derivation(
            "1",
            geometry.line_image(),
            {a1: a[0], a2: a[1], a3: a[2], u: pu, v: pv},
            (*pose, lam),
            "Pinhole projection of the floor points (lambda, 0, 0): an affine image, hence a line.",
        ),
        Derivation(
            "2",
            _eq(k1 * u + v + k3, 0),
            {c1: k1, c3: k3, u: pu, v: pv},
            (*pose, lam),
            "Eq. (1) divided by a2 = f cos(theta)/h, non-zero on |theta| < pi/2.",
        ),
        Derivation(
            "3", geometry.gradient_relation(), {c1: k1}, (theta,), "c1 = a1/a2 of the projection."
        ),
        Derivation(
            "4",
            geometry.lateral_offset_relation(),
            {c3: k3},
            (y, theta, f, h),
            "Eq. (5) solved for y.",
        ),
        Derivation(
            "5",
            geometry.intercept_relation(),
            {c3: k3},
            (y, theta, f, h),
            "c3 = a3/a2 of the projection.",
        ),
        Derivation(
            "6",
            _eq(sp.Matrix([c1, c3]), geometry.two_point_observation()),
            {u1: p1[0], v1: p1[1], u2: p2[0], v2: p2[1], c1: k1, c3: k3},
            (*pose, lam1, lam2),
            "Cross product of the homogeneous points (u1, v1, 1) and (u2, v2, 1), tested on the images of two floor points.",
        ),
        Derivation(
            "7",
            kurashiki.corrected_relation(),
            {u3: nu, v3: nv, y: y_img},
            image,
            "The projection gives y = -c3 h/(f sqrt(1 + c1^2)) = -sign(c3) sqrt(u3^2 + v3^2) h/f.",
            sign_variables=(c1, c3),
            prefer=sp.And(c1 > 0, c3 < 0),  # the paper's Fig. 2
        ),
        Derivation(
            "8",
            _eq(v3, nv),
            {v3: nv},
            (c1, c3),
            "Minimising u^2 + v^2 on the line c1 u + v + c3 = 0.",
        ),
        Derivation(
            "9",
            _eq(u3, nu),
            {u3: nu},
            (c1, c3),
            "Minimising u^2 + v^2 on the line c1 u + v + c3 = 0.",
        ),
        Derivation(
            "10",
            _eq(sp.Matrix([dx_dt, dy_dt, dtheta_dt]), uni),
            {dx_dt: uni[0], dy_dt: uni[1], dtheta_dt: uni[2]},
            (theta, s, omega),
            "Solved from rolling without slipping: forward speed s, no lateral speed.",
        ),
        Derivation(
            "11",
            _eq(sp.Matrix([dc1_dt, dc3_dt]), dyn),
            {dc1_dt: dyn[0], dc3_dt: dyn[1]},
            (c1, c3, f, h, s, omega),
            "Chain rule on Eqs. (3), (5) along Eq. (10), pose eliminated by Eqs. (3), (4); "
            "the ViSP line interaction matrix gives the same.",
        ),
        Derivation(
            "12",
            _eq(V, lyapunov.lyapunov_function()),
            {V: lyapunov.lyapunov_function()},
            (c1, c3, K1, K3),
            "The quadratic form c^T diag(K1, K3) c / 2: a choice, positive definite for K1, K3 > 0.",
        ),
        Derivation(
            "13",
            _eq(dV_dt, lyapunov.lyapunov_derivative()),
            {dV_dt: lyapunov.lyapunov_derivative()},
            (c1, c2, c3, f, h, s, omega, K1, K3),
            "grad V . (dc1/dt, dc3/dt) with Eq. (11).",
        ),
        Derivation(
            "14",
            _eq(omega, lyapunov.control_law()),
            {omega: lyapunov.control_law()},
            (c1, c3, f, h, s, K1, K2, K3),
            "The unique omega with dV/dt = -K2 c1^2 in Eq. (13).",
        ),
        Derivation(
            "15",
            _eq(dV_dt, lyapunov.closed_loop_lyapunov_derivative()),
            {dV_dt: lyapunov.closed_loop_lyapunov_derivative()},
            (c1, K2),
            "Eq. (14) substituted into Eq. (13); <= 0 since K2 > 0.",
        ),
        Derivation(
            "16",
            _eq(dc1_dt, lyapunov.limit_on_c1_zero()),
            {dc1_dt: lyapunov.limit_on_c1_zero()},
            (c3, f, h, s, K1, K3),
            "Closed-loop dc1/dt on c1 = 0; zero only at c3 = 0 when s != 0 (LaSalle).",
        ),
    ]
    return {d.id: d for d in items}


_NOTES = {
    "7": "Wrong sign for c1 > 0 (and 0 for c1 = 0) whenever c3 != 0; the correct factor is -sign(c3).",
    "13": "Prints c2 where the derivation gives c1 (there is no c2 in the model).",
    "15": "The closed loop gives exactly -K2 c1^2, which is <= 0 for K2 > 0.",
    "16": "The limit expression is right; it vanishes only at c3 = 0 when s != 0.",
    "10": "s = sqrt(dx/dt^2 + dy/dt^2) as printed holds for s >= 0 only.",
}


@dataclass(frozen=True)
class ConsistencyCheck:
    """One self-consistency check of the toolkit's own derivations.

    Attributes
    ----------
    name : str
        What is checked.
    ok : bool
        Whether it holds.
    detail : str
        The evidence.
    """

    name: str
    ok: bool
    detail: str


@dataclass(frozen=True)
class VerificationReport:
    """Every equation's verdict and the toolkit's consistency checks.

    Attributes
    ----------
    comparisons : list of Comparison
        Eqs. (1)-(16), in order.
    checks : list of ConsistencyCheck
        The derivations' self-consistency.
    findings : dict
        Supporting results: the camera conventions, Kurashiki's case split,
        the assumptions.
    """

    comparisons: list[Comparison]
    checks: list[ConsistencyCheck]
    findings: dict[str, Any] = field(default_factory=dict)

    @property
    def consistent(self) -> bool:
        """True when every consistency check holds and no verdict is ``undecided``."""
        return all(c.ok for c in self.checks) and all(
            c.verdict != "undecided" for c in self.comparisons
        )

    def to_json(self) -> dict[str, Any]:
        """The object printed by ``linetrack check --json`` (verdicts on Eqs. 1-16).

        Returns
        -------
        dict
            ``{"equations": [...], "checks": [...], "findings": {...}, "consistent": bool}``.
        """
        return {
            "equations": [c.to_json() for c in self.comparisons],
            "checks": [{"name": c.name, "ok": c.ok, "detail": c.detail} for c in self.checks],
            "findings": self.findings,
            "consistent": self.consistent,
        }


def _consistency_checks() -> list[ConsistencyCheck]:
    checks = []
    for d in derivations().values():
        res = residual(d.derived, d)
        ok = all(_vanishes(comp, d) for comp in res)
        checks.append(ConsistencyCheck(f"derived Eq. ({d.id}) holds on the model", ok, d.note))
    visp = interaction.image_dynamics_via_interaction_matrix()
    diff = (visp - kinematics.image_dynamics()).applyfunc(sp.simplify)
    checks.append(
        ConsistencyCheck(
            "Eq. (11) from the ViSP line interaction matrix equals the chain rule",
            all(e == 0 for e in diff),
            f"(rho, phi) = (y/h, theta + pi/2); L (v_c, w_c) gives {_string(visp.T)}",
        )
    )
    table = geometry.convention_table()
    both = [r.convention for r in table if r.reproduces_eq3 and r.reproduces_eq5]
    checks.append(
        ConsistencyCheck(
            "exactly one image-axis convention reproduces Eqs. (3) and (5)",
            both == [geometry.PAPER_CONVENTION],
            "; ".join(f"{r.convention.name}: c1={r.c1}, c3={r.c3}" for r in table if r.line_valid),
        )
    )
    inv = lyapunov.invariant_set_on_c1_zero()
    checks.append(
        ConsistencyCheck(
            "on c1 = 0 the closed loop rests only at c3 = 0 (s != 0)",
            inv == [0],
            f"solutions of Eq. (16) = 0 for c3: {inv}",
        )
    )
    bound = sp.cancel(lyapunov.control_denominator() - K1 - K1 * c1**2 - K3 * c3**2)
    checks.append(
        ConsistencyCheck(
            "the denominator of Eq. (14) is K1 + K1 c1^2 + K3 c3^2 >= K1 > 0",
            bound == 0,
            f"D = {lyapunov.control_denominator()}",
        )
    )
    return checks


def _findings() -> dict[str, Any]:
    eq7 = paper.printed("7").printed.rhs
    analysis = kurashiki.analyse_sign_formula(eq7)
    split = kurashiki.recovery_case_split(eq7)
    return {
        "camera_conventions": [
            {
                "convention": r.convention.name,
                "c1": _string(r.c1),
                "c3": _string(r.c3),
                "line_valid": r.line_valid,
                "reproduces_eq3": r.reproduces_eq3,
                "reproduces_eq5": r.reproduces_eq5,
            }
            for r in geometry.convention_table()
        ],
        "kurashiki": {
            "correct_sign_factor": _string(kurashiki.corrected_sign_factor()),
            "correct_sign_factor_latex": sp.latex(kurashiki.corrected_sign_factor()),
            "eq7_agrees_when": _string(analysis.agrees_when),
            "eq7_agrees_latex": sp.latex(analysis.agrees_when),
            "eq7_differs_when": _string(analysis.differs_when),
            "recovery_case_split": {k: _string(v) for k, v in split.items()},
            "eq7_per_convention": [
                {"convention": conv.name, "agrees_when": _string(cond)}
                for conv, cond in kurashiki.conventions_for_eq7(eq7)
            ],
        },
        "assumptions": [
            {"name": a.name, "statement": a.statement, "why": a.why} for a in lyapunov.ASSUMPTIONS
        ],
        "heading_bound": _string(lyapunov.heading_bound(V)),
        "lateral_bound": _string(lyapunov.lateral_bound(V)),
    }


def verify(progress: Callable[[str], None] | None = None) -> VerificationReport:
    """Compare every printed equation, Eqs. (1)-(16), with its derivation.

    Parameters
    ----------
    progress : callable, optional
        Called with a label after each equation, the checks and the findings
        (``len(paper.PRINTED) + 2`` calls; a progress bar's hook).

    Returns
    -------
    VerificationReport
        The verdicts, the consistency checks and the findings.

    Examples
    --------
    >>> report = verify()
    >>> report.consistent, [(c.id, c.verdict) for c in report.comparisons if c.id in ("7", "13")]
    (True, [('7', 'differs'), ('13', 'typo')])
    """
    done = progress or (lambda _label: None)
    comparisons = []
    for eq in paper.PRINTED:
        d = derivations()[eq.id]
        comp = compare(eq.printed, d, intended=eq.intended, title=eq.title, note="")
        note = _NOTES.get(eq.id, d.note)
        if comp.verdict == "differs" and comp.agrees_when is not None:
            note = f"{note} Agrees only when {_string(comp.agrees_when)}."
        comparisons.append(
            Comparison(**{**comp.__dict__, "note": note})  # type: ignore[arg-type]
        )
        done(f"Eq. ({eq.id})")
    checks = _consistency_checks()
    done("consistency checks")
    findings = _findings()
    done("findings")
    return VerificationReport(comparisons, checks, findings)
