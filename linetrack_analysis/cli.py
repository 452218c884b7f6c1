"""The ``linetrack`` command line (presentation layer).

Subcommands
-----------
``linetrack check [--json]``
    Verdict on every equation (1)-(16) of the paper: printed against derived.
    Exit status 0 when the toolkit's derivations are self-consistent (a paper
    erratum is a finding, not a failure), 1 otherwise.
``linetrack report [--out DIR]``
    Write the verification into ``DIR`` (default ``reports``).

This module computes no equation itself; it presents the verdicts of
:mod:`.verification`. Bad input exits with status 2 and a message that names the key and the
value; nothing is written then.
"""

from __future__ import annotations

import argparse
import json
import sys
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


def _cmd_report(args: argparse.Namespace) -> int:
    from .report import write_verification

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out: {str(out)!r} exists and is not a folder")
    for path in write_verification(out):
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
