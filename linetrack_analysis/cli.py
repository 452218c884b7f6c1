"""The ``linetrack`` command line (presentation layer).

Subcommands
-----------
``linetrack check [--json]``
    Verdict on every equation (1)-(16) of the paper: printed against derived.
    Exit status 0 when the toolkit's derivations are self-consistent (a paper
    erratum is a finding, not a failure), 1 otherwise.
``linetrack linearize [--scenario FILE] [--json]``
    The closed loop linearised at c = 0 with CasADi: A (symbolic and
    numeric), eigenvalues, omega_n and zeta (python-control).
``linetrack simulate [--scenario FILE] [--out DIR] [--json]``
    Simulate the closed loop in the image and on the floor; write
    ``trajectory.csv``, ``summary.json`` and the figures into ``DIR``
    (default ``reports/simulation``) and print the summary.
``linetrack sweep [--scenario FILE] [--grid FILE] [--out DIR] [--json] [--scheduler ADDRESS] [--resume]``
    Sweep (K1, K2, K3, s), linear and nonlinear; write ``sweep.csv``,
    ``sweep_summary.json`` and the plots into ``DIR`` (default
    ``reports/sweep``). Ctrl-C leaves no half-written file; finished chunks
    wait in ``DIR/sweep-chunks`` for ``--resume``. ``--scheduler`` runs the
    chunks on Dask (``local:N`` or a scheduler's address).
``linetrack robustness [--scenario FILE] [--config FILE] [--out DIR] [--json]``
    Test the paper's robustness claim effect by effect; write
    ``robustness.json`` and the figures into ``DIR`` (default
    ``reports/robustness``) and print the table of margins.
``linetrack report [--out DIR] [--skip-notebooks]``
    Write the verification, the linearisation, the simulation and the sweep
    of the paper's scenario into ``DIR`` (default ``reports``), execute the
    notebooks and build their PDFs and ``linetrack-report.pdf``.

This module computes no equation itself; it presents the verdicts of
:mod:`.verification`. Bad input exits with status 2 and a message that names the key and the
value; nothing is written then.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import json
import os
import shutil
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

__all__ = ["InputError", "main"]


class InputError(ValueError):
    """Bad user input; the message names the key and the value (exit status 2)."""


def _cmd_check(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from .paper import forms
    from .paper.verification import verify

    with tqdm(total=len(forms.PRINTED) + 2, unit="step", file=sys.stderr, disable=None) as bar:

        def step(label: str) -> None:
            bar.set_postfix_str(label)
            bar.update()

        report = verify(progress=step)
    if args.json:
        print(_dumps(report))
    else:
        width = max(len(c.verdict) for c in report.comparisons)
        print(f"{'Eq.':>5}  {'verdict':<{width}}  note")
        for comp in report.comparisons:
            print(f"{'(' + comp.id + ')':>5}  {comp.verdict:<{width}}  {comp.note}")
        bad = [c for c in report.checks if not c.ok]
        print()
        print(f"consistency checks: {len(report.checks) - len(bad)}/{len(report.checks)} hold")
        for chk in bad:
            print(f"  FAILED: {chk.name}")
    return 0 if report.consistent else 1


def _out_dir(value: str) -> Path:
    """The output folder, checked for writing before anything is computed."""
    from .files import check_writable

    out = Path(value)
    why = check_writable(out)
    if why:
        raise InputError(f"--out = {str(out)!r}: {why}")
    return out


def _scenario(path: str | None):
    from .numeric.scenario import ScenarioError, ScenarioWarning, load_scenario

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ScenarioWarning)
        try:
            scenario = load_scenario(path)
        except ScenarioError as exc:
            raise InputError(f"scenario: {exc}") from None
    for w in caught:
        print(f"linetrack: warning: {w.message}", file=sys.stderr)
    return scenario


def _cmd_linearize(args: argparse.Namespace) -> int:
    scenario = _scenario(args.scenario)  # bad input is refused before the numeric stack loads
    import sympy as sp

    from .numeric.linearization import linearize

    lin = linearize(scenario)
    if args.json:
        print(_dumps({**lin.to_json(), "margins": _margins(scenario).to_json()}))
        return 0
    print(f"scenario: {scenario.name}")
    print("A (symbolic) =")
    for row in lin.A_symbolic.tolist():
        print("  [" + ", ".join(f"{sp.sstr(e):>16}" for e in row) + "]")
    print("A =")
    for row in lin.A:
        print("  [" + ", ".join(f"{e:16.10g}" for e in row) + "]")
    print("eigenvalues: " + ", ".join(f"{z.real:.10g}{z.imag:+.10g}j" for z in lin.eigenvalues))
    zeta = "undefined (omega_n = 0)" if lin.zeta is None else f"{lin.zeta:.10g}"
    print(f"omega_n = {lin.omega_n:.10g} rad/s, zeta = {zeta}: {lin.damping}")
    _print_margins(_margins(scenario))
    return 0


def _margins(scenario):
    from .numeric.margins import loop_margins

    sensor = scenario.sensor
    fps = sensor.frame_rate if sensor is not None else None
    return loop_margins(scenario, fps, sensor.latency_frames if fps is not None else 0)


def _print_margins(m) -> None:
    d = m.latency_frames
    print(
        "the loop broken at omega, L(s) = -K (sI - A0)^-1 B"
        + (f"; as it runs, with its latency, z^-{d} L(z):" if m.with_latency else ":")
    )
    fps = f"sampled at {m.frame_rate:g} fps" if m.frame_rate else ""
    for label, mg in (
        ("continuous", m.continuous),
        (f"{fps}, no latency" if m.with_latency else fps, m.discrete),
        (f"{fps}, latency {d} frame{'' if d == 1 else 's'} (as it runs)", m.with_latency),
    ):
        if mg is None:
            continue
        gm = "infinite" if mg.gain_margin is None else f"{mg.gain_margin:.4g}"
        if mg.gain_margin is None and "unstable" in mg.undefined.get("gain_margin", ""):
            gm = "none (unstable)"
        pm = "none" if mg.phase_margin_deg is None else f"{mg.phase_margin_deg:.4g} deg"
        dm = "none" if mg.delay_margin_s is None else f"{1000 * mg.delay_margin_s:.4g} ms"
        frames = "" if mg.delay_margin_frames is None else f" ({mg.delay_margin_frames:.3g} frames)"
        wgc = "" if mg.gain_crossover is None else f" at {mg.gain_crossover:.4g} rad/s"
        print(f"  {label}: gain margin {gm}, phase margin {pm}{wgc}, delay margin {dm}{frames}")


def _cmd_simulate(args: argparse.Namespace) -> int:
    scenario = _scenario(args.scenario)  # bad input is refused before the numeric stack loads
    out = _out_dir(args.out)
    from .numeric.simulation import simulate

    result = simulate(scenario)
    summary = result.summary()
    paths = _write_simulation(result, out)  # the summary is computed once
    if args.json:
        print(_dumps(summary))
    else:
        _print_summary(summary)
        for path in paths:
            print(f"wrote {path}")
    _warn_unsettled(summary)  # on stderr in both modes: stdout stays the results
    return 0


def _dumps(obj) -> str:
    """Strict JSON (no NaN or infinity: undefined is null) of a record or plain data."""
    from .records import jsonable

    return json.dumps(jsonable(obj), indent=2, allow_nan=False)


def _write_outputs(out: Path, data: dict, figures, writers=()) -> list[Path]:
    """Write ``writers`` (name, function of path), JSON ``data`` files and figures into ``out``,
    as one set: either all of them replace the old ones, or none does."""
    from .files import atomic_write, write_output_set
    from .publish import plots

    items = list(writers)
    for name, obj in data.items():
        text = _dumps(obj) + "\n"
        items.append((name, lambda path, text=text: atomic_write(path, text)))
    for name, fig in figures:
        items.append((name, lambda path, fig=fig: plots.save_figure(fig, path)))
    return write_output_set(out, items)


def _write_simulation(result, out: Path) -> list[Path]:
    from .numeric.simulation import write_csv
    from .publish import plots

    figures = [
        ("fig4_coefficients.png", plots.plot_coefficients(result)),
        ("path.png", plots.plot_path(result)),
        ("lyapunov_omega.png", plots.plot_lyapunov_and_input(result)),
    ]
    writers = [("trajectory.csv", lambda path: write_csv(result, path))]
    return _write_outputs(out, {"summary.json": result.summary()}, figures, writers)


def _print_summary(summary) -> None:
    fin, world = summary.final, summary.final_world
    print(
        f"scenario: {summary.scenario}   status: {summary.status}"
        + (f" ({summary.message})" if summary.message else "")
    )
    ini = summary.initial
    print(
        f"from (y, theta) = ({ini.y:.6g} m, {ini.theta:.6g} rad) relative to the line: "
        f"(c1, c3) = ({ini.c1:.6g}, {ini.c3:.6g})"
    )
    late = summary.outcome == "converged" and summary.settling_time is None
    print(
        f"outcome: {summary.outcome}"
        + (f", but only after the {fin.t:g} s record" if late else "")
        + f"  (from records up to {summary.look_horizon:g} s; "
        f"tail growth rate {_g(summary.growth_rate, '.3g')} /s)"
    )
    print(
        f"final, relative to the line (t = {fin.t:g} s): along = {fin.x:.6g} m, "
        f"y = {fin.y:.3e} m, theta = {fin.theta:.3e} rad, c1 = {fin.c1:.3e}, c3 = {fin.c3:.3e}"
    )
    print(f"  (world: x = {world.x:.6g} m, y = {world.y:.6g} m, theta = {world.theta:.6g} rad)")
    ts = summary.settling_time
    print(f"settling time: {'not settled' if ts is None else f'{ts:g} s'}  [{summary.settle_band}]")
    for name in ("c1", "c3", "y", "theta"):
        os_ = getattr(summary.overshoot, name)
        os_text = "n/a" if os_ is None else f"{100 * os_:.1f} %"
        print(f"  {name:<6} peak |.| = {getattr(summary.peak, name):.4g}   overshoot = {os_text}")
    print(f"  peak |omega| = {summary.peak.omega:.4g} rad/s")
    print(
        f"V decreased monotonically: {summary.V_monotone} (largest rise {summary.V_max_increase:.2e})"
    )
    print(f"image and world models agree to {summary.image_world_max_diff:.2e}")
    print("peaks and overshoots: relative to the line, over the output samples")


def _warn_unsettled(summary) -> None:
    """On stderr, whatever the mode: a run that did not converge, or did not settle in its record."""
    fin = summary.final
    if summary.outcome != "converged" or summary.settling_time is None:
        what = (
            f"did not converge ({summary.outcome})"
            if summary.outcome != "converged"
            else f"did not settle within the {fin.t:g} s record (it converges, over "
            f"{summary.look_horizon:g} s)"
        )
        print(
            f"warning: the loop {what}: at t = {fin.t:g} s it is {abs(fin.y):.3g} m from the line "
            f"(it started {abs(summary.initial.y):.3g} m away), heading {fin.theta:.3g} rad from it",
            file=sys.stderr,
        )


#: The folder of ``--out`` where ``linetrack sweep`` saves finished chunks until it is done.
SWEEP_CHUNKS = "sweep-chunks"


def _scheduler_error() -> type[Exception]:
    """The error of an unreachable ``--scheduler`` (no equation)."""
    from .numeric.chunks import SchedulerError

    return SchedulerError


def _cmd_sweep(args: argparse.Namespace) -> int:
    if args.scheduler is not None:  # refused in a second, before the numeric stack is imported
        from .numeric import chunks

        try:
            chunks.parse_scheduler(args.scheduler)
            chunks.probe(args.scheduler)
        except chunks.SchedulerError as exc:
            raise InputError(str(exc)) from None
    from tqdm import tqdm

    from .numeric import sweep

    scenario = _scenario(args.scenario)
    try:
        grid = sweep.load_grid(args.grid)
        sweep.check_grid(grid, scenario)
    except sweep.GridError as exc:
        raise InputError(f"grid: {exc}") from None
    out = _out_dir(args.out)
    est = sweep.estimate(grid)
    print(
        f"sweep: {grid.n_points} grid points x {max(1, len(grid.poses))} initial poses = "
        f"{est.loops} closed loops; about {est.memory_mb:.0f} MB"
        + (f"; on Dask ({args.scheduler})" if args.scheduler else ""),
        file=sys.stderr,
    )
    folder = out / SWEEP_CHUNKS
    run = functools.partial(
        sweep.run_sweep,
        grid,
        scenario,
        scheduler=args.scheduler,
        chunk_folder=folder,
        resume=args.resume,
        notice=lambda message: print(f"linetrack: warning: {message}", file=sys.stderr),
    )
    try:
        if args.scheduler:  # Dask's progress bar shows the chunks
            result = run()
        else:
            with tqdm(total=est.loops, unit="loop", file=sys.stderr, disable=None) as bar:
                result = run(progress=bar.update)
    except _scheduler_error() as exc:
        raise InputError(str(exc)) from None
    paths = _write_sweep(result, out)
    shutil.rmtree(folder, ignore_errors=True)  # the outputs are complete: no resume needed
    summary = result.summary()
    if args.json:
        print(_dumps(summary))
    else:
        _print_sweep(summary)
        for path in paths:
            print(f"wrote {path}")
    return 0


def _write_sweep(result, out: Path) -> list[Path]:
    from .numeric import sweep
    from .publish import plots

    figures = [
        ("sweep_heatmaps.png", plots.plot_sweep_heatmaps(result)),
        ("pole_paths.png", plots.plot_pole_paths(result)),
        ("linear_vs_nonlinear.png", plots.plot_linear_vs_nonlinear(result)),
    ]
    writers = [("sweep.csv", lambda path: sweep.write_csv(result, path))]
    return _write_outputs(out, {"sweep_summary.json": result.summary()}, figures, writers)


def _g(value, fmt: str = ".3g") -> str:
    return "n/a" if value is None else format(value, fmt)


def _print_sweep(summary) -> None:
    outcomes = ", ".join(f"{k} {v}" for k, v in summary.outcomes.items() if v)
    print(
        f"rows: {summary.closed_loops} ({summary.distinct_loops} distinct loops: rows with the same "
        f"K2/K1, K3/K1, s and pose are one loop); outcomes: {outcomes}"
    )
    poses = "; ".join(f"(y, theta) = ({y:g} m, {th:g} rad)" for y, th in summary.initial_poses)
    print(f"initial poses, relative to the line: {poses}")
    print(f"linear/nonlinear disagreements on y overshoot: {summary.disagreements}")
    print(f"criterion: {summary.criterion}")
    for label in ("best", "best_at_scenario_speed", "paper"):
        rec = getattr(summary, label)
        if rec is None:
            print(f"{label}: none meets the criterion")
            continue
        print(
            f"{label}: K2/K1 = {rec.K2_over_K1:.4g}, K3/K1 = {rec.K3_over_K1:.4g}, s = {rec.s:.4g} "
            f"(K1 = {rec.K1:.4g}, K2 = {rec.K2:.4g}, K3 = {rec.K3:.4g}): {rec.outcome}, "
            f"zeta {_g(rec.zeta)}; worst over the poses: settling {_g(rec.settling_time, '.3f')} s, "
            f"overshoot y {_g(rec.overshoot_y)}, peak |omega| {rec.peak_omega:.3g} rad/s"
        )
        for pf in rec.per_pose:
            print(
                f"    from (y, theta) = ({pf.y0:g}, {pf.theta0:g}): {pf.outcome}, settling "
                f"{_g(pf.settling_time, '.3f')} s, peak |omega| {pf.peak_omega:.3g} rad/s"
            )
    v = summary.validation
    print(
        f"batch simulator vs {v.reference} on {v.sample} loops: max |error| = {v.max_abs_error:.2e}"
        f" (the reference's two integrations differ by at most {v.reference_agreement:.1e})"
    )
    tm = summary.timing
    print(
        f"nonlinear: {_g(tm.nonlinear_loops_per_second, '.0f')} closed loops/s; "
        f"total {tm.total_seconds:.1f} s"
    )


def _cmd_robustness(args: argparse.Namespace) -> int:
    from . import robustness
    from .inputs import InputFileError, load_toml

    scenario = _scenario(args.scenario)
    data = {}
    if args.config:
        try:
            data = load_toml(args.config, "--config")
        except InputFileError as exc:
            raise InputError(f"robustness config: {exc}") from None
    try:
        cfg = robustness.config_from_dict(data)
        robustness.config.check_size(scenario, cfg)
    except robustness.RobustnessError as exc:
        raise InputError(f"robustness config: {exc}") from None
    out = _out_dir(args.out)
    results = _robustness_with_progress(scenario, cfg)
    paths = _write_outputs(out, {"robustness.json": results}, results.plots())
    if args.json:
        print(_dumps(results))
    else:
        for row in results.table:
            print(f"{row.effect:<38} {row.margin}")
        for path in paths:
            print(f"wrote {path}")
    return 0


def _cmd_design(args: argparse.Namespace) -> int:
    from .robot.design import DesignError, design, designed_toml

    scenario = _scenario(args.scenario)
    out = _out_dir(args.out)
    print("design: choosing omega_n and verifying the gains", file=sys.stderr, flush=True)
    try:
        result = design(scenario)
    except DesignError as exc:
        raise InputError(str(exc)) from None
    from .files import atomic_write

    text = designed_toml(result)
    paths = _write_outputs(
        out,
        {"design.json": result},
        [],
        [("designed.toml", lambda path: atomic_write(path, text))],
    )
    if args.json:
        print(_dumps(result))
        return 0
    print(
        f"gains: K1 = {result.K1:.6g}, K2 = {result.K2:.6g}, K3 = {result.K3:.6g} (only K2/K1 and "
        f"K3/K1 matter), for f = {result.f:.6g}, h = {result.h:.6g} m, s = {result.s:.6g} m/s; "
        f"a = f s / h = {result.a:.6g} {'px/s' if scenario.sensor is not None else 'm/s'} "
        f"(the image's speed per radian of heading)"
    )
    print(
        f"linearised loop: zeta = {result.zeta:.4g}, omega_n = {result.omega_n:.4g} rad/s; "
        f"omega_n set by {result.binding}"
    )
    width = max(len(r.target) for r in result.rows)
    for r in result.rows:
        mark = "ok  " if r.met else "FAIL"
        print(f"  {mark} {r.target:<{width}}  asked {r.asked}; got {r.achieved}")
    _print_margins(result.margins)
    print("every target met" if result.all_met else "not every target can be met: see FAIL above")
    for path in paths:
        print(f"wrote {path}")
    return 0


def _cmd_codegen(args: argparse.Namespace) -> int:
    scenario = _scenario(args.scenario)  # bad input is refused before the numeric stack loads
    out = _out_dir(args.out)
    import tempfile

    from .robot.codegen import write_controller

    with tempfile.TemporaryDirectory(prefix="linetrack-codegen-") as tmp:
        files = write_controller(scenario, Path(tmp))
        from .files import atomic_write

        texts = {p.name: p.read_text(encoding="utf-8") for p in files}
    items = [(name, lambda path, t=t: atomic_write(path, t)) for name, t in texts.items()]
    from .files import write_output_set

    paths = write_output_set(out, items)
    if args.json:
        print(
            _dumps(
                {"files": [str(p) for p in paths], "gains": [scenario.K1, scenario.K2, scenario.K3]}
            )
        )
        return 0
    for path in paths:
        print(f"wrote {path}")
    print(f"build: gcc -std=c99 -Wall -Werror -O2 {out}/main.c {out}/linetrack_controller.c -lm")
    return 0


def _direction_scenario(path: str | None):
    if path is not None:
        return _scenario(path)
    from .publish.results import direction_scenario

    return direction_scenario()


def _run_study(run, error, scenario, desc: str):
    """Run a Section VII study with a progress bar; its own error becomes an input error (exit 2)."""
    from tqdm import tqdm

    with tqdm(total=1, unit="run", file=sys.stderr, disable=None, desc=desc) as bar:

        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.n = done
            bar.refresh()

        try:
            return run(scenario, progress=progress)
        except error as exc:
            raise InputError(f"scenario: {exc}") from None


def _run_direction(scenario):
    from .direction.study import DirectionError, run_direction

    return _run_study(run_direction, DirectionError, scenario, "direction maps")


def _write_direction(study, out: Path) -> list[Path]:
    from .direction.study import write_maps_csv
    from .publish.direction_plots import direction_figures

    return _write_outputs(
        out,
        {"direction.json": study},
        direction_figures(study),
        [("direction_maps.csv", lambda path: write_maps_csv(study, path))],
    )


def _cmd_direction(args: argparse.Namespace) -> int:
    scenario = _direction_scenario(args.scenario)
    out = _out_dir(args.out)
    study = _run_direction(scenario)
    paths = _write_direction(study, out)
    if args.json:
        print(_dumps(study))
        return 0
    lim = study.limits
    print(
        f"scenario: {study.scenario}; limits {lim['y_min_effective']:.4g} < y < "
        f"{lim['y_max_effective']:.4g} m, |omega| <= {lim['omega_max']:.4g} rad/s, "
        f"R = {lim['turning_radius']:.4g} m"
    )
    print(
        f"feasible set: {100 * study.feasible_fraction:.2f} % of {study.grid['poses']} initial poses; "
        f"U-turn possible: {'yes' if study.u_turn_possible else 'no'}; "
        f"ours' guarantee (each limit > 2R from the line): {'yes' if study.ours_guarantee else 'no'}"
    )
    failed = [p["name"] for p in study.proofs if not p["ok"]]
    print(
        f"proofs: {len(study.proofs) - len(failed)} of {len(study.proofs)} confirmed by sympy"
        + (f"; NOT confirmed: {', '.join(failed)}" if failed else "")
    )
    print(
        f"{'controller':<10} {'converged':>10} {'violations':>10} {'median t':>9} {'worst t':>8} {'peak |w|':>9}"
    )
    for r in study.controllers:
        med = "-" if r.median_settling_time is None else f"{r.median_settling_time:.2f}"
        worst = "-" if r.worst_settling_time is None else f"{r.worst_settling_time:.2f}"
        print(
            f"{r.name:<10} {100 * r.converged_fraction:>9.2f}% {r.violations:>10d} {med:>9} {worst:>8} {r.peak_omega:>9.3g}"
        )
    nz = study.noise
    print(
        f"camera loop: noise {nz['noise']:g} per image coordinate, {nz['frame_rate']:g} fps, "
        f"{nz['latency_frames']} frame(s) late; ours keeps {nz['ours_margin']:.3g} m inside the limits"
    )
    print(
        f"{'controller':<10} {'in band':>9} {'violations':>10} {'inside margin':>13} {'sign changes':>12} {'worst run':>9}"
    )
    for r in study.noisy:
        print(
            f"{r.name:<10} {100 * r.in_band_fraction:>8.2f}% {r.violations:>10d} "
            f"{r.violations_inside_margin:>13d} {r.sign_changes:>12d} {r.chattering:>10d} "
            f"{r.worst_chattering:>9d}"
        )
    ref = study.reference
    if ref["median_ratio"] is not None:
        print(
            f"least time (CasADi/IPOPT) on {ref['solved']} of {ref['poses']} sample poses: ours takes "
            f"{ref['median_ratio']:.3g}x it (median), {ref['worst_ratio']:.3g}x (worst)"
        )
    for path in paths:
        print(f"wrote {path}")
    return 0


def _endpoint_scenario(path: str | None):
    if path is not None:
        return _scenario(path)
    from .publish.results import endpoint_scenario

    return endpoint_scenario()


def _run_endpoint(scenario):
    from .endpoint.study import EndpointError, run_endpoint

    return _run_study(run_endpoint, EndpointError, scenario, "end-point maps")


def _write_endpoint(study, out: Path) -> list[Path]:
    from .endpoint.study import write_maps_csv
    from .publish.endpoint_plots import endpoint_figures

    return _write_outputs(
        out,
        {"endpoint.json": study},
        endpoint_figures(study),
        [("endpoint_maps.csv", lambda path: write_maps_csv(study, path))],
    )


def _endpoint_table(rows) -> None:
    print(
        f"{'controller':<10} {'parked':>8} {'E lost':>7} {'median t':>9} {'worst t':>8} "
        f"{'peak |s|':>9} {'peak |w|':>9} {'reversals':>9}"
    )
    for r in rows:
        med = "-" if r.median_time is None else f"{r.median_time:.2f}"
        worst = "-" if r.worst_time is None else f"{r.worst_time:.2f}"
        print(
            f"{r.name:<10} {100 * r.success_fraction:>7.2f}% {r.fov_violations:>7d} {med:>9} "
            f"{worst:>8} {r.peak_s:>9.3g} {r.peak_omega:>9.3g} {r.reversals:>9d}"
        )


def _cmd_endpoint(args: argparse.Namespace) -> int:
    scenario = _endpoint_scenario(args.scenario)
    out = _out_dir(args.out)
    study = _run_endpoint(scenario)
    paths = _write_endpoint(study, out)
    if args.json:
        print(_dumps(study))
        return 0
    img, lim, fg = study.image, study.limits, study.fov_guarantee
    print(
        f"scenario: {study.scenario}; the image covers {img['p_min']:.4g} < p < {img['p_max']:.4g} m "
        f"ahead, {img['q_min']:.4g} < q < {img['q_max']:.4g} m to the right; |s| <= "
        f"{lim['s_max']:.4g} m/s, |omega| <= {lim['omega_max']:.4g} rad/s"
    )
    print(
        "Brockett: a continuous static feedback of the pose can park the robot: "
        f"{'yes' if study.brockett['smooth_static_feedback_possible'] else 'no'}; ours keeps E "
        f"in the image by proof: {'yes' if fg['holds'] else 'NO'} (lambda = {fg['lambda']:.4g}, "
        f"bound {fg['lambda_max']:.4g})"
    )
    failed = [p["name"] for p in study.proofs if not p["ok"]]
    print(
        f"proofs: {len(study.proofs) - len(failed)} of {len(study.proofs)} confirmed by sympy"
        + (f"; NOT confirmed: {', '.join(failed)}" if failed else "")
    )
    print(f"continuous loop, {study.grid['poses']} starts:")
    _endpoint_table(study.controllers)
    nz = study.noise
    print(
        f"camera loop: {nz['noise_px']:g} px noise, {nz['frame_rate']:g} fps, "
        f"{nz['latency_frames']} frame(s) late:"
    )
    _endpoint_table(study.noisy)
    ref = study.reference
    if ref["median_ratio"] is not None:
        print(
            f"shortest time to park found by IPOPT (CasADi, {ref['intervals']} intervals) on "
            f"{ref['solved']} of {ref['poses']} sample starts: ours takes "
            f"{ref['median_ratio']:.3g}x it (median), {ref['worst_ratio']:.3g}x (worst)"
        )
    val = study.validation
    print(
        f"RK4 maps against DOP853: positions within {val['max_position_error']:.2g} m, headings "
        f"within {val['max_heading_error']:.2g} rad: {'ok' if val['ok'] else 'NOT ok'}"
    )
    for path in paths:
        print(f"wrote {path}")
    return 0


def _robustness_with_progress(scenario, cfg):
    from tqdm import tqdm

    from . import robustness
    from .robustness.report import STUDIES

    with tqdm(total=len(STUDIES), unit="study", file=sys.stderr, disable=None) as bar:

        def step(name: str) -> None:
            bar.set_postfix_str(name)
            bar.update()

        return robustness.run_all(scenario, cfg, progress=step)


def _cmd_report(args: argparse.Namespace) -> int:
    from . import robustness
    from .numeric import sweep
    from .numeric.linearization import linearize
    from .numeric.scenario import paper_scenario
    from .numeric.simulation import simulate
    from .paper.verification import verify
    from .publish.report import write_verification

    out = _out_dir(args.out)
    ver = verify()
    paths = write_verification(out, ver)
    scenario = paper_scenario()
    lin = linearize(scenario)
    paths += _write_outputs(out, {"linearization.json": lin.to_json()}, [])
    paths += _write_simulation(simulate(scenario), out / "simulation")
    print("report: sweeping the default grid", file=sys.stderr, flush=True)
    result = sweep.run_sweep(sweep.default_grid(), scenario)
    paths += _write_sweep(result, out / "sweep")
    print("report: the robustness studies", file=sys.stderr, flush=True)
    rob = _robustness_with_progress(scenario, robustness.RobustnessConfig())
    paths += _write_outputs(out / "robustness", {"robustness.json": rob}, rob.plots())
    print("report: the directed-line study (Section VII)", file=sys.stderr, flush=True)
    from .direction.study import verdicts as direction_verdicts
    from .publish.results import direction_scenario

    dirstudy = _run_direction(direction_scenario())
    paths += _write_direction(dirstudy, out / "direction")
    print("report: the end-point study (Section VII)", file=sys.stderr, flush=True)
    from .endpoint.study import verdicts as endpoint_verdicts
    from .publish.results import endpoint_scenario

    epstudy = _run_endpoint(endpoint_scenario())
    paths += _write_endpoint(epstudy, out / "endpoint")
    if not args.skip_notebooks:
        import tempfile

        from .publish import results
        from .publish.notebooks import NotebookFailed, build_reports

        facts = {
            "verification": ver.to_json(),
            "linearization": lin.to_json(),
            "sweep": result.summary().to_json(),
            "robustness_verdicts": robustness.report.verdicts(rob),
            "direction_verdicts": direction_verdicts(dirstudy),
            "endpoint_verdicts": endpoint_verdicts(epstudy),
            "fig4": str((out / "simulation" / "fig4_coefficients.png").resolve()),
        }
        with tempfile.TemporaryDirectory(prefix="linetrack-results-") as stored:
            results.store(
                Path(stored), sweep=result, robustness=rob, direction=dirstudy, endpoint=epstudy
            )
            previous = os.environ.get(results.ENV)
            os.environ[results.ENV] = stored
            try:
                paths += build_reports(out, facts)
            except (NotebookFailed, RuntimeError) as exc:
                print(
                    f"linetrack: report failed; the previous PDFs are left in place.\n{exc}",
                    file=sys.stderr,
                )
                return 1
            finally:
                if previous is None:
                    os.environ.pop(results.ENV, None)
                else:
                    os.environ[results.ENV] = previous
    for path in paths:
        print(f"wrote {path}")
    return 0


def _cmd_explore(args: argparse.Namespace) -> int:
    import subprocess

    from .publish.explorer import voila_command

    cmd = voila_command(args.port, args.ip, browser=args.browser)
    print(f"linetrack explore: http://{args.ip}:{args.port}/ (Ctrl-C stops it)", flush=True)
    try:
        return subprocess.call(cmd)
    except KeyboardInterrupt:
        return 130


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``linetrack`` (``check`` judges Eqs. (1)-(16)).

    Returns
    -------
    argparse.ArgumentParser
        With one subparser per subcommand.
    """
    from . import __version__

    parser = argparse.ArgumentParser(
        prog="linetrack",
        description="Symbolic and numerical analysis of image-based line tracking.",
        epilog="Exit status: 0 success, 1 a failed self-consistency check, 2 bad input, "
        "130 interrupted, 141 closed pipe.",
    )
    parser.add_argument("--version", action="version", version=f"linetrack {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    def subcommand(name: str, helptext: str, description: str, example: str, run):
        cmd = sub.add_parser(
            name,
            help=helptext,
            description=description,
            epilog=f"example:\n  {example}",
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        cmd.set_defaults(run=run)
        return cmd

    def command(name, helptext, description, example, run, out=None, json_help=None):
        cmd = subcommand(name, helptext, description, example, run)
        cmd.add_argument("--scenario", metavar="FILE", help="scenario TOML (default: the paper's)")
        if out is not None:
            cmd.add_argument("--out", default=out, help=f"output folder (default: {out})")
        cmd.add_argument("--json", action="store_true", help=json_help or "print one JSON object")
        return cmd

    check = subcommand(
        "check",
        "printed against derived, Eqs. (1)-(16)",
        "Set every equation of the paper, as printed, beside its sympy derivation from the "
        "camera geometry and the unicycle model, with a verdict (agrees, differs, typo).",
        "linetrack check --json | python -m json.tool",
        _cmd_check,
    )
    check.add_argument("--json", action="store_true", help="print one JSON object")
    command(
        "linearize",
        "the closed loop linearised at c = 0",
        "CasADi's Jacobian of Eqs. (11) + (14) at c = 0, python-control's poles and damping.",
        "linetrack linearize --scenario my_robot.toml",
        _cmd_linearize,
    )
    command(
        "simulate",
        "simulate the closed loop",
        "Simulate the closed loop in the image and on the floor (CVODES); write trajectory.csv, "
        "summary.json and the figures.",
        "linetrack simulate --scenario my_robot.toml --out runs/mine",
        _cmd_simulate,
        "reports/simulation",
        "print the summary as JSON",
    )
    sw = command(
        "sweep",
        "sweep the gains and speed",
        "Sweep (K1, K2, K3, s) over a grid, linear and nonlinear (batch RODAS4, checked "
        "against a DOP853 + RODAS4 reference); write sweep.csv, sweep_summary.json and the "
        "plots. --scheduler runs the chunks on Dask.",
        "linetrack sweep --grid my_grid.toml --out runs/sweep",
        _cmd_sweep,
        "reports/sweep",
        "print the summary as JSON",
    )
    sw.add_argument("--grid", metavar="FILE", help="grid TOML (default: the packaged grid)")
    sw.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the chunks on Dask: a scheduler's address (tcp://host:8786) or local:N for "
        "N worker processes here; the CSV is the same as without",
    )
    sw.add_argument(
        "--resume",
        action="store_true",
        help=f"use the chunks an interrupted run left in DIR/{SWEEP_CHUNKS} (same inputs only) "
        "and do only the rest",
    )
    rob = command(
        "robustness",
        "test the robustness claim",
        "Test the paper's robustness claim effect by effect: calibration, mounting, noise, "
        "sampling and delay, saturation, a loop closed on rendered images.",
        "linetrack robustness --config settings.toml --json",
        _cmd_robustness,
        "reports/robustness",
        "print the results as JSON",
    )
    rob.add_argument("--config", metavar="FILE", help="robustness settings TOML (see README)")
    command(
        "design",
        "gains from targets, verified",
        "Choose K1, K2, K3 for the [design] targets of a scenario (damping, settling time, "
        "omega_max, no crossing, poses) on its robot ([sensor], camera.h, robot.s), verify them on "
        "the nonlinear, sampled and saturated loops, and write design.json and designed.toml.",
        "linetrack design --scenario my_robot.toml --out runs/design",
        _cmd_design,
        "reports/design",
        "print the design as JSON",
    )
    command(
        "codegen",
        "the controller as C code",
        "Write Eq. (6) from two image points (pixels) and the law (14) with the scenario's gains "
        "as self-contained C (CasADi), with an example main.c.",
        "linetrack codegen --scenario runs/design/designed.toml --out runs/c",
        _cmd_codegen,
        "reports/codegen",
    )
    command(
        "direction",
        "Section VII, problem 1: a directed line",
        "A directed (two-coloured) line from every heading, with lateral limits and an actuator "
        "limit: the feasible set, sympy proofs, maps of the paper's law, Samson's, the guiding "
        "vector field, a barrier Lyapunov law and ours over the initial poses, with noise and "
        "latency, against a minimum-time reference; write direction.json, direction_maps.csv and "
        "the figures. Default scenario: the packaged direction.toml.",
        "linetrack direction --scenario my_corridor.toml --out runs/direction",
        _cmd_direction,
        "reports/direction",
        "print the study as JSON",
    )
    command(
        "endpoint",
        "Section VII, problem 2: park on the end point",
        "Park on the end point of a directed line, the speed now a control, with the end point "
        "kept in the image and |s|, |omega| limited: Brockett's condition, sympy proofs, maps of "
        "the textbook polar law (two gain sets), Aicardi et al.'s law and ours over the starts, "
        "with pixel noise and latency, against the least time to park; write endpoint.json, "
        "endpoint_maps.csv and the figures. Default scenario: the packaged endpoint.toml.",
        "linetrack endpoint --scenario my_robot.toml --out runs/endpoint",
        _cmd_endpoint,
        "reports/endpoint",
        "print the study as JSON",
    )
    report = subcommand(
        "report",
        "write the reports",
        "Write the verification, linearisation, simulation and sweep of the paper's scenario, "
        "execute the notebooks and build their PDFs and linetrack-report.pdf.",
        "linetrack report --out reports",
        _cmd_report,
    )
    report.add_argument("--out", default="reports", help="output folder (default: reports)")
    report.add_argument("--skip-notebooks", action="store_true", help="no notebooks and no PDFs")
    explore = subcommand(
        "explore",
        "the explorer: sliders, live (Voila)",
        "Serve the explorer, a notebook of ipywidgets sliders (K2/K1, K3/K1, s, latency, pixel "
        "noise, omega_max) that shows the path in the world and in the image, V(t), omega(t), "
        "the poles, the margins and the outcome live, with Voila (the 'explorer' extra).",
        "linetrack explore --port 8866",
        _cmd_explore,
    )
    explore.add_argument("--port", type=int, default=8866, help="TCP port (default: 8866)")
    explore.add_argument("--ip", default="127.0.0.1", help="address (default: 127.0.0.1)")
    explore.add_argument("--browser", action="store_true", help="open a web browser")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``linetrack``: verdicts on Eqs. (1)-(16) and the reports.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; defaults to ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit status: 0 success, 1 a failed self-consistency check,
        2 bad input, 130 interrupted (Ctrl-C; the output folder keeps its
        previous files), 141 the reader of the output went away (a closed
        pipe, as in ``linetrack check --json | head``; nothing is printed).
    """
    try:
        args = build_parser().parse_args(argv)
        status = int(args.run(args))
        sys.stdout.flush()  # a closed pipe shows here, not at interpreter exit
        return status
    except InputError as exc:
        print(f"linetrack: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("linetrack: interrupted; no output was replaced", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader closed the pipe: stop quietly, and keep Python's final flush quiet too.
        with contextlib.suppress(OSError, ValueError):
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
