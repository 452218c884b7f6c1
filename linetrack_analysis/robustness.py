r"""Is it really robust? The paper's robustness claim, tested effect by effect.

The introduction of the paper rests on one claim: image-based control is
robust to camera and robot calibration errors. This module tests it.

1. *Calibration* (:func:`calibration_analysis`). The law (14) uses
   :math:`\hat a = \hat f s/\hat h = \kappa a`. Then Eq. (15) becomes
   :math:`\dot V = (1-\kappa)\,a K_3 c_1 c_3 - K_2 c_1^2`, which is indefinite
   for :math:`\kappa \ne 1`, so the Lyapunov proof no longer applies. The
   equilibrium stays :math:`c = 0`, and the linearisation keeps
   :math:`\mathrm{tr} A = -K_2/K_1 < 0` and :math:`\det A = \kappa a^2 K_3/K_1 > 0`:
   the loop is locally stable for every :math:`\kappa > 0`, with
   :math:`\zeta_\kappa = \zeta/\sqrt\kappa`. Simulations over :math:`\kappa`
   check convergence from the scenario's initial state.
2. *Camera mounting* (:func:`mounting_equilibrium`). An offset ``d`` ahead
   of the axle, a yaw error ``psi`` and a tilt error ``tau`` change the image of
   the line (:func:`.geometry.mounted_line`). The unchanged controller settles
   where :math:`\dot y = s\sin\theta = 0` and :math:`\omega = 0`. For a yaw
   error the bias is derived in closed form,
   :math:`y^* = -K_2 h^2 \sin\psi / (K_3 f^2 s)`. Stability comes from the
   Jacobian at that point.
3. *Measurement* (:func:`measurement_analysis`). Pixel noise and quantisation
   on the two image points of Eq. (6), a finite image (the points must stay
   inside it), the first-order error propagation through Eq. (6), and the
   closed-loop spread of ``y`` and ``theta``.
4. *Sampling and delay* (:func:`sampling_analysis`). python-control
   discretises the linearised loop (zero-order hold) and adds a delay of whole
   frames. This gives the largest stable delay and the lowest stable frame
   rate as functions of the gains, confirmed on the nonlinear loop.
5. *Saturation* (:func:`saturation_analysis`). A limit on :math:`|\omega|`.
6. *A loop closed on images* (:func:`image_loop`). The floor line is
   rendered into a synthetic camera image, extracted with scikit-image
   (RANSAC line fit on the thresholded pixels), and Eq. (6) is applied to two
   fitted points.

The simulations here use exact zero-order-hold steps of the unicycle
(:func:`unicycle_step`) between camera frames, or CVODES for the continuous
loops.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np
import sympy as sp

from . import geometry, kinematics, lyapunov, simulation
from .scenario import Scenario
from .symbols import K1, K2, K3, c1, c3, f, h, omega, s, theta, u1, u2, v1, v2, y

__all__ = [
    "RobustnessConfig",
    "RobustnessError",
    "calibration_analysis",
    "calibration_symbolic",
    "config_from_dict",
    "image_loop",
    "measurement_analysis",
    "mounted_image_dynamics",
    "mounting_equilibrium",
    "mounting_symbolic",
    "public",
    "render_line_image",
    "run_all",
    "sampling_analysis",
    "saturation_analysis",
    "simulate_sampled",
    "unicycle_step",
    "yaw_bias",
]

kappa = sp.Symbol("kappa", positive=True)
_d, _psi, _tau = sp.symbols("d psi tau", real=True)


class RobustnessError(ValueError):
    """Bad robustness settings; the message names the key and the value."""


@dataclass(frozen=True)
class RobustnessConfig:
    """Settings of the robustness analysis (see ``config_from_dict``).

    Attributes
    ----------
    kappa : tuple
        ``(min, max, count)`` of the calibration ratio, log-spaced.
    yaw_deg, tilt_deg, offset_m : tuple
        ``(min, max, count)`` of each mounting error.
    resolution : tuple of int
        Image width and height [pixels].
    pixel_size : float
        Pixel pitch on the image plane [m] (``f`` in pixels is ``f / pixel_size``).
    noise_px : float
        Standard deviation of the noise on each image point [pixels].
    frame_rate : float
        Camera frames per second.
    delay_frames : int
        Camera latency in frames for the noisy and the image-based closed loops.
    omega_max : tuple
        ``(min, max, count)`` of the saturation limit [rad/s], log-spaced.
    seed : int
        Seed of the noise.
    """

    kappa: tuple[float, float, int] = (0.01, 100.0, 17)
    yaw_deg: tuple[float, float, int] = (-10.0, 10.0, 11)
    tilt_deg: tuple[float, float, int] = (-10.0, 10.0, 11)
    offset_m: tuple[float, float, int] = (-0.5, 0.5, 11)
    resolution: tuple[int, int] = (640, 480)
    pixel_size: float = 0.006
    noise_px: float = 0.5
    frame_rate: float = 30.0
    delay_frames: int = 1
    omega_max: tuple[float, float, int] = (0.05, 2.0, 12)
    seed: int = 20261214


_KEYS = {
    "kappa": "range",
    "yaw_deg": "range",
    "tilt_deg": "range",
    "offset_m": "range",
    "resolution": "pair",
    "pixel_size": "pos",
    "noise_px": "nonneg",
    "frame_rate": "pos",
    "delay_frames": "int",
    "omega_max": "range",
    "seed": "int",
}


def config_from_dict(data: dict[str, Any]) -> RobustnessConfig:
    """Validate robustness settings (any subset of the keys of :class:`RobustnessConfig`; no equation).

    Parameters
    ----------
    data : dict
        Keys as in :class:`RobustnessConfig`; ranges as ``[min, max, count]``.

    Returns
    -------
    RobustnessConfig
        The settings.

    Raises
    ------
    RobustnessError
        For unknown keys, wrong types, a non-positive resolution, pixel size
        or frame rate, a negative delay or noise, a kappa or omega_max <= 0.
    """
    values: dict[str, Any] = {}
    for key, val in data.items():
        if key not in _KEYS:
            raise RobustnessError(f"{key} = {val!r}: unknown key (known: {', '.join(_KEYS)})")
        kind = _KEYS[key]
        if kind == "range":
            ok = (
                isinstance(val, list)
                and len(val) == 3
                and all(isinstance(v, int | float) and not isinstance(v, bool) for v in val)
            )
            if (
                not ok
                or not all(math.isfinite(v) for v in val)
                or int(val[2]) != val[2]
                or val[2] < 1
                or val[1] < val[0]
            ):
                raise RobustnessError(
                    f"{key} = {val!r}: must be [min, max, count] with min <= max and count >= 1"
                )
            if key in ("kappa", "omega_max") and val[0] <= 0:
                raise RobustnessError(f"{key} = {val!r}: must be > 0")
            values[key] = (float(val[0]), float(val[1]), int(val[2]))
        elif kind == "pair":
            if not (
                isinstance(val, list)
                and len(val) == 2
                and all(isinstance(v, int) and not isinstance(v, bool) for v in val)
            ):
                raise RobustnessError(f"{key} = {val!r}: must be [width, height] in pixels")
            if min(val) <= 0:
                raise RobustnessError(f"{key} = {val!r}: must be positive")
            values[key] = (int(val[0]), int(val[1]))
        elif kind == "int":
            if not isinstance(val, int) or isinstance(val, bool):
                raise RobustnessError(f"{key} = {val!r}: must be an integer")
            if key == "delay_frames" and val < 0:
                raise RobustnessError(f"{key} = {val!r}: must be >= 0")
            values[key] = val
        else:
            if not isinstance(val, int | float) or isinstance(val, bool) or not math.isfinite(val):
                raise RobustnessError(f"{key} = {val!r}: must be a finite number")
            if kind == "pos" and val <= 0:
                raise RobustnessError(f"{key} = {val!r}: must be > 0")
            if kind == "nonneg" and val < 0:
                raise RobustnessError(f"{key} = {val!r}: must be >= 0")
            values[key] = float(val)
    return RobustnessConfig(**values)


def _space(r: tuple[float, float, int], log: bool) -> np.ndarray:
    lo, hi, n = r
    return np.geomspace(lo, hi, n) if log else np.linspace(lo, hi, n)


# ---------------------------------------------------------------- 1. calibration


@cache
def calibration_symbolic() -> dict[str, sp.Expr]:
    r"""What an estimate :math:`\hat f/\hat h = \kappa f/h` in Eq. (14) does to Eqs. (13)-(16).

    Returns
    -------
    dict
        ``law`` (Eq. 14 with the estimate), ``dV_dt`` (Eq. 13 along the true
        Eq. 11), ``A`` (the linearisation), ``trace``, ``det``, ``zeta``,
        ``equilibria`` (solutions of the closed loop = 0 on ``c1 = 0``).
    """
    law = lyapunov.control_law().subs(f, kappa * f)  # f^/h^ = kappa f/h
    vdot = sp.factor(sp.expand(lyapunov.lyapunov_derivative().subs(omega, law)))
    loop = kinematics.image_dynamics().subs(omega, law)
    A = loop.jacobian(sp.Matrix([c1, c3])).subs({c1: 0, c3: 0}).applyfunc(sp.simplify)
    pos = {sym: sp.Symbol(sym.name, positive=True) for sym in (K1, K2, K3, s)}
    back = {v: k for k, v in pos.items()}
    tr = sp.simplify(A.trace())
    det = sp.factor(A.det())
    zeta = sp.simplify((-tr / (2 * sp.sqrt(det))).xreplace(pos)).xreplace(back)
    eq = [sp.simplify(r) for r in sp.solve(loop[0].subs(c1, 0).xreplace(pos), c3)]
    return {
        "law": sp.factor(law),
        "dV_dt": vdot,
        "A": A,
        "trace": tr,
        "det": det,
        "zeta": zeta,
        "equilibria": eq,
    }


def _cvodes_image_loop(
    law_scale: float, sc: Scenario, omega_max: float | None = None
) -> simulation.SimulationResult | dict[str, Any]:
    import casadi as ca

    c = ca.SX.sym("c", 2)
    p = ca.SX.sym("p", 6)
    K1_, K2_, K3_, f_, h_, s_ = (p[i] for i in range(6))
    a_true = f_ * s_ / h_
    den = K1_ * (c[0] ** 2 + 1) + K3_ * c[1] ** 2
    w = (law_scale * a_true * K3_ * c[1] + K2_ * c[0]) / den
    if omega_max is not None:
        w = ca.fmin(ca.fmax(w, -omega_max), omega_max)
    rhs = ca.vertcat(-(c[0] ** 2 + 1) * w, a_true * c[0] - c[0] * c[1] * w)
    fn = ca.Function("perturbed", [c, p], [rhs, w])
    t = np.linspace(0.0, sc.horizon, sc.n_samples)
    c0 = np.array(simulation.initial_coefficients(sc))
    traj, status, _ = simulation._integrate(
        fn, c0, [[sc.K1, sc.K2, sc.K3, sc.f, sc.h, sc.s]], t, 1e-9, 1e-11
    )
    return {"t": t[: traj.shape[1]], "c": traj, "status": status}


def _image_metrics(run: dict[str, Any], sc: Scenario) -> dict[str, Any]:
    from . import metrics

    t, c = run["t"], run["c"]
    yv = -c[1] * sc.h / (sc.f * np.sqrt(1 + c[0] ** 2))
    settle = metrics.settling_time(t, c, sc.settle_fraction) if run["status"] == "ok" else None
    return {
        "converged": run["status"] == "ok" and settle is not None,
        "settling_time": settle,
        "overshoot_y": metrics.overshoot(yv),
        "final_norm": float(np.abs(c[:, -1]).max()),
    }


def calibration_analysis(sc: Scenario, cfg: RobustnessConfig) -> dict[str, Any]:
    r"""Calibration error :math:`\kappa`: symbolic results and simulations over the range (Eqs. 11, 14, 15).

    Parameters
    ----------
    sc : Scenario
        The loop.
    cfg : RobustnessConfig
        The kappa range.

    Returns
    -------
    dict
        ``symbolic`` strings, and per kappa the linear ``zeta`` and the
        nonlinear convergence, settling and overshoot of ``y``.
    """
    sym = calibration_symbolic()
    subs = {K1: sc.K1, K2: sc.K2, K3: sc.K3, f: sc.f, h: sc.h, s: sc.s}
    rows = []
    for k in _space(cfg.kappa, log=True):
        run = _cvodes_image_loop(float(k), sc)
        m = _image_metrics(run, sc)
        eig = np.linalg.eigvals(np.array(sym["A"].subs(subs).subs(kappa, k).tolist(), dtype=float))
        rows.append(
            {
                "kappa": float(k),
                "zeta": float(sym["zeta"].subs(subs).subs(kappa, k)),
                "max_re_pole": float(eig.real.max()),
                **m,
            }
        )
    ok = [r["kappa"] for r in rows if r["converged"]]
    return {
        "symbolic": {k: sp.sstr(v) for k, v in sym.items()},
        "rows": rows,
        "kappa_converged": [min(ok), max(ok)] if ok else None,
        "all_converged": len(ok) == len(rows),
    }


# ------------------------------------------------------------------- 2. mounting


@cache
def _mounted_functions():
    k1, k3 = geometry.mounted_line(_d, _psi, _tau)
    law = lyapunov.control_law().subs({c1: k1, c3: k3})
    rates = sp.Matrix([s * sp.sin(theta), law])
    J = rates.jacobian(sp.Matrix([y, theta]))
    args = (y, theta, _d, _psi, _tau, K1, K2, K3, f, h, s)
    return (
        sp.lambdify(args, [k1, k3], "math"),
        sp.lambdify(args, law, "math"),
        sp.lambdify(args, J, "numpy"),
    )


@cache
def mounted_image_dynamics() -> sp.Matrix:
    r"""The image dynamics, Eq. (11), for a camera mounted with errors ``d, psi, tau``.

    The chain rule on :func:`.geometry.mounted_line` along the unicycle,
    Eq. (10), written in the pose ``(y, theta)`` (the inverse map of the
    image is no longer the paper's simple one).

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
    expr = mounting_symbolic()["y_star"]
    return float(
        expr.subs({_psi: psi_rad, K1: sc.K1, K2: sc.K2, K3: sc.K3, f: sc.f, h: sc.h, s: sc.s})
    )


def mounting_equilibrium(sc: Scenario, d: float, psi: float, tau: float) -> dict[str, Any]:
    """Where the unchanged controller settles with a mounting error, and whether it is stable (Eqs. 10, 14).

    Parameters
    ----------
    sc : Scenario
        The loop.
    d, psi, tau : float
        Offset [m], yaw and tilt errors [rad].

    Returns
    -------
    dict
        ``y_star``, ``theta_star`` (0), the eigenvalues of the Jacobian of
        ``(dy/dt, dtheta/dt)`` there and ``stable``.
    """
    from scipy.optimize import brentq

    _, law, jac = _mounted_functions()
    pars = (d, psi, tau, sc.K1, sc.K2, sc.K3, sc.f, sc.h, sc.s)

    def g(yv: float) -> float:
        return law(yv, 0.0, *pars)

    span = 2.0 * sc.h
    grid = np.linspace(-span, span, 401)
    vals = np.array([g(v) for v in grid])
    idx = np.nonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) <= 0)[0]
    if idx.size == 0:
        return {"y_star": None, "theta_star": 0.0, "eigenvalues": [], "stable": False}
    i = idx[np.argmin(np.abs(grid[idx]))]
    ystar = brentq(g, grid[i], grid[i + 1], xtol=1e-14) if vals[i] != 0 else grid[i]
    eig = np.linalg.eigvals(np.array(jac(ystar, 0.0, *pars), dtype=float))
    return {
        "y_star": float(ystar),
        "theta_star": 0.0,
        "eigenvalues": [[float(z.real), float(z.imag)] for z in eig],
        "stable": bool(np.all(eig.real < 0)),
    }


def _mounting_table(sc: Scenario, cfg: RobustnessConfig) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, key, scale in (
        ("yaw", "yaw_deg", math.pi / 180),
        ("tilt", "tilt_deg", math.pi / 180),
        ("offset", "offset_m", 1.0),
    ):
        rows = []
        for v in _space(getattr(cfg, key), log=False):
            args = {
                "yaw": (0.0, v * scale, 0.0),
                "tilt": (0.0, 0.0, v * scale),
                "offset": (v * scale, 0.0, 0.0),
            }[name]
            eq = mounting_equilibrium(sc, *args)
            rows.append({key: float(v), **eq})
        out[name] = rows
    sym = mounting_symbolic()
    out["symbolic"] = {"y_star": sp.sstr(sym["y_star"]), "dy_dpsi": sp.sstr(sym["dy_dpsi"])}
    out["yaw_bias_per_degree_m"] = (
        float(sym["dy_dpsi"].subs({K1: sc.K1, K2: sc.K2, K3: sc.K3, f: sc.f, h: sc.h, s: sc.s}))
        * math.pi
        / 180
    )
    return out


# --------------------------------------------- sampled loops (camera frames, ZOH)


def unicycle_step(q: np.ndarray, s_: float, w: float, dt: float) -> np.ndarray:
    """Exact step of the unicycle, Eq. (10), with constant ``s`` and ``omega`` over ``dt``.

    Parameters
    ----------
    q : numpy.ndarray
        ``(x, y, theta)``.
    s_, w : float
        Speed and turn rate, held (zero-order hold).
    dt : float
        Step.

    Returns
    -------
    numpy.ndarray
        The pose after ``dt``.
    """
    x0, y0, th = q
    if abs(w) < 1e-12:
        return np.array([x0 + s_ * dt * math.cos(th), y0 + s_ * dt * math.sin(th), th])
    th1 = th + w * dt
    return np.array(
        [
            x0 + s_ / w * (math.sin(th1) - math.sin(th)),
            y0 - s_ / w * (math.cos(th1) - math.cos(th)),
            th1,
        ]
    )


@cache
def _observation():
    obs = geometry.two_point_observation()
    return sp.lambdify((u1, v1, u2, v2), list(obs), "math")


@cache
def _law():
    return sp.lambdify((c1, c3, K1, K2, K3, f, h, s), lyapunov.control_law(), "math")


def _measure(
    q: np.ndarray,
    sc: Scenario,
    noise: float,
    pixel: float,
    rng: np.random.Generator | None,
    half: tuple[float, float] | None,
    quantise: bool,
) -> tuple[float, float] | None:
    """(c1, c3) from two projected floor points, with pixel noise and quantisation (Eq. 6)."""
    xs, ys, th = q
    pts = []
    for lam_ in (xs - sc.spacing, xs + sc.spacing):
        rx, ry = lam_ - xs, -ys
        u = sc.f * (math.cos(th) * rx + math.sin(th) * ry) / sc.h
        v = sc.f * (math.sin(th) * rx - math.cos(th) * ry) / sc.h
        if half is not None and (abs(u) > half[0] or abs(v) > half[1]):
            return None
        if rng is not None and noise > 0:
            u += rng.normal(0.0, noise * pixel)
            v += rng.normal(0.0, noise * pixel)
        if quantise:
            u = (math.floor(u / pixel) + 0.5) * pixel
            v = (math.floor(v / pixel) + 0.5) * pixel
        pts.append((u, v))
    (u_1, v_1), (u_2, v_2) = pts
    if u_1 == u_2:
        return None
    k1, k3 = _observation()(u_1, v_1, u_2, v_2)
    return float(k1), float(k3)


def simulate_sampled(
    sc: Scenario,
    frame_rate: float,
    delay_frames: int = 0,
    *,
    noise_px: float = 0.0,
    pixel_size: float | None = None,
    resolution: tuple[int, int] | None = None,
    omega_max: float | None = None,
    seed: int = 0,
    measure=None,
) -> dict[str, Any]:
    """The loop at a camera's frame rate: Eq. (6) measured, Eq. (14) held, Eq. (10) exact in between.

    Parameters
    ----------
    sc : Scenario
        The loop and its initial pose (the line must be the paper's ``y = 0``).
    frame_rate : float
        Frames per second.
    delay_frames : int
        The input computed from frame ``k`` is applied from frame ``k + delay``.
    noise_px : float
        Noise on each image point [pixels] (needs ``pixel_size``).
    pixel_size : float, optional
        Pixel pitch; also quantises the points when given.
    resolution : tuple of int, optional
        Image size; a point outside the image loses the line.
    omega_max : float, optional
        Saturation of the input.
    seed : int
        Noise seed.
    measure : callable, optional
        ``measure(q) -> (c1, c3) or None`` replacing the built-in camera.

    Returns
    -------
    dict
        ``t``, ``q`` (poses), ``c`` (measured), ``omega``, ``status``
        (``ok``, ``lost_line``, ``left_domain``).
    """
    dt = 1.0 / frame_rate
    n = round(sc.horizon * frame_rate)
    rng = np.random.default_rng(seed) if noise_px > 0 else None
    half = None
    if resolution is not None and pixel_size is not None:
        half = (resolution[0] * pixel_size / 2, resolution[1] * pixel_size / 2)
    q = np.array([sc.x0, sc.y0, sc.theta0])
    queue = [0.0] * delay_frames
    law = _law()
    ts, qs, cs, ws = [], [], [], []
    status = "ok"
    for k in range(n + 1):
        meas = (
            measure(q)
            if measure is not None
            else _measure(q, sc, noise_px, pixel_size or 1.0, rng, half, pixel_size is not None)
        )
        if meas is None:
            status = "lost_line"
            break
        w = law(meas[0], meas[1], sc.K1, sc.K2, sc.K3, sc.f, sc.h, sc.s)
        if omega_max is not None:
            w = max(-omega_max, min(omega_max, w))
        queue.append(w)
        w_apply = queue.pop(0)
        ts.append(k * dt)
        qs.append(q.copy())
        cs.append(meas)
        ws.append(w_apply)
        if k == n:
            break
        q = unicycle_step(q, sc.s, w_apply, dt)
        if abs(q[2]) >= math.pi / 2 - 1e-6 or not np.all(np.isfinite(q)):
            status = "left_domain"
            break
    return {
        "t": np.array(ts),
        "q": np.array(qs),
        "c": np.array(cs),
        "omega": np.array(ws),
        "status": status,
    }


def _sampled_metrics(run: dict[str, Any], sc: Scenario) -> dict[str, Any]:
    from . import metrics

    if run["status"] != "ok" or len(run["t"]) < 2:
        return {
            "converged": False,
            "settling_time": None,
            "final_abs_y": None,
            "status": run["status"],
        }
    c = run["c"].T
    settle = metrics.settling_time(run["t"], c, sc.settle_fraction)
    return {
        "converged": settle is not None,
        "settling_time": settle,
        "final_abs_y": float(abs(run["q"][-1, 1])),
        "status": "ok",
    }


# ------------------------------------------------------------------ 3. measurement


def measurement_analysis(sc: Scenario, cfg: RobustnessConfig) -> dict[str, Any]:
    """Noise, quantisation and field of view on the points of Eq. (6), open and closed loop.

    Parameters
    ----------
    sc : Scenario
        The loop.
    cfg : RobustnessConfig
        Camera resolution, pixel size, noise and frame rate.

    Returns
    -------
    dict
        The predicted (first-order, through the Jacobian of Eq. 6) and
        Monte-Carlo spread of ``c1, c3`` at the line's equilibrium, the
        steady-state spread of ``y`` and ``theta`` in closed loop, and whether
        the line stays in view.
    """
    obs = geometry.two_point_observation()
    jac = obs.jacobian(sp.Matrix([u1, v1, u2, v2]))
    sig = cfg.noise_px * cfg.pixel_size
    u_pt = sc.f * sc.spacing / sc.h
    point = {u1: -u_pt, v1: 0.0, u2: u_pt, v2: 0.0}
    Jn = np.array(jac.subs(point).tolist(), dtype=float)
    cov = sig**2 * Jn @ Jn.T
    predicted = np.sqrt(np.diag(cov))
    rng = np.random.default_rng(cfg.seed)
    samples = np.array(
        [
            _measure(np.array([0.0, 0.0, 0.0]), sc, cfg.noise_px, cfg.pixel_size, rng, None, False)
            for _ in range(4000)
        ]
    )
    run = simulate_sampled(
        sc,
        cfg.frame_rate,
        cfg.delay_frames,
        noise_px=cfg.noise_px,
        pixel_size=cfg.pixel_size,
        resolution=cfg.resolution,
        seed=cfg.seed,
    )
    half_t = run["t"] >= sc.horizon / 2
    in_view = run["status"] == "ok"
    return {
        "sigma_image_m": sig,
        "predicted_std_c1_c3": predicted.tolist(),
        "monte_carlo_std_c1_c3": samples.std(axis=0).tolist(),
        "closed_loop_status": run["status"],
        "line_in_view": in_view,
        "steady_std_y_m": float(run["q"][half_t, 1].std()) if in_view else None,
        "steady_std_theta_rad": float(run["q"][half_t, 2].std()) if in_view else None,
        "field_of_view_half_m": [
            cfg.resolution[0] * cfg.pixel_size / 2 * sc.h / sc.f,
            cfg.resolution[1] * cfg.pixel_size / 2 * sc.h / sc.f,
        ],
    }


# ------------------------------------------------------------ 4. sampling and delay


def _discrete_loop(sc: Scenario, T: float, delay: int):
    import control as ct

    a = sc.f * sc.s / sc.h
    A = np.array([[0.0, 0.0], [a, 0.0]])  # Eq. (11) at c = 0, omega = 0
    B = np.array([[-1.0], [0.0]])
    Kc = np.array([[sc.K2 / sc.K1, a * sc.K3 / sc.K1]])  # Eq. (14) linearised
    plant = ct.sample_system(ct.ss(A, B, np.eye(2), np.zeros((2, 1))), T, method="zoh")
    Ad, Bd = np.asarray(plant.A), np.asarray(plant.B)
    n = 2 + delay
    M = np.zeros((n, n))
    M[:2, :2] = Ad
    if delay == 0:
        M[:2, :2] = Ad + Bd @ Kc  # omega = Kc c; B carries the sign of Eq. (11)
    else:
        M[:2, 2:3] = Bd  # the oldest buffered input acts now
        for i in range(2, n - 1):
            M[i, i + 1] = 1.0
        M[n - 1, :2] = Kc[0]
    return ct.ss(M, np.zeros((n, 1)), np.eye(n), np.zeros((n, 1)), T)


def _stable(sc: Scenario, T: float, delay: int) -> bool:
    import control as ct

    return bool(np.max(np.abs(ct.poles(_discrete_loop(sc, T, delay)))) < 1.0)


def sampling_analysis(sc: Scenario, cfg: RobustnessConfig) -> dict[str, Any]:
    """Largest stable delay and lowest stable frame rate of the sampled, linearised Eqs. (11) + (14).

    Parameters
    ----------
    sc : Scenario
        The loop.
    cfg : RobustnessConfig
        The frame rate.

    Returns
    -------
    dict
        ``max_stable_delay_frames`` and seconds at ``frame_rate``,
        ``min_stable_frame_rate`` with no delay, both for several ``K2``,
        and the nonlinear loop just inside and outside the delay margin.
    """
    T = 1.0 / cfg.frame_rate

    def max_delay(scen: Scenario) -> int:
        d = 0
        while d < 400 and _stable(scen, T, d + 1):
            d += 1
        return d if _stable(scen, T, 0) else -1

    def min_rate(scen: Scenario) -> float:
        lo, hi = 0.01, 1e4  # frame rates
        if not _stable(scen, 1 / hi, 0):
            return float("inf")
        for _ in range(60):
            mid = math.sqrt(lo * hi)
            if _stable(scen, 1 / mid, 0):
                hi = mid
            else:
                lo = mid
        return hi

    from .scenario import scenario_from_dict

    rows = []
    for k2 in (0.3, 1.0, sc.K2, 10.0, 30.0):
        scen = scenario_from_dict({**sc.to_dict(), "gains": {"K1": sc.K1, "K2": k2, "K3": sc.K3}})
        dmax = max_delay(scen)
        rows.append(
            {
                "K2": k2,
                "max_stable_delay_frames": dmax,
                "max_stable_delay_s": dmax * T,
                "min_stable_frame_rate": min_rate(scen),
            }
        )
    dmax = max_delay(sc)
    inside = _sampled_metrics(simulate_sampled(sc, cfg.frame_rate, max(dmax, 0)), sc)
    outside = _sampled_metrics(simulate_sampled(sc, cfg.frame_rate, dmax + 1), sc)
    fr = min_rate(sc)
    just_fast = _sampled_metrics(simulate_sampled(sc, fr * 1.2, 0), sc)
    just_slow = _sampled_metrics(simulate_sampled(sc, fr / 1.2, 0), sc)
    return {
        "frame_rate": cfg.frame_rate,
        "max_stable_delay_frames": dmax,
        "max_stable_delay_s": dmax * T,
        "min_stable_frame_rate": fr,
        "by_K2": rows,
        "nonlinear_at_max_delay": inside,
        "nonlinear_one_frame_more": outside,
        "nonlinear_rate_x1.2": just_fast,
        "nonlinear_rate_div1.2": just_slow,
    }


# ------------------------------------------------------------------- 5. saturation


def saturation_analysis(sc: Scenario, cfg: RobustnessConfig) -> dict[str, Any]:
    """A limit on |omega| in Eq. (14): where does convergence survive? (CVODES, continuous.)

    Parameters
    ----------
    sc : Scenario
        The loop.
    cfg : RobustnessConfig
        The omega_max range.

    Returns
    -------
    dict
        Per limit, convergence, settling and overshoot of ``y``; the smallest
        limit that converges; the unsaturated peak |omega|.
    """
    rows = []
    for wmax in _space(cfg.omega_max, log=True):
        m = _image_metrics(_cvodes_image_loop(1.0, sc, float(wmax)), sc)
        rows.append({"omega_max": float(wmax), **m})
    ok = [r["omega_max"] for r in rows if r["converged"]]
    peak = float(np.abs(simulation.simulate(sc).omega).max())
    return {
        "rows": rows,
        "min_converging_omega_max": min(ok) if ok else None,
        "unsaturated_peak_omega": peak,
    }


# ------------------------------------------------------------ 6. loop on images


def render_line_image(
    q: np.ndarray,
    sc: Scenario,
    resolution: tuple[int, int],
    pixel_size: float,
    width: float = 0.03,
    supersample: int = 2,
) -> np.ndarray:
    """Render the floor line (a stripe ``width`` wide) into a camera image, anti-aliased (Eqs. 1-5 numerically).

    Parameters
    ----------
    q : numpy.ndarray
        Pose ``(x, y, theta)``; the line is ``y = 0``.
    sc : Scenario
        ``f`` and ``h``.
    resolution : tuple of int
        Width and height [pixels].
    pixel_size : float
        Pixel pitch on the image plane [m].
    width : float
        Width of the painted line on the floor [m].
    supersample : int
        Sub-samples per pixel side (anti-aliasing).

    Returns
    -------
    numpy.ndarray
        ``(height, width)`` image in [0, 1] (1 = line). Rows are ``v``, columns ``u``.
    """
    W, H = resolution
    _, ys, th = q
    k = supersample
    us = ((np.arange(W * k) + 0.5) / k - W / 2) * pixel_size
    vs = ((np.arange(H * k) + 0.5) / k - H / 2) * pixel_size
    U, Vv = np.meshgrid(us, vs)
    # back-project: floor point relative to the robot, then world y
    fwd, right = U * sc.h / sc.f, Vv * sc.h / sc.f
    yw = ys + fwd * math.sin(th) - right * math.cos(th)
    img = (np.abs(yw) <= width / 2).astype(float)
    return img.reshape(H, k, W, k).mean(axis=(1, 3))


def _extract(
    img: np.ndarray, sc: Scenario, pixel_size: float, seed: int
) -> tuple[float, float] | None:
    from skimage.measure import LineModelND, ransac

    rows, cols = np.nonzero(img >= 0.5)
    if rows.size < 10:
        return None
    H, W = img.shape
    pts = np.column_stack([(cols + 0.5 - W / 2) * pixel_size, (rows + 0.5 - H / 2) * pixel_size])
    model, _ = ransac(
        pts, LineModelND, min_samples=2, residual_threshold=2 * pixel_size, max_trials=200, rng=seed
    )
    if model is None:
        return None
    origin, direction = (
        (model.origin, model.direction) if hasattr(model, "origin") else model.params
    )
    if abs(direction[0]) < 1e-9:
        return None
    u_pt = sc.f * sc.spacing / sc.h
    p = [origin + direction * ((uu - origin[0]) / direction[0]) for uu in (-u_pt, u_pt)]
    k1, k3 = _observation()(p[0][0], p[0][1], p[1][0], p[1][1])
    return float(k1), float(k3)


def image_loop(sc: Scenario, cfg: RobustnessConfig, frames: int | None = None) -> dict[str, Any]:
    """Close the loop on rendered images: render, extract (scikit-image), Eq. (6), Eq. (14).

    Parameters
    ----------
    sc : Scenario
        The loop (the paper's Fig. 4 scenario by default).
    cfg : RobustnessConfig
        Resolution, pixel size, frame rate.
    frames : int, optional
        Limit the run (for tests); default: the whole horizon.

    Returns
    -------
    dict
        The image-based run against the ideal sampled loop: status, largest
        difference in ``c1, c3``, final ``|y|`` of both.
    """
    from .scenario import scenario_from_dict

    run_sc = (
        sc
        if frames is None
        else scenario_from_dict(
            {
                **sc.to_dict(),
                "simulation": {**sc.to_dict()["simulation"], "horizon": frames / cfg.frame_rate},
            }
        )
    )
    counter = {"k": 0}

    def measure(q: np.ndarray):
        counter["k"] += 1
        img = render_line_image(q, sc, cfg.resolution, cfg.pixel_size)
        return _extract(img, sc, cfg.pixel_size, cfg.seed + counter["k"])

    img_run = simulate_sampled(run_sc, cfg.frame_rate, cfg.delay_frames, measure=measure)
    ideal = simulate_sampled(run_sc, cfg.frame_rate, cfg.delay_frames)
    n = min(len(img_run["t"]), len(ideal["t"]))
    diff = float(np.abs(img_run["c"][:n] - ideal["c"][:n]).max()) if n else None
    return {
        "status": img_run["status"],
        "frames": int(n),
        "max_abs_diff_c": diff,
        "final_abs_y_image": float(abs(img_run["q"][n - 1, 1])) if n else None,
        "final_abs_y_ideal": float(abs(ideal["q"][n - 1, 1])) if n else None,
        "run": img_run,
        "ideal": ideal,
    }


# ------------------------------------------------------------------------ all


def run_all(
    sc: Scenario, cfg: RobustnessConfig, *, image_frames: int | None = None
) -> dict[str, Any]:
    """Every effect, with its margin, for ``linetrack robustness`` (Eqs. 6, 10-16 perturbed).

    Parameters
    ----------
    sc : Scenario
        The loop.
    cfg : RobustnessConfig
        The settings.
    image_frames : int, optional
        Limit the image-based loop (default: the whole horizon).

    Returns
    -------
    dict
        ``calibration``, ``mounting``, ``measurement``, ``sampling``,
        ``saturation``, ``image_loop`` and a ``table`` of margins.
    """
    cal = calibration_analysis(sc, cfg)
    mount = _mounting_table(sc, cfg)
    meas = measurement_analysis(sc, cfg)
    samp = sampling_analysis(sc, cfg)
    sat = saturation_analysis(sc, cfg)
    img = image_loop(sc, cfg, image_frames)
    stable_yaw = all(r["stable"] for r in mount["yaw"])
    stable_tilt = all(r["stable"] for r in mount["tilt"])
    stable_off = [r["offset_m"] for r in mount["offset"] if r["stable"]]
    table = [
        {
            "effect": "calibration kappa = (f^/h^)/(f/h)",
            "margin": f"converged for kappa in {cal['kappa_converged']} (all of {cfg.kappa[0]:g}..{cfg.kappa[1]:g}: {cal['all_converged']}); Lyapunov proof needs kappa = 1",
        },
        {
            "effect": "camera yaw error",
            "margin": f"bias {100 * mount['yaw_bias_per_degree_m']:.3g} cm per degree in y; stable over the range: {stable_yaw}",
        },
        {
            "effect": "camera tilt error",
            "margin": f"y bias {mount['tilt'][-1]['y_star']:.3g} m at {cfg.tilt_deg[1]:g} deg; stable: {stable_tilt}",
        },
        {
            "effect": "camera offset ahead of axle",
            "margin": f"no bias; stable for d in [{min(stable_off) if stable_off else None}, {max(stable_off) if stable_off else None}] m",
        },
        {
            "effect": "pixel noise and quantisation",
            "margin": f"steady std of y {meas['steady_std_y_m']} m, theta {meas['steady_std_theta_rad']} rad at {cfg.noise_px:g} px",
        },
        {
            "effect": "sampling and delay",
            "margin": f"largest stable delay {samp['max_stable_delay_frames']} frames ({samp['max_stable_delay_s']:.3g} s) at {cfg.frame_rate:g} fps; lowest stable frame rate {samp['min_stable_frame_rate']:.3g} fps",
        },
        {
            "effect": "saturation |omega| <= omega_max",
            "margin": f"converges down to omega_max = {sat['min_converging_omega_max']} rad/s (unsaturated peak {sat['unsaturated_peak_omega']:.3g})",
        },
        {
            "effect": "loop closed on rendered images",
            "margin": f"{img['status']}; max |c - c_ideal| = {img['max_abs_diff_c']:.3g}; final |y| {img['final_abs_y_image']:.3g} m vs ideal {img['final_abs_y_ideal']:.3g} m",
        },
    ]
    img_public = {k: v for k, v in img.items() if k not in ("run", "ideal")}
    return {
        "calibration": cal,
        "mounting": mount,
        "measurement": meas,
        "sampling": samp,
        "saturation": sat,
        "image_loop": img_public,
        "table": table,
        "_image_runs": img,
        "_config": cfg,
    }


def public(results: dict[str, Any]) -> dict[str, Any]:
    """The JSON-ready part of :func:`run_all` (no arrays; Eqs. 6, 10-16 perturbed).

    Parameters
    ----------
    results : dict
        From :func:`run_all`.

    Returns
    -------
    dict
        Without the private keys.
    """
    return {k: v for k, v in results.items() if not k.startswith("_")}
