"""Figures of a closed-loop run (presentation layer).

Each function returns a :class:`matplotlib.figure.Figure` built without
pyplot (no global state, any backend); :func:`save_figure` writes a PNG
with no timestamp or software version in its metadata, so that the same
run gives the same bytes.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from .files import atomic_write_bytes
from .simulation import SimulationResult

__all__ = ["plot_coefficients", "plot_lyapunov_and_input", "plot_path", "save_figure"]


def plot_coefficients(result: SimulationResult) -> Figure:
    """c1 and c3 against time: the paper's Fig. 4 (Eqs. 11 and 14 in closed loop).

    Parameters
    ----------
    result : SimulationResult
        The run.

    Returns
    -------
    matplotlib.figure.Figure
        Both coefficients as the camera measures them, with the settling band.
    """
    fig = Figure(figsize=(6.4, 3.6), layout="constrained")
    ax = fig.add_subplot()
    ax.plot(result.t, result.c1, label="$c_1$")
    ax.plot(result.t, result.c3, label="$c_3$")
    band = result.scenario.settle_fraction * max(abs(result.c1[0]), abs(result.c3[0]))
    ax.axhspan(
        -band,
        band,
        color="0.85",
        zorder=0,
        label=f"settling band ({result.scenario.settle_fraction:g})",
    )
    ax.axhline(0, color="0.4", lw=0.6)
    ax.set(
        xlabel="t [s]",
        ylabel="line coefficients",
        title=f"Image coefficients ({result.scenario.name})",
    )
    ax.legend()
    return fig


def plot_path(result: SimulationResult) -> Figure:
    """The robot's path on the floor with the target line (Eq. 10 in closed loop).

    Parameters
    ----------
    result : SimulationResult
        The run.

    Returns
    -------
    matplotlib.figure.Figure
        The path, the heading every 2 s, the start and the line.
    """
    fig = Figure(figsize=(6.4, 3.6), layout="constrained")
    ax = fig.add_subplot()
    sc = result.scenario
    px, py = sc.line_point
    span = np.array([result.x.min() - 1, result.x.max() + 1])
    d = np.array([np.cos(sc.line_angle), np.sin(sc.line_angle)])
    ends = np.array([px, py])[:, None] + d[:, None] * (span - px)[None, :]
    ax.plot(ends[0], ends[1], color="k", lw=1.2, label="target line")
    ax.plot(result.x, result.y, label="robot path")
    step = max(1, round(2.0 / sc.dt))
    idx = np.arange(0, result.t.size, step)
    ax.quiver(
        result.x[idx], result.y[idx], np.cos(result.theta[idx]), np.sin(result.theta[idx]),
        angles="xy", scale=12, width=0.004, color="C1", label="heading every 2 s",
    )  # fmt: skip
    ax.plot(result.x[0], result.y[0], "o", color="C2", label="start")
    ax.set(xlabel="x [m]", ylabel="y [m]", title="Path on the floor")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best")
    return fig


def plot_lyapunov_and_input(result: SimulationResult) -> Figure:
    """V(t) (Eq. 12, log scale) and omega(t) (Eq. 14).

    Parameters
    ----------
    result : SimulationResult
        The run.

    Returns
    -------
    matplotlib.figure.Figure
        Two stacked axes sharing time.
    """
    fig = Figure(figsize=(6.4, 4.4), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.semilogy(result.t, np.maximum(result.V, 1e-300))
    ax1.set(ylabel="V", title="Lyapunov function and input")
    ax2.plot(result.t, result.omega, color="C3")
    ax2.axhline(0, color="0.4", lw=0.6)
    ax2.set(xlabel="t [s]", ylabel=r"$\omega$ [rad/s]")
    return fig


def save_figure(fig: Figure, path: Path, dpi: int = 110) -> None:
    """Write a figure as PNG, reproducibly and atomically (it implements no equation).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : pathlib.Path
        The destination.
    dpi : int
        Resolution.
    """
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    atomic_write_bytes(path, buf.getvalue())
