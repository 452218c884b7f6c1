"""``linetrack explore``: the explorer, a notebook of sliders served live by Voila.

It computes no equation (no equation); the explorer is :mod:`..publish.explorer`.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

from .base import Argument, Command, Result, register

__all__ = ["Explore", "Served"]


@dataclass
class Served(Result):
    """Voila's exit status once it stops (130 on Ctrl-C; no equation)."""

    status: int = 0


@register
class Explore(Command):
    """``linetrack explore [--port 8866] [--ip 127.0.0.1] [--browser]`` (no equation)."""

    name = "explore"
    order = 110
    help = "the explorer: sliders, live (Voila)"
    description = (
        "Serve the explorer, a notebook of ipywidgets sliders (K2/K1, K3/K1, s, latency, pixel "
        "noise, omega_max) that shows the path in the world and in the image, V(t), omega(t), "
        "the poles, the margins and the outcome live, with Voila (the 'explorer' extra)."
    )
    example = "linetrack explore --port 8866"
    arguments = (
        Argument(("--port",), {"type": int, "default": 8866, "help": "TCP port (default: 8866)"}),
        Argument(("--ip",), {"default": "127.0.0.1", "help": "address (default: 127.0.0.1)"}),
        Argument(("--browser",), {"action": "store_true", "help": "open a web browser"}),
    )

    def run(self, args: argparse.Namespace) -> Served:
        """Serve the explorer until it is stopped.

        Parameters
        ----------
        args : argparse.Namespace
            The parsed arguments.

        Returns
        -------
        Served
            Voila's exit status.
        """
        import subprocess

        from ..publish.explorer import voila_command

        cmd = voila_command(args.port, args.ip, browser=args.browser)
        print(f"linetrack explore: http://{args.ip}:{args.port}/ (Ctrl-C stops it)", flush=True)
        try:
            return Served(subprocess.call(cmd))
        except KeyboardInterrupt:
            return Served(130)
