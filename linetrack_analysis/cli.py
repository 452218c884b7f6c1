"""The ``linetrack`` command line (presentation layer): the parser and ``main``, made from a registry.

Each subcommand is one :class:`.commands.base.Command` (its arguments declared once, ``run``
returning a :class:`.commands.base.Result` that writes and renders itself), registered in
:mod:`.commands`; :func:`build_parser` and :func:`main` are generated from that registry, so a
new command is one class and nothing here changes.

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
``linetrack design | codegen [--scenario FILE] [--out DIR] [--json]``
    Gains from targets, verified; the controller as C code.
``linetrack direction | endpoint [--scenario FILE] [--out DIR] [--json] [--scheduler ADDRESS]``
    The two Section VII studies, their maps on Dask with ``--scheduler``.
``linetrack report [--out DIR] [--skip-notebooks]``
    Write the verification, the linearisation, the simulation and the sweep
    of the paper's scenario into ``DIR`` (default ``reports``), execute the
    notebooks and build their PDFs and ``linetrack-report.pdf``
    (:func:`.publish.pipeline.build_report`).
``linetrack explore [--port 8866] [--ip 127.0.0.1] [--browser]``
    The explorer (Voila).

This module computes no equation itself; it presents the verdicts of
:mod:`.verification`. Bad input exits with status 2 and a message that names the key and the
value; nothing is written then.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from collections.abc import Sequence

from .commands.base import InputError
from .commands.sweep import SWEEP_CHUNKS

__all__ = ["SWEEP_CHUNKS", "InputError", "build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``linetrack`` (``check`` judges Eqs. (1)-(16)).

    Returns
    -------
    argparse.ArgumentParser
        With one subparser per registered command.
    """
    from . import __version__
    from .commands import commands

    parser = argparse.ArgumentParser(
        prog="linetrack",
        description="Symbolic and numerical analysis of image-based line tracking.",
        epilog="Exit status: 0 success, 1 a failed self-consistency check, 2 bad input, "
        "130 interrupted, 141 closed pipe.",
    )
    parser.add_argument("--version", action="version", version=f"linetrack {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for command in commands():
        command.add_to(sub)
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
