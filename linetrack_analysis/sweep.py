r"""Gain sweeps over (K1, K2, K3, s): convergence and overshoot, linear and nonlinear.

For every grid point (and every initial pose of the grid file):

*linear* (the linearisation of Eqs. 11 + 14 at ``c = 0``, :mod:`.linearization`)
    poles, the slowest pole, :math:`\omega_n`, :math:`\zeta`, the damping
    class, and the overshoot and settling of the linear free response
    :math:`e^{At}c_0`, all from closed forms derived by sympy (checked
    against python-control on a sample, :func:`check_linear_against_control`);
*nonlinear* (the full closed loop, :mod:`.batch`)
    converged or not, the settling time, the overshoot of c1, c3, y and
    theta, the peak :math:`|\omega|`.

Overshoot and settling follow :mod:`.metrics` (regulation to zero). For
the linear response, ``y`` and ``theta`` are taken to first order,
:math:`y \approx -c_3 h/f` and :math:`\theta \approx -c_1`, so their
overshoots are those of ``c3`` and ``c1``. A row is flagged ``disagree``
where the linear and the nonlinear loop disagree on whether ``y`` overshoots
(one above ``overshoot_tol``, the other not).

The best gains are those with the fastest nonlinear settling among the grid
points that converge from every initial pose with no overshoot of ``y``
(at most ``overshoot_tol``) and peak :math:`|\omega|` at most ``omega_max``.

Every sweep validates its batch simulator: a random sample of the grid plus
its stiffest corner (largest :math:`K_2`, smallest :math:`K_1, K_3, s`) and its
least damped corner are integrated again by CVODES at tight tolerance, and
the largest difference in c1, c3 is reported.
"""

from __future__ import annotations

import itertools
import math
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from . import batch, linearization, metrics, simulation
from .scenario import Scenario

__all__ = [
    "CSV_COLUMNS",
    "GRID_SCHEMA",
    "Grid",
    "GridError",
    "SweepResult",
    "check_linear_against_control",
    "default_grid",
    "estimate",
    "grid_from_dict",
    "load_grid",
    "run_sweep",
    "write_csv",
]


class GridError(ValueError):
    """An invalid grid file; the message names the key and the value."""


GRID_SCHEMA: dict[str, dict[str, str]] = {
    "K1": {"min": "num", "max": "num", "count": "int", "spacing": "str", "values": "list"},
    "K2": {"min": "num", "max": "num", "count": "int", "spacing": "str", "values": "list"},
    "K3": {"min": "num", "max": "num", "count": "int", "spacing": "str", "values": "list"},
    "s": {"min": "num", "max": "num", "count": "int", "spacing": "str", "values": "list"},
    "initial": {"poses": "list"},
    "limits": {"omega_max": "num", "overshoot_tol": "num", "max_memory_mb": "num"},
    "integration": {"rtol": "num", "atol": "num", "validate": "int", "chunk": "int"},
}
AXES = ("K1", "K2", "K3", "s")
CSV_COLUMNS = (
    "K1", "K2", "K3", "s", "ic",
    "zeta", "omega_n", "slowest_pole", "damping",
    "linear_overshoot_c1", "linear_overshoot_c3", "linear_settling_time",
    "converged", "status", "settling_time",
    "overshoot_c1", "overshoot_c3", "overshoot_y", "overshoot_theta", "peak_omega",
    "disagree",
)  # fmt: skip
_BYTES_PER_LOOP = 8 * (len(CSV_COLUMNS) + len(batch.METRIC_COLUMNS) + 16) + 200


@dataclass(frozen=True)
class Grid:
    """A validated sweep grid.

    Attributes
    ----------
    axes : dict
        ``{"K1": array, "K2": array, "K3": array, "s": array}``.
    poses : list of tuple
        Initial poses ``(y, theta)`` relative to the line; empty means the
        scenario's.
    omega_max, overshoot_tol, max_memory_mb : float
        Limits.
    rtol, atol : float
        Batch integrator tolerances.
    validate : int
        Grid points checked against the reference (plus two corners).
    chunk : int
        Loops per batch call.
    """

    axes: dict[str, np.ndarray]
    poses: list[tuple[float, float]]
    omega_max: float = 1.0
    overshoot_tol: float = 1e-3
    max_memory_mb: float = 2048.0
    rtol: float = 1e-8
    atol: float = 5e-10
    validate: int = 40
    chunk: int = 20000

    @property
    def n_points(self) -> int:
        """Number of grid points."""
        return math.prod(len(v) for v in self.axes.values())


def _number(key: str, value: Any, kind: str) -> Any:
    if kind == "str":
        if not isinstance(value, str):
            raise GridError(f"{key} = {value!r}: must be a string")
        return value
    if kind == "list":
        if not isinstance(value, list):
            raise GridError(f"{key} = {value!r}: must be a list")
        return value
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or (kind == "int" and not isinstance(value, int))
    ):
        raise GridError(
            f"{key} = {value!r}: must be {'an integer' if kind == 'int' else 'a number'}"
        )
    if not math.isfinite(float(value)):
        raise GridError(f"{key} = {value!r}: must be finite")
    return value


def _axis(name: str, spec: dict[str, Any]) -> np.ndarray:
    if "values" in spec:
        extra = set(spec) - {"values"}
        if extra:
            raise GridError(
                f"{name}.values: give either values or min/max/count, not also {sorted(extra)}"
            )
        vals = [_number(f"{name}.values[{i}]", v, "num") for i, v in enumerate(spec["values"])]
        if not vals:
            raise GridError(f"{name}.values = []: the axis is empty")
        arr = np.array(sorted(set(float(v) for v in vals)))
    else:
        for key in ("min", "max", "count"):
            if key not in spec:
                raise GridError(f"{name}.{key}: missing (give min, max, count, or values)")
        lo, hi, n = float(spec["min"]), float(spec["max"]), spec["count"]
        spacing = spec.get("spacing", "log")
        if n < 1:
            raise GridError(f"{name}.count = {n!r}: the axis is empty")
        if spacing not in ("log", "linear"):
            raise GridError(f"{name}.spacing = {spacing!r}: must be 'log' or 'linear'")
        if hi < lo:
            raise GridError(f"{name}.max = {hi!r}: must be >= {name}.min = {lo!r}")
        if lo <= 0:
            raise GridError(f"{name}.min = {lo!r}: must be > 0")
        arr = np.geomspace(lo, hi, n) if spacing == "log" else np.linspace(lo, hi, n)
    bad = arr[arr <= 0]
    if bad.size:
        raise GridError(f"{name}: value {bad[0]!r} must be > 0")
    return arr


def grid_from_dict(data: dict[str, Any]) -> Grid:
    """Validate a grid given as nested dicts (the TOML layout; see :data:`GRID_SCHEMA`).

    Parameters
    ----------
    data : dict
        Tables ``K1, K2, K3, s`` (each ``values`` or ``min, max, count,
        spacing``) and optional ``initial``, ``limits``, ``integration``.

    Returns
    -------
    Grid
        The grid (it implements no equation).

    Raises
    ------
    GridError
        Naming the offending key and value.
    """
    for table, value in data.items():
        if table not in GRID_SCHEMA:
            raise GridError(f"{table} = {value!r}: unknown table (known: {', '.join(GRID_SCHEMA)})")
        if not isinstance(value, dict):
            raise GridError(f"{table} = {value!r}: must be a table [{table}]")
        for key, v in value.items():
            if key not in GRID_SCHEMA[table]:
                raise GridError(
                    f"{table}.{key} = {v!r}: unknown key (known: {', '.join(GRID_SCHEMA[table])})"
                )
            _number(f"{table}.{key}", v, GRID_SCHEMA[table][key])
    for name in AXES:
        if name not in data:
            raise GridError(f"[{name}]: missing table")
    axes = {name: _axis(name, data[name]) for name in AXES}
    poses = []
    for i, pose in enumerate(data.get("initial", {}).get("poses", [])):
        if not (isinstance(pose, list) and len(pose) == 2):
            raise GridError(f"initial.poses[{i}] = {pose!r}: must be [y, theta]")
        yv, th = (float(_number(f"initial.poses[{i}]", v, "num")) for v in pose)
        if abs(th) >= math.pi / 2:
            raise GridError(f"initial.poses[{i}] = {pose!r}: |theta| must be < pi/2")
        poses.append((yv, th))
    lim = data.get("limits", {})
    integ = data.get("integration", {})
    grid = Grid(
        axes=axes,
        poses=poses,
        omega_max=float(lim.get("omega_max", 1.0)),
        overshoot_tol=float(lim.get("overshoot_tol", 1e-3)),
        max_memory_mb=float(lim.get("max_memory_mb", 2048.0)),
        rtol=float(integ.get("rtol", 1e-8)),
        atol=float(integ.get("atol", 5e-10)),
        validate=int(integ.get("validate", 40)),
        chunk=int(integ.get("chunk", 20000)),
    )
    for key, val in (
        ("limits.omega_max", grid.omega_max),
        ("limits.overshoot_tol", grid.overshoot_tol),
        ("limits.max_memory_mb", grid.max_memory_mb),
        ("integration.rtol", grid.rtol),
        ("integration.atol", grid.atol),
        ("integration.chunk", grid.chunk),
    ):
        if val <= 0:
            raise GridError(f"{key} = {val!r}: must be > 0")
    if grid.validate < 0:
        raise GridError(f"integration.validate = {grid.validate!r}: must be >= 0")
    n_loops = grid.n_points * max(1, len(poses))
    mem = estimate(grid)["memory_mb"]
    if mem > grid.max_memory_mb:
        raise GridError(
            f"limits.max_memory_mb = {grid.max_memory_mb!r}: the grid needs about {mem:.0f} MB "
            f"for {n_loops} closed loops; shrink the grid or raise the limit"
        )
    return grid


def default_grid() -> Grid:
    """The packaged default grid, ``scenarios/grid.toml`` (around the paper's gains; no equation).

    Returns
    -------
    Grid
        5 x 11 x 11 x 4 points containing the paper's (0.1, 3, 10, 0.5).
    """
    text = resources.files("linetrack_analysis").joinpath("scenarios/grid.toml").read_text("utf-8")
    return grid_from_dict(tomllib.loads(text))


def load_grid(path: str | Path | None) -> Grid:
    """Read and validate a grid file; ``None`` gives :func:`default_grid` (no equation).

    Parameters
    ----------
    path : str or pathlib.Path or None
        A TOML file.

    Returns
    -------
    Grid
        The grid.

    Raises
    ------
    GridError
        For an unreadable file, bad TOML or an invalid grid.
    """
    if path is None:
        return default_grid()
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise GridError(f"--grid = {str(p)!r}: cannot read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise GridError(f"--grid = {str(p)!r}: not valid TOML ({exc})") from None
    return grid_from_dict(data)


def estimate(grid: Grid, loops_per_second: float | None = None) -> dict[str, float]:
    """Memory and time a sweep will need (no equation).

    Parameters
    ----------
    grid : Grid
        The grid.
    loops_per_second : float, optional
        A measured rate; without it the time is not estimated.

    Returns
    -------
    dict
        ``loops``, ``memory_mb`` (results plus one chunk's buffers) and
        ``seconds`` (NaN without a rate).
    """
    n = grid.n_points * max(1, len(grid.poses))
    chunk = min(grid.chunk, n)
    lin_buffer = chunk * 2 * 2001 * 16 * 2  # the linear response of one chunk (complex)
    mem = (n * _BYTES_PER_LOOP + lin_buffer) / 2**20
    sec = n / loops_per_second if loops_per_second else float("nan")
    return {"loops": float(n), "memory_mb": mem, "seconds": sec}


@dataclass
class SweepResult:
    """The rows of a sweep and what it found.

    Attributes
    ----------
    rows : dict of numpy.ndarray
        One array per :data:`CSV_COLUMNS` entry.
    best : dict or None
        The best grid point by the documented criterion, or None.
    paper : dict
        The same figures at the scenario's own gains.
    validation : dict
        Batch simulator against the reference: sample size, max error.
    timing : dict
        Seconds per stage, loops per second.
    grid : Grid
        The grid.
    scenario : Scenario
        The scenario (f, h, horizon, initial pose).
    """

    rows: dict[str, np.ndarray]
    best: dict[str, Any] | None
    paper: dict[str, Any]
    validation: dict[str, Any]
    timing: dict[str, float]
    grid: Grid
    scenario: Scenario
    extras: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """A JSON-ready summary of the sweep of Eqs. (11) + (14) over the gains.

        Returns
        -------
        dict
            Counts, the best gains against the paper's, validation, timing.
        """
        r = self.rows
        return {
            "scenario": self.scenario.name,
            "grid_points": self.grid.n_points,
            "closed_loops": int(r["K1"].size),
            "converged": int(np.sum(r["converged"])),
            "disagreements": int(np.sum(r["disagree"])),
            "linear_underdamped": int(np.sum(r["damping"] == "underdamped")),
            "criterion": (
                f"fastest settling with overshoot_y <= {self.grid.overshoot_tol:g} and "
                f"peak |omega| <= {self.grid.omega_max:g} rad/s, converged from every initial pose"
            ),
            "best": self.best,
            "best_at_scenario_speed": self.extras.get("best_at_scenario_speed"),
            "paper": self.paper,
            "validation": self.validation,
            "timing": self.timing,
        }


def _c0_list(grid: Grid, scenario: Scenario) -> list[tuple[float, float]]:
    poses = grid.poses or [tuple(reversed(scenario.relative_pose))]
    return [simulation.coefficients_of_pose(yv, th, scenario.f, scenario.h) for yv, th in poses]


def _linear_metrics(
    params: np.ndarray, c0: np.ndarray, t: np.ndarray, fraction: float
) -> dict[str, np.ndarray]:
    q = linearization.batch_linear_quantities(params)
    resp = linearization.free_response(params, c0, t)
    zeta = q["zeta"]
    damping = np.where(
        np.isnan(zeta),
        "marginal",
        np.where(
            np.abs(zeta - 1) <= 1e-9,
            "critically damped",
            np.where(zeta > 1, "overdamped", "underdamped"),
        ),
    )
    return {
        "zeta": zeta,
        "omega_n": q["omega_n"],
        "slowest_pole": q["slowest_pole"],
        "damping": damping,
        "linear_overshoot_c1": metrics.overshoot_batch(resp[:, 0, :]),
        "linear_overshoot_c3": metrics.overshoot_batch(resp[:, 1, :]),
        "linear_settling_time": metrics.settling_time_batch(t, resp, fraction),
    }


def _nonlinear_metrics(
    res: batch.BatchResult, c0: np.ndarray, scenario: Scenario
) -> dict[str, np.ndarray]:
    col = res.column
    status = col("status").astype(int)
    settle = col("settling_time")
    with np.errstate(divide="ignore", invalid="ignore"):
        os_c1 = np.where(c0[:, 0] != 0, col("cross_c1") / np.abs(c0[:, 0]), np.nan)
        os_c3 = np.where(c0[:, 1] != 0, col("cross_c3") / np.abs(c0[:, 1]), np.nan)
        theta0 = np.arctan(np.abs(c0[:, 0]))
        os_theta = np.where(theta0 != 0, np.arctan(col("cross_c1")) / theta0, np.nan)
        y0 = -c0[:, 1] * scenario.h / (scenario.f * np.sqrt(1 + c0[:, 0] ** 2))
        os_y = np.where(y0 != 0, col("cross_y") / np.abs(y0), np.nan)
    return {
        "status": np.array([batch.STATUS[s] for s in status]),
        "converged": (status == 0) & (settle >= 0),
        "settling_time": np.where(settle >= 0, settle, np.nan),
        "overshoot_c1": os_c1,
        "overshoot_c3": os_c3,
        "overshoot_theta": os_theta,
        "peak_omega": col("peak_omega"),
        "overshoot_y": os_y,
    }


def _corners(grid: Grid) -> np.ndarray:
    ax = grid.axes
    stiff = [ax["K1"][0], ax["K2"][-1], ax["K3"][0], ax["s"][0]]
    light = [ax["K1"][0], ax["K2"][0], ax["K3"][-1], ax["s"][-1]]
    return np.array([stiff, light])


def _validate(
    grid: Grid, scenario: Scenario, points: np.ndarray, c0s: list[tuple[float, float]]
) -> dict[str, Any]:
    rng = np.random.default_rng(20261214)
    n = min(grid.validate, len(points))
    idx = rng.choice(len(points), size=n, replace=False) if n else np.zeros(0, dtype=int)
    sample = np.vstack([_corners(grid), points[idx]]) if n else _corners(grid)
    params = np.column_stack(
        [
            sample[:, 0],
            sample[:, 1],
            sample[:, 2],
            np.full(len(sample), scenario.f),
            np.full(len(sample), scenario.h),
            sample[:, 3],
        ]
    )
    c0 = np.tile(np.array(c0s[0]), (len(sample), 1))
    t = np.linspace(0.0, scenario.horizon, 401)
    fast = batch.simulate_batch(
        params, c0, scenario.horizon, t_out=t, rtol=grid.rtol, atol=grid.atol
    )
    ref, statuses = simulation.reference_image_trajectories(params, c0, t)
    err = np.abs(fast.trajectories - ref).max(axis=(1, 2))
    worst = int(np.nanargmax(err))
    return {
        "sample": len(sample),
        "includes": [
            "stiffest corner (K1 min, K2 max, K3 min, s min)",
            "least damped corner (K1 min, K2 min, K3 max, s max)",
        ],
        "reference": "CVODES, rtol 1e-12, atol 1e-14",
        "max_abs_error": float(np.nanmax(err)),
        "worst_point": dict(zip(AXES, map(float, sample[worst]), strict=True)),
        "reference_ok": all(s == "ok" for s in statuses),
    }


def run_sweep(
    grid: Grid,
    scenario: Scenario,
    *,
    progress: Callable[[int], None] | None = None,
) -> SweepResult:
    """Sweep the gains and speed of the closed loop, Eqs. (11) + (14), linear and nonlinear.

    Parameters
    ----------
    grid : Grid
        The grid.
    scenario : Scenario
        ``f``, ``h``, the horizon, the settling band and (unless the grid
        gives poses) the initial pose.
    progress : callable, optional
        Called with the number of loops finished after each chunk.

    Returns
    -------
    SweepResult
        Rows, best gains, the paper's figures, validation and timing.
    """
    t_start = time.perf_counter()
    t0 = time.perf_counter()
    batch.simulate_batch(
        np.array([[1.0, 1, 1, 1, 1, 1]]), np.array([[0.1, 0.1]]), 1.0
    )  # compile once
    t_compile = time.perf_counter() - t0
    points = np.array(list(itertools.product(*(grid.axes[a] for a in AXES))))
    c0s = _c0_list(grid, scenario)
    n_ic = len(c0s)
    pts = np.repeat(points, n_ic, axis=0)
    ic = np.tile(np.arange(n_ic), len(points))
    c0 = np.array(c0s)[ic]
    n = len(pts)
    params = np.column_stack(
        [pts[:, 0], pts[:, 1], pts[:, 2], np.full(n, scenario.f), np.full(n, scenario.h), pts[:, 3]]
    )
    t_lin = np.linspace(0.0, scenario.horizon, 2001)
    cols: dict[str, list[np.ndarray]] = {}
    t_lin_s = t_nl_s = 0.0
    for lo in range(0, n, grid.chunk):
        sl = slice(lo, min(n, lo + grid.chunk))
        t0 = time.perf_counter()
        lin = _linear_metrics(params[sl], c0[sl], t_lin, scenario.settle_fraction)
        t_lin_s += time.perf_counter() - t0
        t0 = time.perf_counter()
        res = batch.simulate_batch(
            params[sl],
            c0[sl],
            scenario.horizon,
            rtol=grid.rtol,
            atol=grid.atol,
            settle_fraction=scenario.settle_fraction,
        )
        t_nl_s += time.perf_counter() - t0
        nl = _nonlinear_metrics(res, c0[sl], scenario)
        for key, val in {**lin, **nl}.items():
            cols.setdefault(key, []).append(val)
        if progress:
            progress(sl.stop - sl.start)
    rows = {key: np.concatenate(vals) for key, vals in cols.items()}
    rows.update({"K1": pts[:, 0], "K2": pts[:, 1], "K3": pts[:, 2], "s": pts[:, 3], "ic": ic})
    tol = grid.overshoot_tol
    lin_y = np.nan_to_num(rows["linear_overshoot_c3"], nan=0.0) > tol
    nl_y = np.nan_to_num(rows["overshoot_y"], nan=0.0) > tol
    rows["disagree"] = lin_y != nl_y
    t0 = time.perf_counter()
    validation = _validate(grid, scenario, points, c0s)
    t_val = time.perf_counter() - t0
    best = _best(rows, grid, n_ic)
    same = np.isclose(rows["s"], scenario.s)
    best_same_speed = (
        _best({k: v[same] for k, v in rows.items()}, grid, n_ic) if same.any() else None
    )
    paper = _paper_point(scenario, grid, c0s)
    timing = {
        "compile_seconds": t_compile,
        "linear_seconds": t_lin_s,
        "nonlinear_seconds": t_nl_s,
        "validation_seconds": t_val,
        "total_seconds": time.perf_counter() - t_start,
        "nonlinear_loops_per_second": n / t_nl_s if t_nl_s > 0 else float("nan"),
    }
    return SweepResult(
        rows={k: rows[k] for k in CSV_COLUMNS},
        best=best,
        paper=paper,
        validation=validation,
        timing=timing,
        grid=grid,
        scenario=scenario,
        extras={"best_at_scenario_speed": best_same_speed},
    )


def _point_record(rows: dict[str, np.ndarray], mask: np.ndarray) -> dict[str, Any]:
    def f(v: Any) -> Any:
        v = v.item() if hasattr(v, "item") else v
        return None if isinstance(v, float) and not math.isfinite(v) else v

    i = int(np.nonzero(mask)[0][0])
    rec = {
        k: f(rows[k][i])
        for k in ("K1", "K2", "K3", "s", "zeta", "omega_n", "slowest_pole", "damping")
    }
    sub = {k: rows[k][mask] for k in rows}
    rec["settling_time"] = f(np.max(sub["settling_time"])) if np.all(sub["converged"]) else None
    rec["overshoot_y"] = f(np.nanmax(sub["overshoot_y"]))
    rec["overshoot_theta"] = f(np.nanmax(sub["overshoot_theta"]))
    rec["peak_omega"] = f(np.max(sub["peak_omega"]))
    rec["converged"] = bool(np.all(sub["converged"]))
    return rec


def _best(rows: dict[str, np.ndarray], grid: Grid, n_ic: int) -> dict[str, Any] | None:
    n_pts = rows["K1"].size // n_ic
    settle = rows["settling_time"].reshape(n_pts, n_ic)
    ok = rows["converged"].reshape(n_pts, n_ic).all(axis=1)
    ok &= (
        np.nan_to_num(rows["overshoot_y"], nan=0.0).reshape(n_pts, n_ic) <= grid.overshoot_tol
    ).all(axis=1)
    ok &= (rows["peak_omega"].reshape(n_pts, n_ic) <= grid.omega_max).all(axis=1)
    if not ok.any():
        return None
    worst_settle = np.where(
        ok, np.nanmax(np.where(np.isnan(settle), np.inf, settle), axis=1), np.inf
    )
    k = int(np.argmin(worst_settle))
    mask = np.zeros(rows["K1"].size, dtype=bool)
    mask[k * n_ic : (k + 1) * n_ic] = True
    return _point_record(rows, mask)


def _paper_point(scenario: Scenario, grid: Grid, c0s: list[tuple[float, float]]) -> dict[str, Any]:
    """The sweep's figures at the scenario's own gains and speed."""
    c0 = np.array(c0s)
    params = np.tile(
        [scenario.K1, scenario.K2, scenario.K3, scenario.f, scenario.h, scenario.s], (len(c0), 1)
    )
    t_lin = np.linspace(0.0, scenario.horizon, 2001)
    res = batch.simulate_batch(
        params,
        c0,
        scenario.horizon,
        rtol=grid.rtol,
        atol=grid.atol,
        settle_fraction=scenario.settle_fraction,
    )
    rows = {
        **_linear_metrics(params, c0, t_lin, scenario.settle_fraction),
        **_nonlinear_metrics(res, c0, scenario),
        "K1": params[:, 0],
        "K2": params[:, 1],
        "K3": params[:, 2],
        "s": params[:, 5],
    }
    return _point_record(rows, np.ones(len(c0), dtype=bool))


def check_linear_against_control(result: SweepResult, sample: int = 20, seed: int = 0) -> float:
    """Largest relative difference between the closed forms and python-control on a sample (Eqs. 11 + 14 linearised).

    Compares the poles (``ct.poles``), :math:`\\omega_n, \\zeta` (``ct.damp``,
    on underdamped points) and the free response (``ct.initial_response``).

    Parameters
    ----------
    result : SweepResult
        A sweep.
    sample : int
        Number of grid points compared.
    seed : int
        Seed of the sample.

    Returns
    -------
    float
        The largest relative difference found.
    """
    import control as ct

    rng = np.random.default_rng(seed)
    r = result.rows
    idx = rng.choice(r["K1"].size, size=min(sample, r["K1"].size), replace=False)
    sc = result.scenario
    t = np.linspace(0.0, sc.horizon, 401)
    worst = 0.0
    c0s = _c0_list(result.grid, sc)
    for i in idx:
        params = np.array([[r["K1"][i], r["K2"][i], r["K3"][i], sc.f, sc.h, r["s"][i]]])
        q = linearization.batch_linear_quantities(params)
        sys = ct.ss(q["A"][0], np.zeros((2, 1)), np.eye(2), np.zeros((2, 1)))
        poles = np.sort_complex(np.asarray(ct.poles(sys), dtype=complex))
        mine = np.sort_complex(q["eigenvalues"][0])
        worst = max(worst, float(np.max(np.abs(poles - mine)) / np.max(np.abs(mine))))
        if r["damping"][i] == "underdamped":
            wn, zeta, _ = ct.damp(sys, doprint=False)
            worst = max(
                worst,
                abs(wn[0] - q["omega_n"][0]) / q["omega_n"][0],
                abs(zeta[0] - q["zeta"][0]) / q["zeta"][0],
            )
        c0 = np.array([c0s[int(r["ic"][i])]])
        resp = ct.initial_response(sys, T=t, X0=c0[0])
        mine_resp = linearization.free_response(params, c0, t)[0]
        worst = max(
            worst, float(np.max(np.abs(resp.outputs - mine_resp)) / np.max(np.abs(mine_resp)))
        )
    return worst


def write_csv(result: SweepResult, path: Path) -> None:
    """Write one row per grid point and initial pose, columns :data:`CSV_COLUMNS` (Eqs. 11 + 14 swept).

    Undefined values (an overshoot from a zero start, an unsettled loop) are
    empty cells; numbers have 10 significant digits. Written atomically.

    Parameters
    ----------
    result : SweepResult
        The sweep.
    path : pathlib.Path
        The file.
    """
    from .files import atomic_write

    def cell(v: Any) -> str:
        if isinstance(v, (bool, np.bool_)):
            return "true" if v else "false"
        if isinstance(v, (str, np.str_)):
            return str(v)
        if isinstance(v, (int, np.integer)):
            return str(int(v))
        v = float(v)
        return "" if not math.isfinite(v) else f"{v:.10g}"

    r = result.rows
    lines = [",".join(CSV_COLUMNS)]
    for i in range(r["K1"].size):
        lines.append(",".join(cell(r[c][i]) for c in CSV_COLUMNS))
    atomic_write(path, "\n".join(lines) + "\n")
