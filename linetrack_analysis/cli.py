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
``linetrack report [--out DIR]``
    Write the verification, the linearisation and the simulation of the
    paper's scenario into ``DIR`` (default ``reports``).

This module computes no equation itself; it presents the verdicts of
:mod:`.verification`. Bad input exits with status 2 and a message that names the key and the
value; nothing is written then.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

__all__ = ["InputError", "main"]


class InputError(ValueError):
    """Bad user input; the message names the key and the value (exit status 2)."""


def _cmd_check(args: argparse.Namespace) -> int:
    from .verification import verify

    report = verify()
    if args.json:
        print(json.dumps(report.to_json(), indent=2))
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
    out = Path(value)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out = {str(out)!r}: exists and is not a folder")
    return out


def _scenario(path: str | None):
    from .scenario import ScenarioError, ScenarioWarning, load_scenario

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
    from .linearization import linearize

    scenario = _scenario(args.scenario)
    lin = linearize(scenario)
    if args.json:
        print(json.dumps(lin.to_json(), indent=2))
        return 0
    data = lin.to_json()
    print(f"scenario: {scenario.name}")
    print("A (symbolic) =")
    for row in data["A_symbolic"]:
        print("  [" + ", ".join(f"{e:>16}" for e in row) + "]")
    print("A =")
    for row in lin.A:
        print("  [" + ", ".join(f"{e:16.10g}" for e in row) + "]")
    print("eigenvalues: " + ", ".join(f"{z.real:.10g}{z.imag:+.10g}j" for z in lin.eigenvalues))
    zeta = "undefined (omega_n = 0)" if lin.zeta is None else f"{lin.zeta:.10g}"
    print(f"omega_n = {lin.omega_n:.10g} rad/s, zeta = {zeta}: {lin.damping}")
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .simulation import simulate

    scenario = _scenario(args.scenario)
    out = _out_dir(args.out)
    result = simulate(scenario)
    summary = result.summary()
    paths = _write_simulation(result, out)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        _print_summary(summary)
        for path in paths:
            print(f"wrote {path}")
    return 0


def _write_simulation(result, out: Path) -> list[Path]:
    from . import plots
    from .files import atomic_write
    from .simulation import write_csv

    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "trajectory.csv", out / "summary.json"]
    write_csv(result, paths[0])
    atomic_write(paths[1], json.dumps(result.summary(), indent=2) + "\n")
    figures = {
        "fig4_coefficients.png": plots.plot_coefficients(result),
        "path.png": plots.plot_path(result),
        "lyapunov_omega.png": plots.plot_lyapunov_and_input(result),
    }
    for name, fig in figures.items():
        plots.save_figure(fig, out / name)
        paths.append(out / name)
    return paths


def _print_summary(summary: dict) -> None:
    fin = summary["final"]
    print(f"scenario: {summary['scenario']}   status: {summary['status']} {summary['message']}")
    print(
        f"final (t = {fin['t']:g} s): x = {fin['x']:.6g}, y = {fin['y']:.3e}, theta = {fin['theta']:.3e}, "
        f"c1 = {fin['c1']:.3e}, c3 = {fin['c3']:.3e}"
    )
    ts = summary["settling_time"]
    print(
        f"settling time: {'not settled' if ts is None else f'{ts:g} s'}  [{summary['settle_band']}]"
    )
    for name in ("c1", "c3", "y", "theta"):
        os_ = summary["overshoot"][name]
        os_text = "n/a" if os_ is None else f"{100 * os_:.1f} %"
        print(f"  {name:<6} peak |.| = {summary['peak'][name]:.4g}   overshoot = {os_text}")
    print(f"  peak |omega| = {summary['peak']['omega']:.4g} rad/s")
    print(
        f"V decreased monotonically: {summary['V_monotone']} (largest rise {summary['V_max_increase']:.2e})"
    )
    print(f"image and world models agree to {summary['image_world_max_diff']:.2e}")


def _cmd_report(args: argparse.Namespace) -> int:
    from .files import atomic_write
    from .linearization import linearize
    from .report import write_verification
    from .scenario import paper_scenario
    from .simulation import simulate

    out = _out_dir(args.out)
    paths = write_verification(out)
    scenario = paper_scenario()
    lin_path = out / "linearization.json"
    atomic_write(lin_path, json.dumps(linearize(scenario).to_json(), indent=2) + "\n")
    paths.append(lin_path)
    paths += _write_simulation(simulate(scenario), out / "simulation")
    for path in paths:
        print(f"wrote {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``linetrack`` (``check`` judges Eqs. (1)-(16)).

    Returns
    -------
    argparse.ArgumentParser
        With one subparser per subcommand.
    """
    parser = argparse.ArgumentParser(
        prog="linetrack",
        description="Symbolic and numerical analysis of image-based line tracking.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    check = sub.add_parser("check", help="printed against derived, Eqs. (1)-(16)")
    check.add_argument("--json", action="store_true", help="print one JSON object")
    check.set_defaults(run=_cmd_check)
    lin = sub.add_parser("linearize", help="the closed loop linearised at c = 0")
    lin.add_argument("--scenario", metavar="FILE", help="scenario TOML (default: the paper's)")
    lin.add_argument("--json", action="store_true", help="print one JSON object")
    lin.set_defaults(run=_cmd_linearize)
    sim = sub.add_parser("simulate", help="simulate the closed loop")
    sim.add_argument("--scenario", metavar="FILE", help="scenario TOML (default: the paper's)")
    sim.add_argument(
        "--out", default="reports/simulation", help="output folder (default: reports/simulation)"
    )
    sim.add_argument("--json", action="store_true", help="print the summary as JSON")
    sim.set_defaults(run=_cmd_simulate)
    report = sub.add_parser("report", help="write the reports")
    report.add_argument("--out", default="reports", help="output folder (default: reports)")
    report.set_defaults(run=_cmd_report)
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
        2 bad input.
    """
    args = build_parser().parse_args(argv)
    try:
        return int(args.run(args))
    except InputError as exc:
        print(f"linetrack: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
