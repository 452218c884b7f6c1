"""The settings of the robustness studies: a validated config file, defaults from the one table.

Every key of a robustness config file (``linetrack robustness --config``)
is a field of :class:`RobustnessConfig`; a key left out takes its value from
:data:`linetrack_analysis.defaults.defaults` (``robustness.<key>``), looked
up when the config is made. Validation names the key and the value.

It implements no equation of the paper.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from ..defaults import get_default
from ..limits import check_range
from ..numeric.scenario import Scenario
from ..records import Record

__all__ = [
    "CONFIG_KEYS",
    "RobustnessConfig",
    "RobustnessError",
    "RobustnessEstimate",
    "check_size",
    "config_from_dict",
    "estimate",
    "space",
]


class RobustnessError(ValueError):
    """Bad robustness settings; the message names the key and the value."""


def _default(key: str):
    return field(default_factory=lambda: get_default(f"robustness.{key}"))


@dataclass(frozen=True)
class RobustnessConfig:
    """Settings of the robustness studies (see :func:`config_from_dict`).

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
    monte_carlo_draws : int
        Noisy measurements drawn for the Monte Carlo spread of ``(c1, c3)``.
    delay_K2 : tuple of float
        The values of ``K2`` of the delay study (the scenario's own is added).
    """

    kappa: tuple[float, float, int] = _default("kappa")
    yaw_deg: tuple[float, float, int] = _default("yaw_deg")
    tilt_deg: tuple[float, float, int] = _default("tilt_deg")
    offset_m: tuple[float, float, int] = _default("offset_m")
    resolution: tuple[int, int] = _default("resolution")
    pixel_size: float = _default("pixel_size")
    noise_px: float = _default("noise_px")
    frame_rate: float = _default("frame_rate")
    delay_frames: int = _default("delay_frames")
    omega_max: tuple[float, float, int] = _default("omega_max")
    seed: int = _default("seed")
    monte_carlo_draws: int = _default("monte_carlo_draws")
    delay_K2: tuple[float, ...] = _default("delay_K2")


#: Each key and the kind of value it takes.
CONFIG_KEYS = {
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
    "monte_carlo_draws": "int",
    "delay_K2": "list",
}
if set(CONFIG_KEYS) != {f.name for f in fields(RobustnessConfig)}:  # one list of keys
    raise RuntimeError("CONFIG_KEYS and RobustnessConfig disagree")


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _check(key: str, val: Any) -> Any:
    kind = CONFIG_KEYS[key]
    if kind == "range":
        ok = isinstance(val, list) and len(val) == 3 and all(_is_number(v) for v in val)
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
        return (float(val[0]), float(val[1]), int(val[2]))
    if kind == "pair":
        if not (
            isinstance(val, list)
            and len(val) == 2
            and all(isinstance(v, int) and not isinstance(v, bool) for v in val)
        ):
            raise RobustnessError(f"{key} = {val!r}: must be [width, height] in pixels")
        if min(val) <= 0:
            raise RobustnessError(f"{key} = {val!r}: must be positive")
        return (int(val[0]), int(val[1]))
    if kind == "list":
        if not (isinstance(val, list) and val and all(_is_number(v) for v in val)):
            raise RobustnessError(f"{key} = {val!r}: must be a non-empty list of numbers")
        if not all(math.isfinite(v) and v > 0 for v in val):
            raise RobustnessError(f"{key} = {val!r}: every value must be finite and > 0")
        return tuple(float(v) for v in val)
    if kind == "int":
        if not isinstance(val, int) or isinstance(val, bool):
            raise RobustnessError(f"{key} = {val!r}: must be an integer")
        if key == "delay_frames" and val < 0:
            raise RobustnessError(f"{key} = {val!r}: must be >= 0")
        if key == "monte_carlo_draws" and val < 1:
            raise RobustnessError(f"{key} = {val!r}: must be >= 1")
        return val
    if not _is_number(val) or not math.isfinite(val):
        raise RobustnessError(f"{key} = {val!r}: must be a finite number")
    if kind == "pos" and val <= 0:
        raise RobustnessError(f"{key} = {val!r}: must be > 0")
    if kind == "nonneg" and val < 0:
        raise RobustnessError(f"{key} = {val!r}: must be >= 0")
    return float(val)


def config_from_dict(data: dict[str, Any]) -> RobustnessConfig:
    """Validate robustness settings (any subset of the keys of :class:`RobustnessConfig`; no equation).

    Parameters
    ----------
    data : dict
        Keys as in :class:`RobustnessConfig`; ranges as ``[min, max, count]``.

    Returns
    -------
    RobustnessConfig
        The settings; the keys left out take the defaults table's values.

    Raises
    ------
    RobustnessError
        For unknown keys, wrong types, a non-positive resolution, pixel size
        or frame rate, a negative delay or noise, a kappa or omega_max <= 0.

    Examples
    --------
    >>> config_from_dict({"frame_rate": 60}).frame_rate
    60.0
    >>> config_from_dict({"frame_rate": -1})
    Traceback (most recent call last):
    ...
    linetrack_analysis.robustness.config.RobustnessError: frame_rate = -1: must be > 0
    """
    values: dict[str, Any] = {}
    for key, val in data.items():
        if key not in CONFIG_KEYS:
            raise RobustnessError(f"{key} = {val!r}: unknown key (known: {', '.join(CONFIG_KEYS)})")
        values[key] = _check(key, val)
        items = values[key] if isinstance(values[key], tuple) else (values[key],)
        if CONFIG_KEYS[key] == "range":
            items = items[:2]  # min and max; the count is bounded by the size check
        for item in items:
            why = check_range(key, item)
            if why:
                raise RobustnessError(why)
    return RobustnessConfig(**values)


def space(r: tuple[float, float, int], log: bool) -> np.ndarray:
    """The values of a ``(min, max, count)`` range, log- or linearly spaced (no equation).

    Parameters
    ----------
    r : tuple
        ``(min, max, count)``.
    log : bool
        Log spacing (``geomspace``) rather than linear.

    Returns
    -------
    numpy.ndarray
        ``count`` values from ``min`` to ``max``.

    Examples
    --------
    >>> space((1.0, 100.0, 3), log=True).tolist()
    [1.0, 10.0, 100.0]
    """
    lo, hi, n = r
    return np.geomspace(lo, hi, n) if log else np.linspace(lo, hi, n)


@dataclass(frozen=True)
class RobustnessEstimate(Record):
    """What a robustness run will cost, from the numbers alone (no equation).

    Attributes
    ----------
    frames : int
        Camera frames of one sampled run (horizon times frame rate).
    continuous_runs : int
        CVODES runs of the calibration and saturation studies.
    equilibria : int
        Mounting equilibria solved.
    image_bytes : int
        Memory of one rendered frame's working arrays.
    memory_mb : float
        The largest memory in use at once [MiB].
    """

    frames: int
    continuous_runs: int
    equilibria: int
    image_bytes: int
    memory_mb: float


def estimate(sc: Scenario, cfg: RobustnessConfig) -> RobustnessEstimate:
    """The size of :func:`.report.run_all` on a scenario and settings, before any allocation (no equation).

    Parameters
    ----------
    sc : Scenario
        The horizon.
    cfg : RobustnessConfig
        The settings.

    Returns
    -------
    RobustnessEstimate
        Frames, runs, and memory.
    """
    frames = math.ceil(sc.horizon * cfg.frame_rate) + 1
    w, hgt = cfg.resolution
    k = get_default("robustness.supersample")
    image_bytes = w * hgt * k * k * 8 * 5  # pixel grids, back-projection, mask, image
    per_frame = 8 * 6 + 400  # stored pose, measurement, input (with Python's overhead)
    memory = image_bytes + frames * per_frame * 4 + cfg.delay_frames * 8 * 4
    memory += cfg.monte_carlo_draws * 2 * 8 * 2
    return RobustnessEstimate(
        frames=frames,
        continuous_runs=cfg.kappa[2] + cfg.omega_max[2],
        equilibria=cfg.yaw_deg[2] + cfg.tilt_deg[2] + cfg.offset_m[2],
        image_bytes=image_bytes,
        memory_mb=memory / 2**20,
    )


def check_size(sc: Scenario, cfg: RobustnessConfig) -> RobustnessEstimate:
    """Refuse a robustness run too large for the limits of the defaults table (no equation).

    Parameters
    ----------
    sc : Scenario
        The horizon.
    cfg : RobustnessConfig
        The settings.

    Returns
    -------
    RobustnessEstimate
        The estimate, when within the limits.

    Raises
    ------
    RobustnessError
        Naming the key responsible, its value and the estimate.
    """
    est = estimate(sc, cfg)
    max_runs = get_default("robustness.max_runs")
    for key in ("kappa", "omega_max", "yaw_deg", "tilt_deg", "offset_m"):
        count = getattr(cfg, key)[2]
        if count > max_runs:
            raise RobustnessError(
                f"{key} = {list(getattr(cfg, key))!r}: {count} runs, more than {max_runs}"
            )
    if est.frames > get_default("robustness.max_frames"):
        raise RobustnessError(
            f"frame_rate = {cfg.frame_rate!r}: {est.frames} frames over the {sc.horizon:g} s horizon, "
            f"more than {get_default('robustness.max_frames')}"
        )
    if cfg.delay_frames > est.frames:
        raise RobustnessError(
            f"delay_frames = {cfg.delay_frames!r}: longer than the run ({est.frames} frames)"
        )
    if cfg.monte_carlo_draws > get_default("robustness.max_draws"):
        raise RobustnessError(
            f"monte_carlo_draws = {cfg.monte_carlo_draws!r}: more than {get_default('robustness.max_draws')}"
        )
    limit = get_default("robustness.max_memory_mb")
    if est.memory_mb > limit:
        key = "resolution" if est.image_bytes / 2**20 > limit / 2 else "frame_rate"
        raise RobustnessError(
            f"{key} = {getattr(cfg, key)!r}: the run needs about {est.memory_mb:.4g} MB, more than "
            f"{limit:g} MB (robustness.max_memory_mb)"
        )
    return est
