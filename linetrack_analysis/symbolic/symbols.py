"""The paper's symbols, in one place.

Names follow the paper: world pose ``x, y, theta``; camera focal length ``f`` and
height ``h``; translational speed ``s`` and angular velocity ``omega`` (Eq. 10);
line coefficients ``c1, c3`` (Eq. 2) and ``a1, a2, a3`` (Eq. 1); image points
``(u, v)``, ``(u1, v1)``, ``(u2, v2)`` (Eq. 6) and the nearest point ``(u3, v3)``
(Eqs. 8-9); gains ``K1, K2, K3`` and the Lyapunov function ``V`` (Eqs. 12-15).

Time derivatives are plain symbols named ``d<name>_dt`` (``dc1_dt`` is
:math:`\\dot c_1`), so that every printed or derived equation is a string that
``sympy.parse_expr`` reads back with these names.

Assumptions are kept minimal (``real=True``; ``positive=True`` for ``f`` and
``h``) so that expressions parsed back from strings, which carry no
assumptions, compare equal after :func:`as_paper_symbols`.
"""

from __future__ import annotations

import sympy as sp

__all__ = [
    "K1",
    "K2",
    "K3",
    "LATEX_NAMES",
    "NAMESPACE",
    "V",
    "a1",
    "a2",
    "a3",
    "as_paper_symbols",
    "c1",
    "c2",
    "c3",
    "dV_dt",
    "dc1_dt",
    "dc3_dt",
    "dt",
    "dtheta_dt",
    "dx_dt",
    "dy_dt",
    "f",
    "h",
    "kappa",
    "lam",
    "lam1",
    "lam2",
    "latex",
    "omega",
    "omega_max",
    "s",
    "theta",
    "u",
    "u1",
    "u2",
    "u3",
    "v",
    "v1",
    "v2",
    "v3",
    "x",
    "y",
]

x, y, theta = sp.symbols("x y theta", real=True)
f, h = sp.symbols("f h", positive=True)
s, omega = sp.symbols("s omega", real=True)
c1, c3 = sp.symbols("c1 c3", real=True)
#: Not a quantity of the model: the paper's Eq. (13) prints ``c2`` where ``c1`` is meant.
c2 = sp.Symbol("c2", real=True)
a1, a2, a3 = sp.symbols("a1 a2 a3", real=True)
u, v, u1, v1, u2, v2, u3, v3 = sp.symbols("u v u1 v1 u2 v2 u3 v3", real=True)
K1, K2, K3 = sp.symbols("K1 K2 K3", real=True)
V = sp.Symbol("V", real=True)
#: Parameter along the floor line (world x of a point of the line y = 0).
lam = sp.Symbol("lam", real=True)
#: Parameters of two distinct floor points, for the two-point observation Eq. (6).
lam1, lam2 = sp.symbols("lam1 lam2", real=True)
dx_dt, dy_dt, dtheta_dt = sp.symbols("dx_dt dy_dt dtheta_dt", real=True)
dc1_dt, dc3_dt, dV_dt = sp.symbols("dc1_dt dc3_dt dV_dt", real=True)
#: Not in the paper: the calibration ratio of an estimate, (f^/h^) / (f/h).
kappa = sp.Symbol("kappa", positive=True)
#: Not in the paper: an actuator limit on |omega|.
omega_max = sp.Symbol("omega_max", positive=True)
#: Not in the paper: a sampling period (one camera frame), over which inputs are held.
dt = sp.Symbol("dt", positive=True)

#: Every symbol of the package by name: the ``local_dict`` for ``parse_expr``.
NAMESPACE: dict[str, sp.Symbol] = {
    sym.name: sym
    for sym in (
        x, y, theta, f, h, s, omega, c1, c2, c3, a1, a2, a3, u, v, u1, v1, u2, v2, u3, v3,
        K1, K2, K3, V, lam, lam1, lam2, dx_dt, dy_dt, dtheta_dt, dc1_dt, dc3_dt, dV_dt,
        kappa, omega_max, dt,
    )
}  # fmt: skip


#: How the symbols whose names are ASCII spellings are typeset.
LATEX_NAMES: dict[sp.Symbol, str] = {
    lam: r"\lambda",
    lam1: r"\lambda_1",
    lam2: r"\lambda_2",
    dx_dt: r"\dot{x}",
    dy_dt: r"\dot{y}",
    dtheta_dt: r"\dot{\theta}",
    dc1_dt: r"\dot{c}_1",
    dc3_dt: r"\dot{c}_3",
    dV_dt: r"\dot{V}",
    omega_max: r"\omega_{\max}",
}


def latex(expr: sp.Basic) -> str:
    r"""LaTeX of an expression of the paper's symbols, with :math:`\lambda`, :math:`\dot c_1`, ... (no equation).

    Parameters
    ----------
    expr : sympy.Basic
        Any expression.

    Returns
    -------
    str
        ``sympy.latex`` with :data:`LATEX_NAMES`.

    Examples
    --------
    >>> latex(f * lam + dc1_dt)
    '\\dot{c}_1 + f \\lambda'
    """
    return sp.latex(expr, symbol_names=LATEX_NAMES)


def as_paper_symbols(expr: sp.Basic) -> sp.Basic:
    """Replace plain symbols by the package's symbols of the same name.

    Parameters
    ----------
    expr : sympy.Basic
        An expression, typically read back by ``sympy.parse_expr`` (whose
        symbols carry no assumptions).

    Returns
    -------
    sympy.Basic
        The same expression over :data:`NAMESPACE`'s symbols. Used to compare
        the JSON strings of Eqs. (1)-(16) with the registry.
    """
    mapping = {
        sym: NAMESPACE[sym.name]
        for sym in expr.free_symbols
        if isinstance(sym, sp.Symbol) and sym.name in NAMESPACE
    }
    return expr.xreplace(mapping)
