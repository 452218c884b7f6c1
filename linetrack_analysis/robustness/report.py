"""All the robustness studies at once, with a table of margins: what ``linetrack robustness`` reports.

It implements no equation of its own; each study names its equations.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from ..numeric.scenario import Scenario
from ..records import INTERNAL, Record
from .calibration import CalibrationStudy, calibration_analysis
from .config import RobustnessConfig
from .image_loop import ImageLoopStudy, image_loop
from .measurement import MeasurementStudy, measurement_analysis
from .mounting import MountingStudy, mounting_analysis
from .sampling import SamplingStudy, sampling_analysis
from .saturation import SaturationStudy, saturation_analysis

__all__ = ["STUDIES", "MarginRow", "RobustnessReport", "margin_table", "run_all"]

#: The studies, in the order :func:`run_all` runs them.
STUDIES = ("calibration", "mounting", "measurement", "sampling", "saturation", "image loop")


@dataclass(frozen=True)
class MarginRow(Record):
    """One effect and the margin found for it.

    Attributes
    ----------
    effect : str
        What was perturbed.
    margin : str
        What was found, in words and numbers.
    """

    effect: str
    margin: str


@dataclass(frozen=True)
class RobustnessReport(Record):
    """Every robustness study of one scenario, and the table of margins.

    Attributes
    ----------
    calibration : CalibrationStudy
    mounting : MountingStudy
    measurement : MeasurementStudy
    sampling : SamplingStudy
    saturation : SaturationStudy
    image_loop : ImageLoopStudy
    table : tuple of MarginRow
        One row per effect.
    config : RobustnessConfig
        The settings used.
    """

    calibration: CalibrationStudy
    mounting: MountingStudy
    measurement: MeasurementStudy
    sampling: SamplingStudy
    saturation: SaturationStudy
    image_loop: ImageLoopStudy
    table: tuple[MarginRow, ...]
    config: RobustnessConfig = field(metadata=INTERNAL)

    def plots(self) -> list[tuple[str, object]]:
        """Each study's figure with its file name (no equation).

        Returns
        -------
        list of tuple
            ``(file name, matplotlib figure)``: calibration, mounting,
            sampling, saturation, image loop.
        """
        return [
            ("calibration.png", self.calibration.plot()),
            ("mounting.png", self.mounting.plot()),
            ("sampling.png", self.sampling.plot()),
            ("saturation.png", self.saturation.plot()),
            ("image_loop.png", self.image_loop.plot()),
        ]


def _g(value: float | None, fmt: str = ".3g") -> str:
    return "undefined" if value is None else format(value, fmt)


def margin_table(
    cal: CalibrationStudy,
    mount: MountingStudy,
    meas: MeasurementStudy,
    samp: SamplingStudy,
    sat: SaturationStudy,
    img: ImageLoopStudy,
    cfg: RobustnessConfig,
) -> tuple[MarginRow, ...]:
    """The table of margins, one row per effect (no equation).

    Parameters
    ----------
    cal, mount, meas, samp, sat, img : study results
        The six studies.
    cfg : RobustnessConfig
        The settings (for the ranges quoted).

    Returns
    -------
    tuple of MarginRow
        Effect and margin.
    """
    stable_off = [r.error for r in mount.offset if r.stable]
    kc = cal.kappa_converged
    m = samp.margins
    return (
        MarginRow(
            "calibration kappa = (f^/h^)/(f/h)",
            f"converged for kappa in {f'[{kc[0]:.3g}, {kc[1]:.3g}]' if kc else 'none'} "
            f"(all of {cfg.kappa[0]:g}..{cfg.kappa[1]:g}: "
            f"{cal.all_converged}); Lyapunov proof needs kappa = 1",
        ),
        MarginRow(
            "camera yaw error",
            f"bias {100 * mount.yaw_bias_per_degree_m:.3g} cm per degree in y; stable over the range: "
            f"{all(r.stable for r in mount.yaw)}",
        ),
        MarginRow(
            "camera tilt error",
            f"y bias {_g(mount.tilt[-1].y_star)} m at {cfg.tilt_deg[1]:g} deg; stable: "
            f"{all(r.stable for r in mount.tilt)}",
        ),
        MarginRow(
            "camera offset ahead of axle",
            f"no bias; stable for d in [{min(stable_off) if stable_off else None}, "
            f"{max(stable_off) if stable_off else None}] m",
        ),
        MarginRow(
            "pixel noise and quantisation",
            f"steady std of y {_g(meas.steady_std_y_m)} m, theta {_g(meas.steady_std_theta_rad)} rad at "
            f"{cfg.noise_px:g} px",
        ),
        MarginRow(
            "sampling and delay",
            f"largest stable delay {_g(m.max_stable_delay_frames, 'd')} frames "
            f"({_g(m.max_stable_delay_s)} s) at {cfg.frame_rate:g} fps; lowest stable frame rate "
            f"{_g(m.min_stable_frame_rate)} fps",
        ),
        MarginRow(
            "saturation |omega| <= omega_max",
            f"converges down to omega_max = {_g(sat.min_converging_omega_max)} rad/s (unsaturated peak "
            f"{sat.unsaturated_peak_omega:.3g})",
        ),
        MarginRow(
            "loop closed on rendered images",
            f"{img.status}; max |c - c_ideal| = {_g(img.max_abs_diff_c)}; final |y| "
            f"{_g(img.final_abs_y_image)} m vs ideal {_g(img.final_abs_y_ideal)} m",
        ),
    )


def run_all(
    sc: Scenario,
    cfg: RobustnessConfig,
    *,
    image_frames: int | None = None,
    progress: Callable[[str], None] | None = None,
) -> RobustnessReport:
    """Every effect, with its margin, for ``linetrack robustness`` (Eqs. 6, 10-16 perturbed).

    Parameters
    ----------
    sc : Scenario
        The loop.
    cfg : RobustnessConfig
        The settings.
    image_frames : int, optional
        Limit the image-based loop (default: the whole horizon).
    progress : callable, optional
        Called with each study's name once it is done (a progress bar's hook).

    Returns
    -------
    RobustnessReport
        The six studies and the table of margins.
    """
    done = progress or (lambda _name: None)
    cal = calibration_analysis(sc, cfg)
    done("calibration")
    mount = mounting_analysis(sc, cfg)
    done("mounting")
    meas = measurement_analysis(sc, cfg)
    done("measurement")
    samp = sampling_analysis(sc, cfg)
    done("sampling")
    sat = saturation_analysis(sc, cfg)
    done("saturation")
    img = image_loop(sc, cfg, image_frames)
    done("image loop")
    return RobustnessReport(
        calibration=cal,
        mounting=mount,
        measurement=meas,
        sampling=samp,
        saturation=sat,
        image_loop=img,
        table=margin_table(cal, mount, meas, samp, sat, img, cfg),
        config=cfg,
    )
