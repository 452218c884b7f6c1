r"""An independent check of Eq. (11): the interaction matrix of a 2-D line feature.

Visual servoing describes an image line in normalised coordinates
(:math:`x_n = X_c/Z_c`, :math:`y_n = Y_c/Z_c`) by :math:`(\rho, \phi)`,

.. math:: x_n \cos\phi + y_n \sin\phi - \rho = 0,

and relates its rate to the camera's twist :math:`(v_c, \omega_c)`, both
expressed in the camera frame, by :math:`\dot{(\rho, \phi)} = L\,(v_c, \omega_c)`
with (ViSP, ``vpFeatureLine::interaction``, after Espiau, Chaumette and Rives
1992), for a plane :math:`A X + B Y + C Z + D = 0` of the camera frame that
contains the 3-D line,

.. math::
    \lambda_\rho = (A\rho\cos\phi + B\rho\sin\phi + C)/D, \quad
    \lambda_\phi = (A\sin\phi - B\cos\phi)/D,

    L_\rho = [\lambda_\rho\cos\phi,\ \lambda_\rho\sin\phi,\ -\lambda_\rho\rho,\
              (1+\rho^2)\sin\phi,\ -(1+\rho^2)\cos\phi,\ 0],

    L_\phi = [\lambda_\phi\cos\phi,\ \lambda_\phi\sin\phi,\ -\lambda_\phi\rho,\
              -\rho\cos\phi,\ -\rho\sin\phi,\ -1].

(ViSP calls the angle ``theta``; here it is ``phi`` so as not to clash with
the robot's heading.) For the paper's camera the floor plane is
:math:`Z_c = h` (:math:`A = B = 0, C = 1, D = -h`), the camera moves with twist
:math:`v_c = (s, 0, 0)`, :math:`\omega_c = (0, 0, -\omega)` (the robot turns
about the world's up axis, which is :math:`-e_Z`), and the parametrisations
map by :math:`c_1 = \cot\phi`, :math:`c_3 = -f\rho/\sin\phi` (with
:math:`\sin\phi > 0`), i.e. :math:`\phi = \theta + \pi/2`, :math:`\rho = y/h`.

References
----------
.. [1] B. Espiau, F. Chaumette, P. Rives, "A new approach to visual servoing in
   robotics", IEEE Trans. Robotics and Automation 8(3):313-326, 1992.
.. [2] ViSP, ``modules/visual_features/src/visual-feature/vpFeatureLine.cpp``.
.. [3] P. Corke, *Robotics, Vision and Control*, 3rd ed., Sec. 15.3 (line features).
"""

from __future__ import annotations

import sympy as sp

from .cache import derivation
from .geometry import PAPER_CONVENTION, CameraConvention, camera_axes
from .symbols import c1, c3, f, h, omega, s, theta

__all__ = [
    "camera_twist",
    "feature_from_coefficients",
    "image_dynamics_via_interaction_matrix",
    "line_interaction_matrix",
    "phi",
    "rho",
]

rho, phi = sp.symbols("rho phi", real=True)


def line_interaction_matrix(
    rho_: sp.Expr, phi_: sp.Expr, A: sp.Expr, B: sp.Expr, C: sp.Expr, D: sp.Expr
) -> sp.Matrix:
    r"""The 2x6 interaction matrix of the line feature :math:`(\rho, \phi)` (ViSP's form).

    Parameters
    ----------
    rho_, phi_ : sympy.Expr
        The line feature.
    A, B, C, D : sympy.Expr
        A plane :math:`AX + BY + CZ + D = 0` of the camera frame containing the
        line, :math:`D \ne 0`.

    Returns
    -------
    sympy.Matrix
        Rows :math:`L_\rho, L_\phi` against the twist ``(vx, vy, vz, wx, wy, wz)``
        in the camera frame. Used to cross-check Eq. (11).
    """
    co, si = sp.cos(phi_), sp.sin(phi_)
    lam_rho = (A * rho_ * co + B * rho_ * si + C) / D
    lam_phi = (A * si - B * co) / D
    return sp.Matrix(
        [
            [
                co * lam_rho,
                si * lam_rho,
                -lam_rho * rho_,
                (1 + rho_**2) * si,
                -(1 + rho_**2) * co,
                0,
            ],
            [co * lam_phi, si * lam_phi, -lam_phi * rho_, -rho_ * co, -rho_ * si, -1],
        ]
    )


def camera_twist(convention: CameraConvention = PAPER_CONVENTION) -> sp.Matrix:
    r"""The camera's twist in its own frame when the robot moves by Eq. (10).

    Parameters
    ----------
    convention : CameraConvention
        Image-axis orientation.

    Returns
    -------
    sympy.Matrix
        ``(vx, vy, vz, wx, wy, wz)``: the robot's velocity :math:`s\,e_f` and
        angular velocity :math:`\omega\,e_{up}` resolved on the camera axes
        (the camera is at the robot's centre, so there is no lever arm).
    """
    e_x, e_y, e_z = camera_axes(convention)
    forward = sp.Matrix([sp.cos(theta), sp.sin(theta), 0])
    up = sp.Matrix([0, 0, 1])
    axes = [e_x, e_y, e_z]
    lin = [sp.simplify(s * forward.dot(e)) for e in axes]
    ang = [sp.simplify(omega * up.dot(e)) for e in axes]
    return sp.Matrix(lin + ang)


def feature_from_coefficients() -> dict[sp.Symbol, sp.Expr]:
    r"""The map from ``(c1, c3)`` (Eq. 2) to ``(rho, phi)`` with :math:`\sin\phi > 0`.

    Returns
    -------
    dict
        ``{rho: -c3 / (f sqrt(1 + c1^2)), phi: pi/2 - atan(c1)}``, in (0, pi), obtained by
        scaling :math:`c_1 x_n + y_n + c_3/f = 0` to unit normal.
    """
    norm = sp.sqrt(1 + c1**2)
    return {rho: -c3 / (f * norm), phi: sp.pi / 2 - sp.atan(c1)}


@derivation
def image_dynamics_via_interaction_matrix(
    convention: CameraConvention = PAPER_CONVENTION,
) -> sp.Matrix:
    r"""Eq. (11) recomputed from the line interaction matrix.

    Parameters
    ----------
    convention : CameraConvention
        Image-axis orientation (the paper's by default).

    Returns
    -------
    sympy.Matrix
        ``[dc1/dt, dc3/dt]`` in terms of ``c1, c3, f, h, s, omega``:
        :math:`L\,(v_c, \omega_c)` for the floor plane :math:`Z_c = h`, pushed
        through :math:`c_1 = \cot\phi,\ c_3 = -f\rho/\sin\phi`.
    """
    L = line_interaction_matrix(rho, phi, 0, 0, 1, -h)
    feature_rate = L * camera_twist(convention)
    coeffs = sp.Matrix([sp.cot(phi), -f * rho / sp.sin(phi)])
    rate = coeffs.jacobian(sp.Matrix([rho, phi])) * feature_rate
    rate = rate.subs(feature_from_coefficients())
    return rate.applyfunc(lambda e: sp.factor(sp.simplify(e)))
