r"""Study 2, camera mounting: an offset ``d`` ahead of the axle, a yaw error ``psi``, a tilt error ``tau``.

The errors change the image of the line (:func:`..symbolic.geometry.mounted_line`).
The unchanged controller settles where :math:`\dot y = s\sin\theta = 0` and
:math:`\omega = 0`. For a yaw error the bias is derived in closed form,
:math:`y^* = -K_2 h^2 \sin\psi / (K_3 f^2 s)`; stability comes from the
Jacobian of :math:`(\dot y, \dot\theta)` at that point. The pose here is
relative to the line (the line is ``y = 0``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from ..defaults import get_default
from ..numeric.scenario import Scenario
from ..records import Record
from ..symbolic import geometry, kinematics, lyapunov
from ..symbolic.symbols import K1, K2, K3, c1, c3, f, h, kappa, omega, omega_max, s, theta, y
from .config import RobustnessConfig, space

__all__ = [
    "MountingEquilibrium",
    "MountingStudy",
    "mounted_image_dynamics",
    "mounting_analysis",
    "mounting_equilibrium",
    "mounting_symbolic",
    "yaw_bias",
]

_d, _psi, _tau = sp.symbols("d psi tau", real=True)


@cache
def _mounted_functions():
    k1, k3 = geometry.mounted_line(_d, _psi, _tau)
    calibrated = {kappa: 1, omega_max: sp.oo}  # the same perturbed law, mounting its only error
    law = lyapunov.perturbed_control_law().subs(calibrated).subs({c1: k1, c3: k3})
    rates = sp.Matrix([kinematics.unicycle()[1], law])  # d/dt (y, theta) with omega = law
    J = rates.jacobian(sp.Matrix([y, theta]))
    args = (y, theta, _d, _psi, _tau, K1, K2, K3, f, h, s)
    return sp.lambdify(args, law, "math"), sp.lambdify(args, J, "numpy")


@cache
def mounted_image_dynamics() -> sp.Matrix:
    r"""The image dynamics, Eq. (11), for a camera mounted with errors ``d, psi, tau``.

    The chain rule on :func:`..symbolic.geometry.mounted_line` along the
    unicycle, Eq. (10), written in the pose ``(y, theta)`` (the inverse map of
    the image is no longer the paper's simple one).

    Returns
    -------
    sympy.Matrix
        ``[dc1/dt, dc3/dt]`` in terms of ``y, theta, s, omega, f, h, d, psi, tau``.
    """
    k1, k3 = geometry.mounted_line(_d, _psi, _tau)
    coeffs = sp.Matrix([k1, k3])
    rates = sp.Matrix([kinematics.unicycle()[1], omega])  # d/dt (y, theta)
    return coeffs.jacobian(sp.Matrix([y, theta])) * rates


@cache
def mounting_symbolic() -> dict[str, sp.Expr]:
    r"""The equilibrium of the unchanged controller with a yaw error, in closed form (Eqs. 3-5, 14).

    Returns
    -------
    dict
        ``y_star`` (the lateral bias at ``theta = 0``) for yaw error ``psi``
        only, and ``dy_dpsi`` at ``psi = 0``.
    """
    k1, k3 = geometry.mounted_line(0, _psi, 0)
    law = lyapunov.control_law().subs({c1: k1, c3: k3, theta: 0})
    (ystar,) = sp.solve(sp.numer(sp.together(law)), y)
    ystar = sp.simplify(ystar)
    return {"y_star": ystar, "dy_dpsi": sp.simplify(sp.diff(ystar, _psi).subs(_psi, 0))}


def _numbers(sc: Scenario) -> dict[sp.Symbol, float]:
    return {K1: sc.K1, K2: sc.K2, K3: sc.K3, f: sc.f, h: sc.h, s: sc.s}


def yaw_bias(sc: Scenario, psi_rad: float) -> float:
    """The lateral bias for a yaw error (closed form of :func:`mounting_symbolic`; Eq. 14).

    Parameters
    ----------
    sc : Scenario
        Gains, ``f``, ``h``, ``s``.
    psi_rad : float
        Yaw error.

    Returns
    -------
    float
        ``y*`` [m].
    """
    return float(mounting_symbolic()["y_star"].subs({_psi: psi_rad, **_numbers(sc)}))


@dataclass(frozen=True)
class MountingEquilibrium(Record):
    """Where the unchanged controller settles with a mounting error (Eqs. 10, 14).

    Attributes
    ----------
    error : float
        The error in the study's unit (degrees or metres).
    y_star : float or None
        The lateral offset of the equilibrium; None if none was found.
    theta_star : float
        Its heading (0).
    eigenvalues : tuple
        ``(re, im)`` of the Jacobian of ``(dy/dt, dtheta/dt)`` there.
    stable : bool
        Every eigenvalue in the open left half-plane.
    """

    error: float
    y_star: float | None
    theta_star: float
    eigenvalues: tuple[tuple[float, float], ...]
    stable: bool


def mounting_equilibrium(
    sc: Scenario, d: float, psi: float, tau: float, error: float = 0.0
) -> MountingEquilibrium:
    """Where the unchanged controller settles with a mounting error, and whether it is stable (Eqs. 10, 14).

    Parameters
    ----------
    sc : Scenario
        The loop.
    d, psi, tau : float
        Offset [m], yaw and tilt errors [rad].
    error : float
        The value to label the result with (in the study's unit).

    Returns
    -------
    MountingEquilibrium
        ``y_star`` (the root of ``omega(y, 0) = 0`` nearest the line, on
        ``|y| <= robustness.mounting_span_h * h``), the eigenvalues and stability.
    """
    from scipy.optimize import brentq

    law, jac = _mounted_functions()
    pars = (d, psi, tau, sc.K1, sc.K2, sc.K3, sc.f, sc.h, sc.s)

    def g(yv: float) -> float:
        return law(yv, 0.0, *pars)

    span = get_default("robustness.mounting_span_h") * sc.h
    grid = np.linspace(-span, span, get_default("robustness.mounting_grid"))
    vals = np.array([g(v) for v in grid])
    idx = np.nonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) <= 0)[0]
    if idx.size == 0:
        return MountingEquilibrium(error, None, 0.0, (), False)
    i = idx[np.argmin(np.abs(grid[idx]))]
    xtol = get_default("robustness.mounting_xtol")
    ystar = brentq(g, grid[i], grid[i + 1], xtol=xtol) if vals[i] != 0 else grid[i]
    eig = np.linalg.eigvals(np.array(jac(ystar, 0.0, *pars), dtype=float))
    return MountingEquilibrium(
        error=error,
        y_star=float(ystar),
        theta_star=0.0,
        eigenvalues=tuple((float(z.real), float(z.imag)) for z in eig),
        stable=bool(np.all(eig.real < 0)),
    )


@dataclass(frozen=True)
class MountingStudy(Record):
    """The mounting study: equilibria over each error's range (Eqs. 3-5, 10, 14).

    Attributes
    ----------
    yaw : tuple of MountingEquilibrium
        Over ``yaw_deg`` [deg].
    tilt : tuple of MountingEquilibrium
        Over ``tilt_deg`` [deg].
    offset : tuple of MountingEquilibrium
        Over ``offset_m`` [m].
    symbolic : dict
        ``y_star`` and ``dy_dpsi`` of :func:`mounting_symbolic`, as strings.
    yaw_bias_per_degree_m : float
        ``dy*/dpsi`` at ``psi = 0``, per degree [m].
    """

    yaw: tuple[MountingEquilibrium, ...]
    tilt: tuple[MountingEquilibrium, ...]
    offset: tuple[MountingEquilibrium, ...]
    symbolic: dict[str, str]
    yaw_bias_per_degree_m: float

    def plot(self):
        """The equilibrium offset and its slowest eigenvalue against each error (Eqs. 10, 14).

        Returns
        -------
        matplotlib.figure.Figure
            Three panels: yaw, tilt, offset.
        """
        from matplotlib.figure import Figure

        fig = Figure(figsize=(12, 3.4), layout="constrained")
        for ax, (name, rows, unit) in zip(
            fig.subplots(1, 3),
            (("yaw", self.yaw, "deg"), ("tilt", self.tilt, "deg"), ("offset", self.offset, "m")),
            strict=True,
        ):
            xs = [r.error for r in rows]
            ax.plot(
                xs,
                [np.nan if r.y_star is None else r.y_star for r in rows],
                "o-",
                label="y* (equilibrium)",
            )
            slow = [max(e[0] for e in r.eigenvalues) if r.eigenvalues else np.nan for r in rows]
            ax2 = ax.twinx()
            ax2.plot(xs, slow, "s--", color="C3", label="slowest eigenvalue")
            ax.set(xlabel=f"{name} error [{unit}]", ylabel="y* [m]", title=f"Camera {name}")
            ax2.set_ylabel("max Re(eig)")
        return fig


def mounting_analysis(sc: Scenario, cfg: RobustnessConfig) -> MountingStudy:
    """Equilibria and their stability over the config's yaw, tilt and offset ranges (Eqs. 3-5, 10, 14).

    Parameters
    ----------
    sc : Scenario
        The loop.
    cfg : RobustnessConfig
        ``yaw_deg``, ``tilt_deg``, ``offset_m``.

    Returns
    -------
    MountingStudy
        One equilibrium per value, and the yaw bias in closed form.
    """
    deg = math.pi / 180
    studies = {}
    for name, rng, to_args in (
        ("yaw", cfg.yaw_deg, lambda v: (0.0, v * deg, 0.0)),
        ("tilt", cfg.tilt_deg, lambda v: (0.0, 0.0, v * deg)),
        ("offset", cfg.offset_m, lambda v: (v, 0.0, 0.0)),
    ):
        studies[name] = tuple(
            mounting_equilibrium(sc, *to_args(float(v)), error=float(v))
            for v in space(rng, log=False)
        )
    sym = mounting_symbolic()
    return MountingStudy(
        **studies,
        symbolic={"y_star": sp.sstr(sym["y_star"]), "dy_dpsi": sp.sstr(sym["dy_dpsi"])},
        yaw_bias_per_degree_m=float(sym["dy_dpsi"].subs(_numbers(sc))) * deg,
    )
