"""The one table of accepted ranges: every number a user's file may give, and its bounds.

Each key of a scenario, grid or robustness file is checked against this
table before anything runs, with an error that names the key, the value and
the range. The bounds are where the toolkit computes correctly: beyond them a
focal length, a gain or a rate overflows a product, a step budget runs out or
a plot's ticker breaks. The README's table "Accepted ranges" is tested against
this one. Standard library only; it implements no equation of the paper.

Examples
--------
>>> check_range("camera.f", 1e308)
'camera.f = 1e+308: must be in [1e-06, 1e+06]'
>>> check_range("camera.f", 0.004) is None
True
"""

from __future__ import annotations

__all__ = ["RANGES", "check_range"]

#: ``key -> (min, max)``, both included. Grid axes are ``axis.<name>``, grid poses ``pose.y``.
RANGES: dict[str, tuple[float, float]] = {
    # scenario files
    "camera.f": (1e-6, 1e6),
    "camera.h": (1e-6, 1e6),
    "camera.spacing": (1e-6, 1e6),
    "sensor.resolution": (1, 100_000),
    # the focal length in pixels becomes camera.f: its range lies inside camera.f's, and a focal
    # length derived from focal_mm / pixel_pitch_um or from fov_deg and the width is held to it
    "sensor.focal_px": (1e-3, 1e6),
    "sensor.focal_mm": (1e-3, 1e4),
    "sensor.pixel_pitch_um": (1e-3, 1e4),
    "sensor.fov_deg": (1e-3, 179.999),
    "sensor.principal_point": (0.0, 1e6),
    "sensor.frame_rate": (1e-3, 1e6),
    # a camera's pipeline holds a few frames; 100 keeps design.delay_safety x the latency within
    # the delay search's robustness.max_delay_frames
    "sensor.latency_frames": (0, 100),
    "sensor.noise_px": (0.0, 1e3),
    "design.zeta": (1e-3, 1e3),
    "design.settling_time": (1e-6, 1e5),
    # 1e-3 rad/s (a turn in 100 min) is slower than any robot's actuator
    "design.omega_max": (1e-3, 1e9),
    "robot.s": (-100.0, 100.0),
    "limits.y_min": (-1e6, 1e6),
    "limits.y_max": (-1e6, 1e6),
    "direction.samson_k2": (1e-9, 1e9),
    "direction.samson_k3": (1e-9, 1e9),
    "direction.gvf_ke": (1e-9, 1e9),
    "direction.gvf_kd": (1e-9, 1e9),
    "direction.blf_k": (1e-9, 1e9),
    "direction.blf_kh": (1e-9, 1e9),
    "direction.ours_ke": (1e-9, 1e9),
    "direction.ours_kd": (1e-9, 1e9),
    "direction.ours_alpha": (1e-9, 1e9),
    "direction.margin": (0.0, 1e6),
    "direction.n_y": (2, 100_000),
    "direction.n_theta": (4, 100_000),
    "direction.horizon": (1e-6, 1e5),
    "direction.dt": (1e-6, 1e5),
    "direction.noise": (0.0, 1e6),
    "direction.frame_rate": (1e-3, 1e6),
    "direction.latency_frames": (0, 1000),
    "direction.seed": (0, 2**63 - 1),
    "direction.mpc_n_y": (1, 1000),
    "direction.mpc_n_theta": (1, 1000),
    "limits.s_max": (1e-9, 1e9),
    "endpoint.siegwart_k_rho": (1e-9, 1e9),
    "endpoint.siegwart_k_alpha": (1e-9, 1e9),
    "endpoint.siegwart_k_beta": (-1e9, -1e-9),
    "endpoint.corke_k_rho": (1e-9, 1e9),
    "endpoint.corke_k_alpha": (1e-9, 1e9),
    "endpoint.corke_k_beta": (-1e9, -1e-9),
    "endpoint.aicardi_gamma": (1e-9, 1e9),
    "endpoint.aicardi_k": (1e-9, 1e9),
    "endpoint.aicardi_h": (1e-9, 1e9),
    "endpoint.ours_k": (1e-9, 1e9),
    "endpoint.ours_lambda": (1e-9, 1e9),
    "endpoint.ours_k_theta": (1e-9, 1e9),
    "endpoint.park_radius": (1e-9, 1e6),
    "endpoint.n_u": (2, 100_000),
    "endpoint.n_v": (2, 100_000),
    "endpoint.n_theta": (4, 100_000),
    "endpoint.horizon": (1e-6, 1e5),
    "endpoint.dt": (1e-6, 1e5),
    "endpoint.line_length": (1e-9, 1e6),
    "endpoint.seed": (0, 2**63 - 1),
    "endpoint.mpc_samples": (1, 1000),
    "gains.K1": (1e-9, 1e9),
    "gains.K2": (1e-9, 1e9),
    "gains.K3": (1e-9, 1e9),
    "initial.x": (-1e6, 1e6),
    "initial.y": (-1e6, 1e6),
    "initial.theta": (-1000.0, 1000.0),
    "line.point": (-1e6, 1e6),
    "line.angle": (-1000.0, 1000.0),
    "simulation.horizon": (1e-6, 1e5),
    "simulation.dt": (1e-6, 1e5),
    "simulation.rtol": (1e-14, 0.1),
    "simulation.atol": (1e-20, 0.1),
    # grid files
    "axis.K1": (1e-9, 1e9),
    "axis.K2": (1e-9, 1e9),
    "axis.K3": (1e-9, 1e9),
    "axis.s": (1e-6, 100.0),
    "pose.y": (-1e6, 1e6),
    "limits.omega_max": (1e-9, 1e9),
    "limits.overshoot_tol": (0.0, 1e3),
    "limits.max_memory_mb": (1e-3, 1e6),
    "integration.rtol": (1e-14, 0.01),
    "integration.atol": (1e-20, 0.01),
    "integration.validate": (0, 10_000),
    "integration.chunk": (1, 10_000_000),
    # robustness config files
    "kappa": (1e-6, 1e6),
    "yaw_deg": (-80.0, 80.0),
    "tilt_deg": (-60.0, 60.0),
    "offset_m": (-1e3, 1e3),
    "resolution": (1, 100_000),
    "pixel_size": (1e-9, 1.0),
    "noise_px": (0.0, 1e3),
    "frame_rate": (1e-3, 1e6),
    "delay_frames": (0, 1_000_000),
    "omega_max": (1e-9, 1e9),
    "seed": (0, 2**63 - 1),
    "monte_carlo_draws": (1, 10_000_000),
    "delay_K2": (1e-9, 1e9),
}


def check_range(key: str, value: float) -> str | None:
    """Why ``value`` is outside the accepted range of ``key``, or None (no equation).

    Parameters
    ----------
    key : str
        A key of :data:`RANGES`.
    value : float
        The value given.

    Returns
    -------
    str or None
        ``"<key> = <value>: must be in [min, max]"``, or None when inside.
    """
    lo, hi = RANGES[key]
    if lo <= value <= hi:
        return None
    return f"{key} = {value!r}: must be in [{lo:g}, {hi:g}]"
