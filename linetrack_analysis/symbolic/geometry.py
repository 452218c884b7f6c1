r"""Projection geometry: the image of the floor line, Eqs. (1)-(6) and (8)-(9).

The model
---------
A pinhole camera of focal length :math:`f` sits at height :math:`h` above the
floor, at the robot's centre :math:`(x, y)`, optical axis pointing straight
down, and turns with the robot's heading :math:`\theta`. A floor point
:math:`P` has camera coordinates :math:`(X_c, Y_c, Z_c) = R^\top (P - C)`, with
:math:`C = (x, y, h)` and :math:`R = [e_X\ e_Y\ e_Z]` the camera axes in the world,
and projects to

.. math:: u = f X_c / Z_c, \qquad v = f Y_c / Z_c .

Every floor point has :math:`Z_c = h`, so the image of the line
:math:`y_w = 0` (world points :math:`(\lambda, 0, 0)`) is affine in
:math:`\lambda`: a straight line. Its homogeneous coefficients are the cross
product of one image point with the image direction,
:math:`(a_1, a_2, a_3) = p(0) \times p'(\lambda)` (Eq. 1), normalised by
:math:`a_2` (Eq. 2).

The image axes' orientation is a modelling choice, :class:`CameraConvention`:
the image :math:`u` axis is the robot's forward direction turned by a multiple
of 90 degrees, and the image is either that of a right-handed camera frame
(:math:`e_Y = e_Z \times e_X`, the view from the camera) or its mirror (the
view from above). :func:`convention_table` derives :math:`c_1, c_3` for all
eight and shows that exactly one, :data:`PAPER_CONVENTION` (u forward, v to the
robot's right, right-handed), reproduces both Eq. (3) and Eq. (5).

References
----------
.. [1] Hartley and Zisserman, *Multiple View Geometry*, 2nd ed., Sec. 2.2 (lines
   and points in homogeneous coordinates, line through two points).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from .cache import derivation
from .symbols import c1, c3, f, h, lam, theta, u, u1, u2, v, v1, v2, x, y

__all__ = [
    "CONVENTIONS",
    "PAPER_CONVENTION",
    "CameraConvention",
    "ConventionResult",
    "back_project_image_point",
    "camera_axes",
    "convention_table",
    "gradient_relation",
    "intercept_relation",
    "lateral_offset_from_image",
    "lateral_offset_relation",
    "line_coefficients",
    "line_image",
    "line_through_points",
    "mounted_line",
    "nearest_point",
    "normalised_line",
    "project_floor_point",
    "project_floor_point_mounted",
    "two_point_observation",
]


@dataclass(frozen=True)
class CameraConvention:
    """Orientation of the image axes on a downward camera.

    Parameters
    ----------
    quarter_turns : int
        The image u axis is the robot's forward direction turned anticlockwise
        (seen from above) by ``quarter_turns * 90`` degrees; 0 to 3.
    mirrored : bool
        False: a right-handed camera frame, ``e_Y = e_Z x e_X`` with ``e_Z``
        the optical axis (down), as an image sensor sees the floor.
        True: the mirror image, ``e_Y = -(e_Z x e_X)``, as the floor looks
        from above.
    """

    quarter_turns: int
    mirrored: bool

    def __post_init__(self) -> None:
        if self.quarter_turns not in (0, 1, 2, 3):
            raise ValueError(f"quarter_turns must be 0..3, got {self.quarter_turns!r}")

    @property
    def name(self) -> str:
        """A readable name: where the image u and v axes point on the robot."""
        dirs = ["forward", "left", "backward", "right"]
        u_dir = dirs[self.quarter_turns]
        # Right-handed with Z down: v is u turned clockwise seen from above.
        v_dir = dirs[(self.quarter_turns + (1 if self.mirrored else 3)) % 4]
        hand = "mirrored" if self.mirrored else "right-handed"
        return f"u {u_dir}, v {v_dir} ({hand})"


#: The convention that reproduces the paper's Eqs. (3) and (5).
PAPER_CONVENTION = CameraConvention(quarter_turns=0, mirrored=False)
#: All eight conventions, paper's first.
CONVENTIONS: tuple[CameraConvention, ...] = tuple(
    CameraConvention(k, m) for m in (False, True) for k in range(4)
)


def camera_axes(
    convention: CameraConvention = PAPER_CONVENTION,
) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    r"""The camera axes :math:`e_X, e_Y, e_Z` in world coordinates.

    Parameters
    ----------
    convention : CameraConvention
        Image-axis orientation.

    Returns
    -------
    tuple of sympy.Matrix
        Unit 3-vectors in terms of the heading ``theta`` (Eq. 10's pose angle).
        ``e_Z`` is the optical axis, pointing down.
    """
    turn = theta + convention.quarter_turns * sp.pi / 2
    e_x = sp.Matrix([sp.cos(turn), sp.sin(turn), 0])
    e_z = sp.Matrix([0, 0, -1])
    e_y = e_z.cross(e_x)
    if convention.mirrored:
        e_y = -e_y
    return e_x, e_y, e_z


def project_floor_point(
    px: sp.Expr, py: sp.Expr, convention: CameraConvention = PAPER_CONVENTION
) -> sp.Matrix:
    r"""Image coordinates :math:`(u, v)` of the floor point :math:`(p_x, p_y, 0)`.

    Parameters
    ----------
    px, py : sympy.Expr
        World coordinates of a floor point.
    convention : CameraConvention
        Image-axis orientation.

    Returns
    -------
    sympy.Matrix
        ``[u, v]``, the pinhole projection ``f X_c / Z_c, f Y_c / Z_c`` of the
        camera at ``(x, y, h)`` with heading ``theta``. The building block of
        Eqs. (1)-(6).
    """
    e_x, e_y, e_z = camera_axes(convention)
    rel = sp.Matrix([px - x, py - y, -h])
    z_c = sp.simplify(e_z.dot(rel))  # = h for every floor point
    return sp.Matrix([f * e_x.dot(rel) / z_c, f * e_y.dot(rel) / z_c]).applyfunc(sp.expand)


@cache
def back_project_image_point(
    convention: CameraConvention = PAPER_CONVENTION,
) -> tuple[sp.Expr, sp.Expr]:
    r"""The floor point seen at the image point :math:`(u, v)`: the projection of Eqs. (1)-(5) inverted.

    :func:`project_floor_point` is affine in the floor point for a camera
    looking straight down, so sympy solves it exactly.

    Parameters
    ----------
    convention : CameraConvention
        Image-axis orientation.

    Returns
    -------
    tuple of sympy.Expr
        ``(px, py)`` in terms of ``u, v, x, y, theta, f, h``.

    Examples
    --------
    >>> px, py = back_project_image_point()
    >>> sp.simplify(py.subs({x: 0, y: 0, theta: 0}))
    -h*v/f
    """
    px, py = sp.symbols("px py", real=True)
    uv = project_floor_point(px, py, convention)
    (sol,) = sp.solve([uv[0] - u, uv[1] - v], [px, py], dict=True)
    return sp.simplify(sol[px]), sp.simplify(sol[py])


@derivation
def line_coefficients(convention: CameraConvention = PAPER_CONVENTION) -> sp.Matrix:
    r"""Homogeneous coefficients :math:`(a_1, a_2, a_3)` of the image of ``y = 0``: Eq. (1).

    Parameters
    ----------
    convention : CameraConvention
        Image-axis orientation.

    Returns
    -------
    sympy.Matrix
        ``[a1, a2, a3]`` with :math:`a_1 u + a_2 v + a_3 = 0` for the image of
        every floor point :math:`(\lambda, 0, 0)`; the cross product of the
        image of :math:`\lambda = 0` with the image direction
        :math:`\partial (u, v) / \partial \lambda`.
    """
    uv = project_floor_point(lam, sp.Integer(0), convention)
    point = sp.Matrix([uv[0], uv[1], 1]).subs(lam, 0)
    direction = sp.Matrix([sp.diff(uv[0], lam), sp.diff(uv[1], lam), 0])
    return point.cross(direction).applyfunc(lambda e: sp.trigsimp(sp.expand(e)))


def line_image(convention: CameraConvention = PAPER_CONVENTION) -> sp.Equality:
    """The image of the floor line as an equation in ``u, v``: Eq. (1) with derived coefficients.

    Parameters
    ----------
    convention : CameraConvention
        Image-axis orientation.

    Returns
    -------
    sympy.Equality
        ``Eq(a1*u + a2*v + a3, 0)`` with ``a1, a2, a3`` from :func:`line_coefficients`.
    """
    a = line_coefficients(convention)
    return sp.Eq(a[0] * u + a[1] * v + a[2], 0)


@derivation
def normalised_line(convention: CameraConvention = PAPER_CONVENTION) -> tuple[sp.Expr, sp.Expr]:
    r"""Line coefficients :math:`c_1 = a_1/a_2,\ c_3 = a_3/a_2` in terms of the pose: Eqs. (2), (3), (5).

    Parameters
    ----------
    convention : CameraConvention
        Image-axis orientation.

    Returns
    -------
    tuple of sympy.Expr
        ``(c1, c3)`` as functions of ``theta``, ``y``, ``f``, ``h``. Where
        :math:`a_2` vanishes identically (the image line is parallel to the v
        axis at :math:`\theta = 0`), the ratio is returned as sympy gives it
        (typically ``zoo`` or a cotangent).

    Examples
    --------
    >>> normalised_line()
    (-tan(theta), -f*y/(h*cos(theta)))
    """
    a = line_coefficients(convention)
    return sp.simplify(a[0] / a[1]), sp.simplify(a[2] / a[1])


def gradient_relation(convention: CameraConvention = PAPER_CONVENTION) -> sp.Equality:
    r"""The gradient coefficient against the heading: Eq. (3), :math:`c_1 = -\tan\theta`.

    Parameters
    ----------
    convention : CameraConvention
        Image-axis orientation.

    Returns
    -------
    sympy.Equality
        ``Eq(c1, ...)`` derived from the projection.
    """
    return sp.Eq(c1, normalised_line(convention)[0])


def intercept_relation(convention: CameraConvention = PAPER_CONVENTION) -> sp.Equality:
    r"""The intercept coefficient against the lateral offset: Eq. (5).

    Parameters
    ----------
    convention : CameraConvention
        Image-axis orientation.

    Returns
    -------
    sympy.Equality
        ``Eq(c3, ...)`` derived from the projection; for the paper's convention
        :math:`c_3 = -y f / (h \cos\theta)`.
    """
    return sp.Eq(c3, normalised_line(convention)[1])


def lateral_offset_relation(convention: CameraConvention = PAPER_CONVENTION) -> sp.Equality:
    r"""The lateral offset from the intercept and the heading: Eq. (4).

    Parameters
    ----------
    convention : CameraConvention
        Image-axis orientation.

    Returns
    -------
    sympy.Equality
        ``Eq(y, ...)``: Eq. (5) solved for ``y``.
    """
    (sol,) = sp.solve(intercept_relation(convention), y, dict=True)
    return sp.Eq(y, sp.simplify(sol[y]))


def lateral_offset_from_image(convention: CameraConvention = PAPER_CONVENTION) -> sp.Expr:
    r"""The lateral offset ``y`` as a function of the image coefficients only.

    Eq. (4) with :math:`\theta` eliminated by Eq. (3), on the model's domain
    :math:`|\theta| < \pi/2`: for the paper's convention
    :math:`y = -c_3 h / (f \sqrt{1 + c_1^2})`.

    Parameters
    ----------
    convention : CameraConvention
        Image-axis orientation; must express ``c1`` as :math:`\mp\tan\theta`.

    Returns
    -------
    sympy.Expr
        ``y`` in terms of ``c1, c3, f, h``.
    """
    (theta_sol,) = sp.solve(gradient_relation(convention), theta)
    expr = lateral_offset_relation(convention).rhs.subs(theta, theta_sol)
    return sp.simplify(expr)


def line_through_points(p1: sp.Matrix, p2: sp.Matrix) -> sp.Matrix:
    """Normalised coefficients ``[c1, c3]`` of the image line through two image points: Eq. (6).

    Parameters
    ----------
    p1, p2 : sympy.Matrix
        Image points ``[u_i, v_i]`` with ``u_2 != u_1``.

    Returns
    -------
    sympy.Matrix
        ``[c1, c3]``: the homogeneous cross product
        ``(u1, v1, 1) x (u2, v2, 1)`` divided by its second component.
    """
    line = sp.Matrix([p1[0], p1[1], 1]).cross(sp.Matrix([p2[0], p2[1], 1]))
    return sp.Matrix([line[0] / line[1], line[2] / line[1]]).applyfunc(sp.factor)


def two_point_observation() -> sp.Matrix:
    """The observation equation, Eq. (6), over the paper's symbols ``u1, v1, u2, v2``.

    Returns
    -------
    sympy.Matrix
        ``[c1, c3]`` of the line through ``(u1, v1)`` and ``(u2, v2)``.
    """
    return line_through_points(sp.Matrix([u1, v1]), sp.Matrix([u2, v2]))


def nearest_point() -> tuple[sp.Expr, sp.Expr]:
    r"""The point of the image line nearest the image centre: Eqs. (8) and (9).

    Minimises :math:`u^2 + v^2` on :math:`c_1 u + v + c_3 = 0` by eliminating
    ``v`` and setting the derivative in ``u`` to zero.

    Returns
    -------
    tuple of sympy.Expr
        ``(u3, v3)`` in terms of ``c1`` and ``c3``.
    """
    v_on_line = -c1 * u - c3
    (u_star,) = sp.solve(sp.diff(u**2 + v_on_line**2, u), u)
    return sp.factor(u_star), sp.factor(v_on_line.subs(u, u_star))


@dataclass(frozen=True)
class ConventionResult:
    """What one image-axis convention gives for the line's coefficients.

    Attributes
    ----------
    convention : CameraConvention
        The convention.
    c1, c3 : sympy.Expr
        The derived coefficients (Eqs. 2, 3, 5) in terms of the pose.
    line_valid : bool
        False where the image line is parallel to the v axis at ``theta = 0``
        (``a2`` vanishes there), outside the model of Eq. (2).
    reproduces_eq3, reproduces_eq5 : bool
        Whether ``c1 = -tan(theta)`` and ``c3 = -y f / (h cos(theta))`` hold.
    """

    convention: CameraConvention
    c1: sp.Expr
    c3: sp.Expr
    line_valid: bool
    reproduces_eq3: bool
    reproduces_eq5: bool


def convention_table() -> list[ConventionResult]:
    """Derive ``c1, c3`` under each of the eight image-axis conventions.

    Compares each with the paper's Eqs. (3) and (5), printed as
    ``c1 = -tan(theta)`` and ``c3 = -(1/cos(theta)) * y f / h``.

    Returns
    -------
    list of ConventionResult
        One row per convention in :data:`CONVENTIONS`.
    """
    eq3 = -sp.tan(theta)
    eq5 = -y * f / (h * sp.cos(theta))
    rows = []
    for conv in CONVENTIONS:
        a = line_coefficients(conv)
        valid = sp.simplify(a[1].subs(theta, 0)) != 0
        k1, k3 = normalised_line(conv)
        rows.append(
            ConventionResult(
                convention=conv,
                c1=k1,
                c3=k3,
                line_valid=bool(valid),
                reproduces_eq3=bool(valid) and sp.simplify(k1 - eq3) == 0,
                reproduces_eq5=bool(valid) and sp.simplify(k3 - eq5) == 0,
            )
        )
    return rows


def project_floor_point_mounted(
    px: sp.Expr, py: sp.Expr, d: sp.Expr, psi: sp.Expr, tau: sp.Expr
) -> sp.Matrix:
    r"""Image of the floor point :math:`(p_x, p_y, 0)` for a camera mounted with errors (Eqs. 1-5 generalised).

    The camera sits a distance ``d`` ahead of the wheel axle along the heading,
    is turned by a yaw error ``psi`` about the vertical and tilted by ``tau``
    about its own v axis (the optical axis leans forward for ``tau > 0``).
    With ``d = psi = tau = 0`` this is :func:`project_floor_point` with the
    paper's convention.

    Parameters
    ----------
    px, py : sympy.Expr
        World coordinates of a floor point.
    d, psi, tau : sympy.Expr
        Offset [m], yaw error and tilt error [rad].

    Returns
    -------
    sympy.Matrix
        ``[u, v]``.
    """
    turn = theta + psi
    fwd = sp.Matrix([sp.cos(turn), sp.sin(turn), 0])
    right = sp.Matrix([sp.sin(turn), -sp.cos(turn), 0])
    down = sp.Matrix([0, 0, -1])
    e_x = sp.cos(tau) * fwd - sp.sin(tau) * down
    e_z = sp.cos(tau) * down + sp.sin(tau) * fwd
    centre = sp.Matrix([x + d * sp.cos(theta), y + d * sp.sin(theta), h])
    rel = sp.Matrix([px, py, 0]) - centre
    z_c = e_z.dot(rel)
    return sp.Matrix([f * e_x.dot(rel) / z_c, f * right.dot(rel) / z_c])


@cache
def mounted_line(d: sp.Expr, psi: sp.Expr, tau: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    r"""``(c1, c3)`` of the floor line ``y = 0`` seen by a camera mounted with errors (Eqs. 2-5 generalised).

    The line through the images of two of its points (Eq. 6), which does not
    depend on ``x``; evaluated at ``x = 0``.

    Parameters
    ----------
    d, psi, tau : sympy.Expr
        Offset, yaw error and tilt error (symbols or numbers).

    Returns
    -------
    tuple of sympy.Expr
        ``(c1, c3)`` in terms of ``y, theta, f, h`` and the errors.
    """
    p1 = project_floor_point_mounted(sp.Integer(0), sp.Integer(0), d, psi, tau).subs(x, 0)
    p2 = project_floor_point_mounted(sp.Integer(1), sp.Integer(0), d, psi, tau).subs(x, 0)
    k = line_through_points(p1, p2)
    return sp.cancel(k[0]), sp.cancel(k[1])
