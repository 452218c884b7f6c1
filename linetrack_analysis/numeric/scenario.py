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
    "SCHEMA",
    "Scenario",
    "ScenarioError",
    "ScenarioWarning",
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
        }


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
        if key not in SCHEMA and key not in SCHEMA[""]:
            known = ", ".join([*SCHEMA[""], *(f"[{k}]" for k in SCHEMA if k)])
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
    )
    from .linearization import time_scale_problem  # the closed forms (sympy, numpy)

    why = time_scale_problem(
        np.array([[scenario.K1, scenario.K2, scenario.K3, scenario.f, scenario.h, scenario.s]]),
        scenario.horizon,
    )
    if why:
        raise ScenarioError(f"gains, camera.f / camera.h, robot.s and simulation.horizon: {why}")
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
