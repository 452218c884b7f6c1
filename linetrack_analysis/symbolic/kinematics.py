r"""Kinematics: the unicycle, Eq. (10), and the image dynamics, Eq. (11).

The unicycle
------------
A two-wheel differential-drive robot cannot slip sideways. With forward speed
:math:`s` (the velocity's component along the heading) and no lateral
component,

.. math:: \dot x \cos\theta + \dot y \sin\theta = s, \qquad
          -\dot x \sin\theta + \dot y \cos\theta = 0,

whose solution with :math:`\dot\theta = \omega` is Eq. (10).

The image dynamics
------------------
Differentiating the projection's :math:`c_1(\theta)` and :math:`c_3(y,\theta)`
(Eqs. 3 and 5, :mod:`.geometry`) along Eq. (10), and eliminating
:math:`(y, \theta)` by the inverse map (Eqs. 3 and 4, valid on
:math:`|\theta| < \pi/2`), gives Eq. (11), a drift-plus-input system in the
image alone:

.. math:: \dot c_1 = -(c_1^2 + 1)\,\omega, \qquad
          \dot c_3 = \frac{f s}{h} c_1 - c_1 c_3\,\omega .

References
----------
.. [1] Siciliano, Sciavicco, Villani, Oriolo, *Robotics: Modelling, Planning and
   Control*, Sec. 11.2 (the unicycle, nonholonomic constraints).
"""

from __future__ import annotations

import sympy as sp

from .cache import derivation
from .geometry import PAPER_CONVENTION, CameraConvention, gradient_relation, intercept_relation
from .symbols import dt, dtheta_dt, dx_dt, dy_dt, omega, s, theta, y

__all__ = [
    "image_dynamics",
    "pose_from_image",
    "unicycle",
    "unicycle_constraints",
    "unicycle_zoh_step",
]


def unicycle_constraints() -> list[sp.Equality]:
    """The rolling-without-slipping constraints behind Eq. (10).

    Returns
    -------
    list of sympy.Equality
        Forward speed equals ``s``, lateral speed is zero, turn rate is ``omega``.
    """
    return [
        sp.Eq(dx_dt * sp.cos(theta) + dy_dt * sp.sin(theta), s),
        sp.Eq(-dx_dt * sp.sin(theta) + dy_dt * sp.cos(theta), 0),
        sp.Eq(dtheta_dt, omega),
    ]


@derivation
def unicycle() -> sp.Matrix:
    r"""The unicycle kinematics, Eq. (10), solved from :func:`unicycle_constraints`.

    Returns
    -------
    sympy.Matrix
        ``[dx/dt, dy/dt, dtheta/dt] = [s cos(theta), s sin(theta), omega]``.

    Notes
    -----
    The paper also writes :math:`s = \sqrt{\dot x^2 + \dot y^2}`, which holds
    for :math:`s \ge 0` only; with :math:`s < 0` (reversing) the model is the
    same but the speed is :math:`|s|`.
    """
    (sol,) = sp.solve(unicycle_constraints(), [dx_dt, dy_dt, dtheta_dt], dict=True)
    return sp.Matrix([sp.trigsimp(sol[d]) for d in (dx_dt, dy_dt, dtheta_dt)])


def pose_from_image(convention: CameraConvention = PAPER_CONVENTION) -> dict[sp.Symbol, sp.Expr]:
    r"""The inverse map :math:`(c_1, c_3) \mapsto (\theta, y)` on :math:`|\theta| < \pi/2`.

    Eqs. (3) and (5) solved for the pose.

    Parameters
    ----------
    convention : CameraConvention
        Image-axis orientation.

    Returns
    -------
    dict
        ``{theta: ..., y: ...}`` in terms of ``c1, c3, f, h``.
    """
    (theta_sol,) = sp.solve(gradient_relation(convention), theta)
    (y_sol,) = sp.solve(intercept_relation(convention).subs(theta, theta_sol), y)
    return {theta: theta_sol, y: sp.simplify(y_sol)}


@derivation
def image_dynamics(convention: CameraConvention = PAPER_CONVENTION) -> sp.Matrix:
    r"""The image dynamics, Eq. (11): :math:`\dot c_1, \dot c_3` along the unicycle.

    Parameters
    ----------
    convention : CameraConvention
        Image-axis orientation.

    Returns
    -------
    sympy.Matrix
        ``[dc1/dt, dc3/dt]`` in terms of ``c1, c3, f, h, s, omega``, by the
        chain rule on Eqs. (3), (5) along Eq. (10), then the inverse map
        :func:`pose_from_image`.

    Examples
    --------
    >>> image_dynamics().T
    Matrix([[-omega*(c1**2 + 1), c1*(-c3*h*omega + f*s)/h]])
    """
    state = sp.Matrix([theta, y])
    rates = sp.Matrix([omega, unicycle()[1]])  # d/dt (theta, y)
    coeffs = sp.Matrix([gradient_relation(convention).rhs, intercept_relation(convention).rhs])
    along = coeffs.jacobian(state) * rates
    back = pose_from_image(convention)
    return along.subs(back).applyfunc(lambda e: sp.factor(sp.simplify(e)))


@derivation
def unicycle_zoh_step() -> sp.Matrix:
    r"""The exact change of pose over a period ``dt`` with ``s`` and ``omega`` held: Eq. (10) integrated.

    sympy integrates Eq. (10) with constant inputs from ``0`` to ``dt``;
    the sum-to-product identity (``fu.TR9``) and
    :math:`2\sin(\omega\,dt/2)/\omega = dt\,\mathrm{sinc}(\omega\,dt/2)`
    then give one expression valid for every ``omega``, ``0`` included, with
    no cancellation when ``omega dt`` is small.

    Returns
    -------
    sympy.Matrix
        ``[dx, dy, dtheta]`` in terms of ``theta, s, omega, dt``.

    Examples
    --------
    >>> unicycle_zoh_step()[2]
    dt*omega
    """
    from sympy.simplify.fu import TR9

    tau = sp.Symbol("tau", positive=True)
    rates = unicycle()
    half = omega * dt / 2
    out = []
    for rate in rates[:2]:
        integral = sp.integrate(rate.subs(theta, theta + omega * tau), (tau, 0, dt))
        general = integral.args[0][0] if isinstance(integral, sp.Piecewise) else integral
        product = TR9(sp.factor(general))
        out.append(sp.simplify(product.subs(sp.sin(half), half * sp.sinc(half))))
    out.append(sp.integrate(rates[2], (tau, 0, dt)))
    return sp.Matrix(out)
