"""Scenarios: the parameters of a closed-loop run, validated before anything runs.

The paper's Section V is the default scenario, ``scenarios/paper.toml`` inside
the package: the one place its parameters live. A user's scenario file may
give any subset of the same keys; the rest take the paper's values. Every
key, its unit and its constraint are in :data:`SCHEMA` and in the README.

Validation rejects, with a :class:`ScenarioError` that names the key and
the value: unknown tables or keys, wrong types, NaN or infinity anywhere,
``f <= 0``, ``h <= 0``, any gain ``<= 0``, ``|theta0 - angle| >= pi/2``
(the line would be parallel to the image's v axis, outside Eq. 2), a
horizon ``<= 0`` and sampling or tolerances ``<= 0``. ``s = 0`` is allowed
with a warning: the convergence argument (Eq. 16) needs ``s != 0``.

It implements no equation of the paper itself.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..limits import RANGES, check_range

__all__ = [
    "DIRECTION_DEFAULTS",
    "ENDPOINT_DEFAULTS",
    "OPTIONAL_SCHEMA",
    "SCHEMA",
    "DesignTargets",
    "DirectionSettings",
    "EndpointSettings",
    "Limits",
    "Scenario",
    "ScenarioError",
    "ScenarioWarning",
    "Sensor",
    "load_scenario",
    "paper_scenario",
    "scenario_from_dict",
]


class ScenarioError(ValueError):
    """An invalid scenario; the message names the key and the value."""


class ScenarioWarning(UserWarning):
    """A valid scenario outside the convergence argument's assumptions (``s = 0``)."""


# table -> key -> (kind, unit, description); kind "num" is a finite float.
SCHEMA: dict[str, dict[str, tuple[str, str, str]]] = {
    "": {
        "name": ("str", "", "a short name"),
        "description": ("str", "", "one line on what the scenario is"),
    },
    "camera": {
        "f": ("num", "m", "focal length, > 0"),
        "h": ("num", "m", "height of the camera above the floor, > 0"),
        "spacing": (
            "num",
            "m",
            "the two points of Eq. (6) lie this far either side of the robot along the line, > 0",
        ),
    },
    "robot": {"s": ("num", "m/s", "translational speed; 0 is allowed but warned about")},
    "gains": {
        "K1": ("num", "", "gain of c1^2 in V (Eq. 12), > 0"),
        "K2": ("num", "", "damping gain of Eq. (14), > 0"),
        "K3": ("num", "", "gain of c3^2 in V (Eq. 12), > 0"),
    },
    "initial": {
        "x": ("num", "m", "initial x"),
        "y": ("num", "m", "initial y"),
        "theta": ("num", "rad", "initial heading; |theta - line.angle| < pi/2"),
    },
    "line": {
        "point": ("pair", "m", "a point of the floor line [x, y]"),
        "angle": ("num", "rad", "direction of the line from the world x axis"),
    },
    "simulation": {
        "horizon": ("num", "s", "length of the run, > 0"),
        "dt": ("num", "s", "output sampling, > 0 and <= horizon"),
        "rtol": ("num", "", "CVODES relative tolerance, > 0"),
        "atol": ("num", "", "CVODES absolute tolerance, > 0"),
        "settle_fraction": (
            "num",
            "",
            "settling band as a fraction of max(|c1(0)|, |c3(0)|), in (0, 1)",
        ),
    },
}
_MAX_SAMPLES = 2_000_000

#: Optional tables: a camera as its datasheet describes it, and the targets of ``linetrack design``.
#: Left out, a scenario is the paper's idealised camera (``camera.f`` on the image plane).
OPTIONAL_SCHEMA: dict[str, dict[str, tuple[str, str, str]]] = {
    "sensor": {
        "resolution": ("intpair", "px", "image width (along the heading, u) and height (v), > 0"),
        "focal_px": ("num", "px", "focal length in pixels, > 0"),
        "focal_mm": ("num", "mm", "focal length, with pixel_pitch_um instead of focal_px"),
        "pixel_pitch_um": ("num", "um", "pixel pitch, with focal_mm"),
        "fov_deg": ("num", "deg", "field of view across the width, instead of a focal length"),
        "principal_point": ("pair", "px", "[u, v] of the optical axis, from the image's corner"),
        "frame_rate": ("num", "1/s", "frames per second, > 0"),
        "latency_frames": ("int", "frames", "frames between a picture and the input from it, >= 0"),
        "noise_px": ("num", "px", "standard deviation of each image coordinate, >= 0"),
    },
    "design": {
        "zeta": ("num", "", "target damping ratio of the linearised loop, > 0"),
        "settling_time": ("num", "s", "target settling time of the 2 % band, > 0"),
        "omega_max": ("num", "rad/s", "the actuator's limit on |omega|, > 0"),
        "no_crossing": ("bool", "", "the robot must not cross the line (overshoot of y)"),
        "poses": (
            "poses",
            "m, rad",
            "initial poses [y, theta] relative to the line to verify from",
        ),
    },
    "limits": {
        "y_min": ("num", "m", "lower lateral limit relative to the line, < 0"),
        "y_max": ("num", "m", "upper lateral limit relative to the line, > 0"),
        "omega_max": ("num", "rad/s", "the actuator's limit on |omega|, > 0"),
        "s_max": (
            "num",
            "m/s",
            "the limit on |s| when the speed is a control (linetrack endpoint), > 0",
        ),
    },
    "endpoint": {
        "siegwart_k_rho": ("num", "1/s", "textbook polar law, the book's gains: k_rho, > 0"),
        "siegwart_k_alpha": ("num", "1/s", "k_alpha, > 0"),
        "siegwart_k_beta": ("num", "1/s", "k_beta, < 0"),
        "corke_k_rho": ("num", "1/s", "the same law with Corke's gains: k_rho, > 0"),
        "corke_k_alpha": ("num", "1/s", "k_alpha, > 0"),
        "corke_k_beta": ("num", "1/s", "k_beta, < 0"),
        "aicardi_gamma": ("num", "1/s", "Aicardi et al.: u = gamma e cos(alpha), > 0"),
        "aicardi_k": ("num", "1/s", "Aicardi et al.: bearing gain k, > 0"),
        "aicardi_h": ("num", "", "Aicardi et al.: weight h of theta_A^2 in V, > 0"),
        "ours_k": ("num", "1/s", "ours: s = k p, the distance's rate, > 0"),
        "ours_lambda": (
            "num",
            "1/s",
            "ours: the bearing's rate, > 0 (E stays in the image if <= k a^3/(b^2 sqrt(a^2+b^2)))",
        ),
        "ours_k_theta": ("num", "1/s", "ours: the spin's heading gain, > 0"),
        "park_radius": (
            "num",
            "m",
            "ours: spin in place once E is this close, > 0 and below the image's half-extents",
        ),
        "n_u": ("int", "", "end-point positions across the image's width in the maps, >= 2"),
        "n_v": ("int", "", "end-point positions across the image's height, >= 2"),
        "n_theta": ("int", "", "initial headings in (-pi, pi], >= 4"),
        "horizon": ("num", "s", "length of each run of the maps before any longer look, > 0"),
        "dt": ("num", "s", "the maps' RK4 step, > 0"),
        "line_length": (
            "num",
            "m",
            "the camera loop measures the line's direction from E and the line point this far behind it, > 0",
        ),
        "seed": ("int", "", "seed of the noise"),
        "mpc_samples": ("int", "", "initial poses of the predictive reference's sample, >= 1"),
    },
    "direction": {
        "samson_k2": ("num", "1/m^2", "Samson's law: gain of y^2/2 in V, > 0"),
        "samson_k3": ("num", "1/m", "Samson's law: heading damping per metre travelled, > 0"),
        "gvf_ke": ("num", "1/m", "vector field: course slope, theta_d = -atan(k_e y), > 0"),
        "gvf_kd": ("num", "1/s", "vector field: heading-error gain, > 0"),
        "blf_k": ("num", "1/m", "barrier law: gain of the log barrier in V, > 0"),
        "blf_kh": ("num", "1/s", "barrier law: heading damping, > 0"),
        "ours_ke": ("num", "1/m", "ours: course slope, > 0"),
        "ours_kd": ("num", "1/s", "ours: heading-error gain, > 0"),
        "ours_alpha": (
            "num",
            "1/s",
            "ours: decay rate allowed to the barrier, dh/dt >= -alpha h, > 0",
        ),
        "margin": ("num", "m", "ours: the filter keeps this far inside each limit, >= 0"),
        "n_y": ("int", "", "initial offsets across the limits in the maps, >= 2"),
        "n_theta": ("int", "", "initial headings in (-pi, pi] in the maps, >= 4"),
        "horizon": ("num", "s", "length of each run of the maps before any longer look, > 0"),
        "dt": ("num", "s", "the maps' RK4 step, > 0"),
        "noise": ("num", "image units", "std of each image coordinate of the two points, >= 0"),
        "frame_rate": ("num", "1/s", "frames per second of the noisy, delayed loop, > 0"),
        "latency_frames": ("int", "frames", "latency of the noisy loop, >= 0"),
        "seed": ("int", "", "seed of the noise"),
        "mpc_n_y": ("int", "", "offsets of the predictive reference's sample, >= 1"),
        "mpc_n_theta": ("int", "", "headings of the predictive reference's sample, >= 1"),
    },
}

#: The values of ``[endpoint]`` that a scenario leaves out (``linetrack endpoint``).
ENDPOINT_DEFAULTS: dict[str, float | int] = {
    "siegwart_k_rho": 3.0,
    "siegwart_k_alpha": 8.0,
    "siegwart_k_beta": -1.5,
    "corke_k_rho": 1.0,
    "corke_k_alpha": 5.0,
    "corke_k_beta": -2.0,
    "aicardi_gamma": 1.0,
    "aicardi_k": 2.0,
    "aicardi_h": 1.0,
    "ours_k": 2.0,
    "ours_lambda": 2.5,
    "ours_k_theta": 4.0,
    "park_radius": 0.006,
    "n_u": 48,
    "n_v": 36,
    "n_theta": 64,
    "horizon": 20.0,
    "dt": 0.02,
    "line_length": 0.1,
    "seed": 20261215,
    "mpc_samples": 12,
}

#: The values of ``[direction]`` that a scenario leaves out (``linetrack direction``).
DIRECTION_DEFAULTS: dict[str, float | int] = {
    "samson_k2": 2.0,
    "samson_k3": 2.0,
    "gvf_ke": 1.25,
    "gvf_kd": 0.625,
    "blf_k": 1.0,
    "blf_kh": 0.75,
    "ours_ke": 1.25,
    "ours_kd": 0.625,
    "ours_alpha": 2.0,
    "margin": 0.0,
    "n_y": 200,
    "n_theta": 360,
    "horizon": 30.0,
    "dt": 0.02,
    "noise": 0.002,
    "frame_rate": 30.0,
    "latency_frames": 1,
    "seed": 20261214,
    "mpc_n_y": 3,
    "mpc_n_theta": 8,
}


@dataclass(frozen=True)
class Sensor:
    """A camera as its datasheet describes it (the ``[sensor]`` table).

    Image coordinates are pixels measured from the principal point, ``u``
    along the heading (the image's width), ``v`` to the right (its height);
    the model's focal length ``f`` is then ``focal_px`` (Eqs. 1-5 in pixels).

    Attributes
    ----------
    resolution : tuple of int
        Width and height [px].
    focal_px : float
        Focal length [px].
    principal_point : tuple of float
        The optical axis in the image, from its corner [px].
    frame_rate : float or None
        Frames per second.
    latency_frames : int
        Latency [frames].
    noise_px : float
        Noise on each image coordinate [px].
    """

    resolution: tuple[int, int]
    focal_px: float
    principal_point: tuple[float, float]
    frame_rate: float | None = None
    latency_frames: int = 0
    noise_px: float = 0.0

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(u_min, u_max, v_min, v_max)`` of the image, relative to the principal point [px]."""
        (w, hh), (cu, cv) = self.resolution, self.principal_point
        return (-cu, w - cu, -cv, hh - cv)

    def in_view(self, u, v):
        """Whether image points ``(u, v)`` (relative to the principal point) are in the image.

        Parameters
        ----------
        u, v : float or numpy.ndarray
            Image coordinates [px].

        Returns
        -------
        bool or numpy.ndarray
            Inside the rectangle (its edges included).
        """
        u0, u1, v0, v1 = self.bounds
        return (u >= u0) & (u <= u1) & (v >= v0) & (v <= v1)


@dataclass(frozen=True)
class DesignTargets:
    """What ``linetrack design`` is asked for (the ``[design]`` table).

    Attributes
    ----------
    zeta : float
        Damping ratio of the linearised loop.
    settling_time : float
        Settling time of the 2 % band [s].
    omega_max : float or None
        The actuator's limit [rad/s].
    no_crossing : bool
        The robot must not cross the line.
    poses : tuple of tuple
        Initial poses ``(y, theta)`` relative to the line to verify from.
    """

    zeta: float
    settling_time: float
    omega_max: float | None = None
    no_crossing: bool = True
    poses: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class Limits:
    """Lateral limits and the actuators' limits (the ``[limits]`` table).

    Attributes
    ----------
    y_min, y_max : float or None
        The robot must keep ``y_min < y < y_max`` relative to the line [m]
        (``linetrack direction``; both or neither).
    omega_max : float
        ``|omega| <= omega_max`` [rad/s].
    s_max : float or None
        ``|s| <= s_max`` when the speed is a control [m/s] (``linetrack endpoint``).
    """

    y_min: float | None
    y_max: float | None
    omega_max: float
    s_max: float | None = None


@dataclass(frozen=True)
class EndpointSettings:
    """Gains and study sizes of ``linetrack endpoint`` (the ``[endpoint]`` table).

    Attributes
    ----------
    siegwart_k_rho, siegwart_k_alpha, siegwart_k_beta : float
        The textbook polar law with the book's gains.
    corke_k_rho, corke_k_alpha, corke_k_beta : float
        The same law with Corke's gains.
    aicardi_gamma, aicardi_k, aicardi_h : float
        Aicardi et al.'s law.
    ours_k, ours_lambda, ours_k_theta, park_radius : float
        Ours: the distance's and the bearing's rates, the spin's gain, the spin's radius [m].
    n_u, n_v, n_theta : int
        Size of the grid of initial poses (end point in the image x heading).
    horizon, dt : float
        Length of each run before any longer look, and the RK4 step [s].
    line_length : float
        The camera loop's second line point lies this far behind E [m].
    seed : int
        Seed of the noise.
    mpc_samples : int
        Initial poses of the predictive reference's sample.
    """

    siegwart_k_rho: float
    siegwart_k_alpha: float
    siegwart_k_beta: float
    corke_k_rho: float
    corke_k_alpha: float
    corke_k_beta: float
    aicardi_gamma: float
    aicardi_k: float
    aicardi_h: float
    ours_k: float
    ours_lambda: float
    ours_k_theta: float
    park_radius: float
    n_u: int
    n_v: int
    n_theta: int
    horizon: float
    dt: float
    line_length: float
    seed: int
    mpc_samples: int


@dataclass(frozen=True)
class DirectionSettings:
    """Gains and study sizes of ``linetrack direction`` (the ``[direction]`` table).

    Attributes
    ----------
    samson_k2, samson_k3, gvf_ke, gvf_kd, blf_k, blf_kh, ours_ke, ours_kd, ours_alpha : float
        The controllers' gains (see :data:`OPTIONAL_SCHEMA`).
    margin : float
        How far inside each limit ours keeps [m].
    n_y, n_theta : int
        Size of the grid of initial poses.
    horizon, dt : float
        Length of each run before any longer look, and the RK4 step [s].
    noise : float
        Standard deviation of each image coordinate (units of ``camera.f``).
    frame_rate : float
        Frames per second of the noisy, delayed loop.
    latency_frames : int
        Its latency.
    seed : int
        Seed of the noise.
    mpc_n_y, mpc_n_theta : int
        Size of the predictive reference's sample of poses.
    """

    samson_k2: float
    samson_k3: float
    gvf_ke: float
    gvf_kd: float
    blf_k: float
    blf_kh: float
    ours_ke: float
    ours_kd: float
    ours_alpha: float
    margin: float
    n_y: int
    n_theta: int
    horizon: float
    dt: float
    noise: float
    frame_rate: float
    latency_frames: int
    seed: int
    mpc_n_y: int
    mpc_n_theta: int


@dataclass(frozen=True)
class Scenario:
    """A validated closed-loop scenario (all quantities in SI units).

    Attributes
    ----------
    name, description : str
        Labels.
    f, h : float
        Focal length and camera height (Eqs. 4-5).
    spacing : float
        Half the distance, along the line, between the two points of Eq. (6).
    s : float
        Translational speed (Eq. 10).
    K1, K2, K3 : float
        Gains (Eqs. 12, 14).
    x0, y0, theta0 : float
        Initial pose.
    line_point : tuple of float
        A point of the floor line.
    line_angle : float
        Direction of the line.
    horizon, dt, rtol, atol, settle_fraction : float
        Simulation settings.
    sensor : Sensor or None
        A pixel camera (then ``f`` is in pixels and the image bounds the view).
    design : DesignTargets or None
        Targets for ``linetrack design``.
    limits : Limits or None
        Lateral and actuator limits (``linetrack direction``).
    direction : DirectionSettings
        Gains and sizes of ``linetrack direction``.
    endpoint : EndpointSettings
        Gains and sizes of ``linetrack endpoint``.
    """

    name: str
    description: str
    f: float
    h: float
    spacing: float
    s: float
    K1: float
    K2: float
    K3: float
    x0: float
    y0: float
    theta0: float
    line_point: tuple[float, float]
    line_angle: float
    horizon: float
    dt: float
    rtol: float
    atol: float
    settle_fraction: float
    sensor: Sensor | None = None
    design: DesignTargets | None = None
    limits: Limits | None = None
    direction: DirectionSettings = DirectionSettings(**DIRECTION_DEFAULTS)  # type: ignore[arg-type]
    endpoint: EndpointSettings = EndpointSettings(**ENDPOINT_DEFAULTS)  # type: ignore[arg-type]

    @property
    def params(self) -> dict[str, float]:
        """The closed loop's parameters ``K1, K2, K3, f, h, s`` (Eqs. 11, 14)."""
        return {"K1": self.K1, "K2": self.K2, "K3": self.K3, "f": self.f, "h": self.h, "s": self.s}

    def to_line_frame(self, x, y, theta):
        """World poses in line coordinates: along the line, across it, heading relative to it.

        In this frame the line is the paper's ``y = 0`` travelled towards
        ``+x``; every study that works in it gives the same numbers for a
        rotated or shifted line. Works on floats and on numpy arrays.

        Parameters
        ----------
        x, y, theta : float or numpy.ndarray
            World pose(s).

        Returns
        -------
        tuple
            ``(along, across, heading)``, the heading wrapped to ``[-pi, pi]``
            (unchanged when it is already inside).
        """
        px, py = self.line_point
        ca, sa = math.cos(self.line_angle), math.sin(self.line_angle)
        dx, dy = x - px, y - py
        d = theta - self.line_angle
        return dx * ca + dy * sa, -dx * sa + dy * ca, d - 2 * math.pi * np.round(d / (2 * math.pi))

    @property
    def line_frame_pose(self) -> tuple[float, float, float]:
        """The initial pose in line coordinates (see :meth:`to_line_frame`)."""
        return tuple(float(v) for v in self.to_line_frame(self.x0, self.y0, self.theta0))

    @property
    def relative_pose(self) -> tuple[float, float]:
        """Initial heading and signed distance relative to the line: the paper's ``(theta, y)``."""
        _, dist, rel = self.line_frame_pose
        return rel, dist

    @property
    def n_samples(self) -> int:
        """Number of output samples, ``t = 0, dt, ..., horizon``."""
        return math.floor(self.horizon / self.dt + 1e-9) + 1

    def to_dict(self) -> dict[str, Any]:
        """The scenario in the file's layout (tables and keys of :data:`SCHEMA`)."""
        return {
            "name": self.name,
            "description": self.description,
            "camera": {"f": self.f, "h": self.h, "spacing": self.spacing},
            "robot": {"s": self.s},
            "gains": {"K1": self.K1, "K2": self.K2, "K3": self.K3},
            "initial": {"x": self.x0, "y": self.y0, "theta": self.theta0},
            "line": {"point": list(self.line_point), "angle": self.line_angle},
            "simulation": {
                "horizon": self.horizon,
                "dt": self.dt,
                "rtol": self.rtol,
                "atol": self.atol,
                "settle_fraction": self.settle_fraction,
            },
            **({"sensor": _sensor_dict(self.sensor)} if self.sensor else {}),
            **({"design": _design_dict(self.design)} if self.design else {}),
            **(
                {"limits": {k: v for k, v in vars(self.limits).items() if v is not None}}
                if self.limits
                else {}
            ),
            **(
                {"endpoint": dict(vars(self.endpoint))}
                if self.endpoint != EndpointSettings(**ENDPOINT_DEFAULTS)  # type: ignore[arg-type]
                else {}
            ),
            **(
                {"direction": dict(vars(self.direction))}
                if self.direction != DirectionSettings(**DIRECTION_DEFAULTS)  # type: ignore[arg-type]
                else {}
            ),
        }


def _sensor_dict(sn: Sensor) -> dict[str, Any]:
    out: dict[str, Any] = {
        "resolution": list(sn.resolution),
        "focal_px": sn.focal_px,
        "principal_point": list(sn.principal_point),
        "latency_frames": sn.latency_frames,
        "noise_px": sn.noise_px,
    }
    if sn.frame_rate is not None:
        out["frame_rate"] = sn.frame_rate
    return out


def _design_dict(d: DesignTargets) -> dict[str, Any]:
    out: dict[str, Any] = {"zeta": d.zeta, "settling_time": d.settling_time}
    if d.omega_max is not None:
        out["omega_max"] = d.omega_max
    out["no_crossing"] = d.no_crossing
    if d.poses:
        out["poses"] = [list(p) for p in d.poses]
    return out


def _paper_dict() -> dict[str, Any]:
    from ..inputs import load_toml

    packaged = resources.files("linetrack_analysis").joinpath("scenarios/paper.toml")
    with resources.as_file(packaged) as path:
        return load_toml(path, "the packaged paper.toml")


def _key(table: str, key: str) -> str:
    return f"{table}.{key}" if table else key


def _check_value(table: str, key: str, kind: str, value: Any) -> Any:
    name = _key(table, key)
    if kind == "str":
        if not isinstance(value, str):
            raise ScenarioError(f"{name} = {value!r}: must be a string")
        return value
    if kind == "pair":
        if not (isinstance(value, list) and len(value) == 2):
            raise ScenarioError(f"{name} = {value!r}: must be a list of two numbers [x, y]")
        return tuple(_check_value(table, f"{key}[{i}]", "num", v) for i, v in enumerate(value))
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(f"{name} = {value!r}: must be a number")
    value = float(value)
    if not math.isfinite(value):
        raise ScenarioError(f"{name} = {value!r}: must be finite (no NaN or infinity)")
    return value


def _merge(base: dict[str, Any], user: dict[str, Any]) -> dict[str, Any]:
    merged = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
    for key, value in user.items():
        if key in OPTIONAL_SCHEMA:
            continue  # read by _optional_tables from the user's own data
        if key not in SCHEMA and key not in SCHEMA[""]:
            known = ", ".join([*SCHEMA[""], *(f"[{k}]" for k in (*SCHEMA, *OPTIONAL_SCHEMA) if k)])
            raise ScenarioError(f"{key} = {value!r}: unknown key or table (known: {known})")
        if key in SCHEMA[""]:
            merged[key] = value
            continue
        if not isinstance(value, dict):
            raise ScenarioError(f"{key} = {value!r}: must be a table [{key}]")
        for sub, subval in value.items():
            if sub not in SCHEMA[key]:
                known = ", ".join(SCHEMA[key])
                raise ScenarioError(
                    f"{key}.{sub} = {subval!r}: unknown key (known in [{key}]: {known})"
                )
            merged[key][sub] = subval
    return merged


def _optional(table: str, data: dict[str, Any]) -> dict[str, Any]:
    raw = data.get(table)
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise ScenarioError(f"{table} = {raw!r}: must be a table [{table}]")
    out = {}
    for key, value in raw.items():
        if key not in OPTIONAL_SCHEMA[table]:
            known = ", ".join(OPTIONAL_SCHEMA[table])
            raise ScenarioError(
                f"{table}.{key} = {value!r}: unknown key (known in [{table}]: {known})"
            )
        kind = OPTIONAL_SCHEMA[table][key][0]
        name = f"{table}.{key}"
        if kind == "intpair":
            if not (
                isinstance(value, list)
                and len(value) == 2
                and all(isinstance(x, int) and not isinstance(x, bool) and x > 0 for x in value)
            ):
                raise ScenarioError(
                    f"{name} = {value!r}: must be [width, height], positive integers"
                )
            lo, hi = RANGES.get(name, (-math.inf, math.inf))
            if not all(lo <= x <= hi for x in value):
                raise ScenarioError(
                    f"{name} = {value!r}: width and height must be in [{lo:g}, {hi:g}]"
                )
            value = (int(value[0]), int(value[1]))
        elif kind == "int":
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise ScenarioError(f"{name} = {value!r}: must be an integer >= 0")
            why = check_range(name, value) if name in RANGES else None
            if why:
                raise ScenarioError(why)
        elif kind == "bool":
            if not isinstance(value, bool):
                raise ScenarioError(f"{name} = {value!r}: must be true or false")
        elif kind == "poses":
            if not (isinstance(value, list) and value and all(isinstance(p, list) for p in value)):
                raise ScenarioError(f"{name} = {value!r}: must be a list of [y, theta] poses")
            value = tuple(
                _check_value(table, f"{key}[{i}]", "pair", p) for i, p in enumerate(value)
            )
            for y_, th in value:
                for sub, val in (("pose.y", y_), ("initial.theta", th)):
                    why = check_range(sub, val)
                    if why:
                        raise ScenarioError(f"{name}: {why}")
                if abs(th) >= math.pi / 2:
                    raise ScenarioError(
                        f"{name} = {list(map(list, value))!r}: every heading must satisfy |theta| < pi/2"
                    )
        else:
            value = _check_value(table, key, kind, value)
            for item in value if isinstance(value, tuple) else (value,):
                why = check_range(name, item) if name in RANGES else None
                if why:
                    raise ScenarioError(why)
        out[key] = value
    return out


def _focal_source(v: dict[str, Any]) -> str:
    """The ``[sensor]`` keys the focal length (and so ``camera.f``) comes from, with their values."""
    if "focal_px" in v:
        return f"sensor.focal_px = {v['focal_px']!r}"
    if "focal_mm" in v:
        return (
            f"sensor.focal_mm = {v['focal_mm']!r} with sensor.pixel_pitch_um = "
            f"{v['pixel_pitch_um']!r}"
        )
    return f"sensor.resolution = {list(v['resolution'])!r} with sensor.fov_deg = {v['fov_deg']!r}"


def _sensor(data: dict[str, Any]) -> tuple[Sensor, str] | None:
    """The ``[sensor]`` table and the keys its focal length comes from (see :func:`_focal_source`)."""
    v = _optional("sensor", data)
    if not v:
        return None
    if "resolution" not in v:
        raise ScenarioError("[sensor]: needs sensor.resolution = [width, height]")
    given = [k for k in ("focal_px", "focal_mm", "fov_deg") if k in v]
    if len(given) != 1:
        raise ScenarioError(
            f"[sensor]: give exactly one of sensor.focal_px, sensor.focal_mm (with "
            f"sensor.pixel_pitch_um) or sensor.fov_deg (given: {', '.join(given) or 'none'})"
        )
    if ("focal_mm" in v) != ("pixel_pitch_um" in v):
        raise ScenarioError("[sensor]: sensor.focal_mm and sensor.pixel_pitch_um go together")
    for key in ("focal_px", "focal_mm", "pixel_pitch_um", "frame_rate"):
        if key in v and v[key] <= 0:
            raise ScenarioError(f"sensor.{key} = {v[key]!r}: must be > 0")
    if "fov_deg" in v and not 0 < v["fov_deg"] < 180:
        raise ScenarioError(f"sensor.fov_deg = {v['fov_deg']!r}: must be in (0, 180)")
    if v.get("noise_px", 0.0) < 0:
        raise ScenarioError(f"sensor.noise_px = {v['noise_px']!r}: must be >= 0")
    width, height = v["resolution"]
    if "focal_px" in v:
        focal = v["focal_px"]
    elif "focal_mm" in v:
        focal = v["focal_mm"] * 1e3 / v["pixel_pitch_um"]
    else:
        focal = (width / 2) / math.tan(math.radians(v["fov_deg"]) / 2)
    source = _focal_source(v)
    if "focal_px" not in v:  # a derived focal length: its range is that of sensor.focal_px
        lo, hi = RANGES["sensor.focal_px"]
        if not lo <= focal <= hi:
            raise ScenarioError(
                f"{source}: give a focal length of {focal:.6g} px, which must be in "
                f"[{lo:g}, {hi:g}] (the range of sensor.focal_px)"
            )
    centre = v.get("principal_point", (width / 2, height / 2))
    if not (0 <= centre[0] <= width and 0 <= centre[1] <= height):
        raise ScenarioError(
            f"sensor.principal_point = {list(centre)!r}: must lie in the {width} x {height} image"
        )
    sensor = Sensor(
        resolution=(width, height),
        focal_px=float(focal),
        principal_point=(float(centre[0]), float(centre[1])),
        frame_rate=v.get("frame_rate"),
        latency_frames=int(v.get("latency_frames", 0)),
        noise_px=float(v.get("noise_px", 0.0)),
    )
    return sensor, source


def _design(data: dict[str, Any]) -> DesignTargets | None:
    v = _optional("design", data)
    if not v:
        return None
    for key in ("zeta", "settling_time"):
        if key not in v:
            raise ScenarioError(f"[design]: needs design.{key}")
    for key in ("zeta", "settling_time", "omega_max"):
        if key in v and v[key] <= 0:
            raise ScenarioError(f"design.{key} = {v[key]!r}: must be > 0")
    no_crossing = v.get("no_crossing", True)
    if no_crossing and v["zeta"] < 1:
        raise ScenarioError(
            f"design.zeta = {v['zeta']!r}: with design.no_crossing = true the target contradicts "
            f"itself (a linearised loop with zeta < 1 crosses the line); ask for zeta >= 1 or "
            f"no_crossing = false"
        )
    return DesignTargets(
        zeta=v["zeta"],
        settling_time=v["settling_time"],
        omega_max=v.get("omega_max"),
        no_crossing=no_crossing,
        poses=v.get("poses", ()),
    )


def _limits(data: dict[str, Any]) -> Limits | None:
    v = _optional("limits", data)
    if not v:
        return None
    if "omega_max" not in v:
        raise ScenarioError("[limits]: needs limits.omega_max")
    if ("y_min" in v) != ("y_max" in v):
        missing = "y_max" if "y_min" in v else "y_min"
        raise ScenarioError(f"[limits]: needs limits.{missing} with the other lateral limit")
    if "y_min" in v and not v["y_min"] < 0:
        raise ScenarioError(f"limits.y_min = {v['y_min']!r}: must be < 0 (the line is inside)")
    if "y_max" in v and not v["y_max"] > 0:
        raise ScenarioError(f"limits.y_max = {v['y_max']!r}: must be > 0 (the line is inside)")
    for key in ("omega_max", "s_max"):
        if key in v and not v[key] > 0:
            raise ScenarioError(f"limits.{key} = {v[key]!r}: must be > 0")
    return Limits(
        y_min=v.get("y_min"), y_max=v.get("y_max"), omega_max=v["omega_max"], s_max=v.get("s_max")
    )


_ENDPOINT_MINIMUM = {"n_u": 2, "n_v": 2, "n_theta": 4, "mpc_samples": 1}


def _endpoint(data: dict[str, Any]) -> EndpointSettings:
    v = {**ENDPOINT_DEFAULTS, **_optional("endpoint", data)}
    for key, value in v.items():
        if key in _ENDPOINT_MINIMUM:
            if value < _ENDPOINT_MINIMUM[key]:
                raise ScenarioError(
                    f"endpoint.{key} = {value!r}: must be >= {_ENDPOINT_MINIMUM[key]}"
                )
        elif key.endswith("_k_beta"):
            if not value < 0:
                raise ScenarioError(f"endpoint.{key} = {value!r}: must be < 0")
        elif key != "seed" and not value > 0:
            raise ScenarioError(f"endpoint.{key} = {value!r}: must be > 0")
    if v["dt"] > v["horizon"]:
        raise ScenarioError(
            f"endpoint.dt = {v['dt']!r}: must be <= endpoint.horizon = {v['horizon']!r}"
        )
    if v["n_u"] * v["n_v"] * v["n_theta"] > 10_000_000:
        raise ScenarioError(
            f"endpoint.n_u = {v['n_u']!r}: with endpoint.n_v = {v['n_v']!r} and endpoint.n_theta "
            f"= {v['n_theta']!r} more than 10^7 initial poses"
        )
    if v["horizon"] / v["dt"] > _MAX_SAMPLES:
        raise ScenarioError(
            f"endpoint.dt = {v['dt']!r}: more than {_MAX_SAMPLES} steps over endpoint.horizon"
        )
    return EndpointSettings(**v)


_DIRECTION_MINIMUM = {"n_y": 2, "n_theta": 4, "mpc_n_y": 1, "mpc_n_theta": 1}


def _direction(data: dict[str, Any]) -> DirectionSettings:
    v = {**DIRECTION_DEFAULTS, **_optional("direction", data)}
    for key, value in v.items():
        if key in _DIRECTION_MINIMUM:
            if value < _DIRECTION_MINIMUM[key]:
                raise ScenarioError(
                    f"direction.{key} = {value!r}: must be >= {_DIRECTION_MINIMUM[key]}"
                )
        elif key in ("margin", "noise"):
            if value < 0:
                raise ScenarioError(f"direction.{key} = {value!r}: must be >= 0")
        elif key not in ("seed", "latency_frames") and value <= 0:
            raise ScenarioError(f"direction.{key} = {value!r}: must be > 0")
    if v["dt"] > v["horizon"]:
        raise ScenarioError(
            f"direction.dt = {v['dt']!r}: must be <= direction.horizon = {v['horizon']!r}"
        )
    if v["n_y"] * v["n_theta"] > 10_000_000:
        raise ScenarioError(
            f"direction.n_y = {v['n_y']!r}: with direction.n_theta = {v['n_theta']!r} more than "
            "10^7 initial poses"
        )
    if v["horizon"] / v["dt"] > _MAX_SAMPLES:
        raise ScenarioError(
            f"direction.dt = {v['dt']!r}: more than {_MAX_SAMPLES} steps over direction.horizon"
        )
    return DirectionSettings(**v)


def scenario_from_dict(data: dict[str, Any], *, base: dict[str, Any] | None = None) -> Scenario:
    """Validate a scenario given as nested dicts (the TOML layout).

    Parameters
    ----------
    data : dict
        Any subset of the keys of :data:`SCHEMA`.
    base : dict, optional
        Values for the keys ``data`` leaves out; the paper's by default.

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    ScenarioError
        Naming the first offending key and its value.

    Warns
    -----
    ScenarioWarning
        When ``s = 0`` (Eq. 16 then no longer forces ``c3 -> 0``).
    """
    sensor_and_source = _sensor(data)
    sensor, focal_source = sensor_and_source or (None, "")
    design = _design(data)
    limits = _limits(data)
    direction = _direction(data)
    endpoint = _endpoint(data)
    if sensor is not None:
        camera = data.get("camera")
        if camera is not None and not isinstance(camera, dict):  # merged into below: a table
            raise ScenarioError(f"camera = {camera!r}: must be a table [camera]")
        if "f" in (camera or {}):
            raise ScenarioError(
                f"camera.f = {data['camera']['f']!r}: with a [sensor] the focal length follows from "
                f"it (sensor.focal_px, focal_mm and pixel_pitch_um, or fov_deg); leave camera.f out"
            )
        data = {**data, "camera": {**(data.get("camera") or {}), "f": sensor.focal_px}}
    merged = _merge(base if base is not None else _paper_dict(), data)
    values: dict[str, Any] = {}
    for table, keys in SCHEMA.items():
        for key, (kind, _unit, _doc) in keys.items():
            raw = merged[key] if not table else merged[table][key]
            values[_key(table, key)] = _check_value(table, key, kind, raw)
    v = values
    for key, val in v.items():  # the accepted ranges (limits.RANGES)
        if key in RANGES:
            for item in val if isinstance(val, tuple) else (val,):
                why = check_range(key, item)
                if why and key == "camera.f" and sensor is not None:  # derived: name the source
                    raise ScenarioError(
                        f"{focal_source}: gives camera.f = {why.split(' = ', 1)[1]}"
                    )
                if why:
                    raise ScenarioError(why)
    for key in ("camera.f", "camera.h", "camera.spacing", "gains.K1", "gains.K2", "gains.K3"):
        if v[key] <= 0:
            raise ScenarioError(f"{key} = {v[key]!r}: must be > 0")
    for key in ("simulation.horizon", "simulation.dt", "simulation.rtol", "simulation.atol"):
        if v[key] <= 0:
            raise ScenarioError(f"{key} = {v[key]!r}: must be > 0")
    if v["simulation.dt"] > v["simulation.horizon"]:
        raise ScenarioError(
            f"simulation.dt = {v['simulation.dt']!r}: must be <= simulation.horizon = {v['simulation.horizon']!r}"
        )
    if v["simulation.horizon"] / v["simulation.dt"] > _MAX_SAMPLES:
        raise ScenarioError(
            f"simulation.dt = {v['simulation.dt']!r}: gives more than {_MAX_SAMPLES} samples over the horizon"
        )
    if not 0 < v["simulation.settle_fraction"] < 1:
        raise ScenarioError(
            f"simulation.settle_fraction = {v['simulation.settle_fraction']!r}: must be in (0, 1)"
        )
    scenario = Scenario(
        name=v["name"],
        description=v["description"],
        f=v["camera.f"],
        h=v["camera.h"],
        spacing=v["camera.spacing"],
        s=v["robot.s"],
        K1=v["gains.K1"],
        K2=v["gains.K2"],
        K3=v["gains.K3"],
        x0=v["initial.x"],
        y0=v["initial.y"],
        theta0=v["initial.theta"],
        line_point=v["line.point"],
        line_angle=v["line.angle"],
        horizon=v["simulation.horizon"],
        dt=v["simulation.dt"],
        rtol=v["simulation.rtol"],
        atol=v["simulation.atol"],
        settle_fraction=v["simulation.settle_fraction"],
        sensor=sensor,
        design=design,
        limits=limits,
        direction=direction,
        endpoint=endpoint,
    )
    from .linear_forms import time_scale_problem  # the closed forms (sympy, numpy only)

    why = time_scale_problem(
        np.array([[scenario.K1, scenario.K2, scenario.K3, scenario.f, scenario.h, scenario.s]]),
        scenario.horizon,
    )
    if why:
        focal = f"camera.f (from {focal_source})" if sensor is not None else "camera.f"
        raise ScenarioError(f"gains, {focal} / camera.h, robot.s and simulation.horizon: {why}")
    rel, _ = scenario.relative_pose
    if abs(rel) >= math.pi / 2:
        raise ScenarioError(
            f"initial.theta = {scenario.theta0!r}: the heading relative to the line is {rel:.6g} rad, "
            "but |theta| < pi/2 is needed (the line would be parallel to the image's v axis)"
        )
    if scenario.s == 0:
        warnings.warn(
            "robot.s = 0.0: allowed, but the convergence argument needs s != 0 (Eq. 16); "
            "c3 will not be driven to 0",
            ScenarioWarning,
            stacklevel=2,
        )
    return scenario


def paper_scenario() -> Scenario:
    """The paper's Section V scenario (the default of every command).

    Returns
    -------
    Scenario
        ``f = h = 1``, ``s = 0.5``, ``(K1, K2, K3) = (0.1, 3, 10)``,
        ``(x, y, theta) = (0, -0.71, -0.78)``, line ``y = 0``, 20 s.

    Examples
    --------
    >>> sc = paper_scenario()
    >>> (sc.K1, sc.K2, sc.K3), sc.s
    ((0.1, 3.0, 10.0), 0.5)
    """
    return scenario_from_dict({})


def load_scenario(path: str | Path | None) -> Scenario:
    """Read and validate a scenario file; ``None`` gives the paper's.

    Parameters
    ----------
    path : str or pathlib.Path or None
        A TOML file with any subset of the keys of :data:`SCHEMA`.

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    ScenarioError
        For an unreadable file, bad TOML, or any invalid key or value.
    """
    if path is None:
        return paper_scenario()
    from ..inputs import InputFileError, load_toml

    try:
        data = load_toml(path, "--scenario")
    except InputFileError as exc:
        raise ScenarioError(str(exc)) from None
    if "name" not in data:  # a file of one's own is not "paper": it is named after itself
        data = {"name": Path(path).stem, **data}
    return scenario_from_dict(data)
