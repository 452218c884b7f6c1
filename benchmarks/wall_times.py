"""Wall times a user waits for: each command cold and warm, bad input, and (``--make``) the two
commands of the README on a fresh clone.

Each command of the command line runs twice in a new process, with a derivation cache
(``LINETRACK_CACHE``) that is empty for the first run (**cold**, as on a fresh machine) and
filled by it for the second (**warm**, every later run). The Section VII studies run on a
small grid of their packaged scenarios (6 x 12 poses, 4 x 3 x 8 poses), so their figures are
the fixed costs, not the maps. Then each kind of bad input file, which must be refused (exit
status 2) in under a second. ``--make`` clones the repository into a temporary folder and times
``make test`` and ``make report`` there (set-up included and listed apart; about half an hour).

The last lines are one ``name: seconds`` per measurement.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

SMALL_DIRECTION = (
    "[limits]\ny_min = -1.0\ny_max = 1.5\nomega_max = 1.25\n"
    "[direction]\nn_y = 6\nn_theta = 12\nmpc_n_y = 1\nmpc_n_theta = 1\n"
)
SMALL_ENDPOINT = (
    'name = "small"\n[sensor]\nresolution = [640, 480]\nfov_deg = 60.0\nframe_rate = 30.0\n'
    "latency_frames = 1\nnoise_px = 0.5\n[camera]\nh = 0.4\n[limits]\ns_max = 0.3\n"
    "omega_max = 1.5\n[endpoint]\nn_u = 4\nn_v = 3\nn_theta = 8\nmpc_samples = 1\n"
)
BAD = {
    "bad scenario key": ("simulate", "--scenario", "{tmp}/bad.toml"),
    "bad [direction] key": ("direction", "--scenario", "{tmp}/bad_direction.toml"),
    "bad [endpoint] key": ("endpoint", "--scenario", "{tmp}/bad_endpoint.toml"),
    "bad grid value": ("sweep", "--grid", "{tmp}/bad_grid.toml"),
    "bad law expression": ("analyze", "--controller", "{tmp}/bad_law.toml"),
    "bad robustness key": ("robustness", "--config", "{tmp}/bad_robustness.toml"),
}
BAD_FILES = {
    "bad.toml": "[gains]\nK9 = 1\n",
    "bad_direction.toml": "[limits]\ny_min = -1.0\ny_max = 1.5\nomega_max = 1.25\n"
    "[direction]\nn_yy = 3\n",
    "bad_endpoint.toml": "[limits]\ns_max = 0.3\nomega_max = 1.5\n[endpoint]\nn_uu = 3\n",
    "bad_grid.toml": "[K1]\nvalues = [-1.0]\n",
    "bad_law.toml": '[controller]\nname = "x"\nkind = "line"\nomega = "c1 +"\n',
    "bad_robustness.toml": "[kappa]\nmiin = 0.5\n",
}
COMMANDS = {
    "check": ("check",),
    "linearize": ("linearize",),
    "simulate": ("simulate", "--out", "{out}/simulate"),
    "sweep (default grid)": ("sweep", "--out", "{out}/sweep"),
    "robustness": ("robustness", "--out", "{out}/robustness"),
    "design": (
        "design",
        "--scenario",
        str(ROOT / "linetrack_analysis/scenarios/example_robot.toml"),
        "--out",
        "{out}/design",
    ),
    "codegen": ("codegen", "--out", "{out}/codegen"),
    "direction (6 x 12 poses)": (
        "direction",
        "--scenario",
        "{tmp}/small_direction.toml",
        "--out",
        "{out}/direction",
    ),
    "endpoint (4 x 3 x 8 poses)": (
        "endpoint",
        "--scenario",
        "{tmp}/small_endpoint.toml",
        "--out",
        "{out}/endpoint",
    ),
    "analyze --quick (kanayama)": (
        "analyze",
        "--controller",
        str(ROOT / "docs/examples/controllers/kanayama.toml"),
        "--quick",
        "--out",
        "{out}/analyze",
    ),
}


def _run(argv: tuple[str, ...], tmp: Path, env: dict[str, str], run: int) -> tuple[float, int]:
    args = [a.format(tmp=tmp, out=tmp / f"run{run}") for a in argv]
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "linetrack_analysis.cli", *args],
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    return time.perf_counter() - t0, proc.returncode


def commands(tmp: Path) -> list[tuple[str, float]]:
    """Each command cold and warm; each bad input once (warm)."""
    (tmp / "small_direction.toml").write_text(SMALL_DIRECTION)
    (tmp / "small_endpoint.toml").write_text(SMALL_ENDPOINT)
    for name, text in BAD_FILES.items():
        (tmp / name).write_text(text)
    env = {**os.environ, "LINETRACK_CACHE": str(tmp / "cache")}
    rows = []
    print(f"{'command':30s} {'cold [s]':>9s} {'warm [s]':>9s}")
    for name, argv in COMMANDS.items():
        cold, st1 = _run(argv, tmp, env, 1)
        warm, st2 = _run(argv, tmp, env, 2)
        flag = "" if st1 == st2 == 0 else f"  (exit {st1}, {st2})"
        print(f"{name:30s} {cold:9.2f} {warm:9.2f}{flag}", flush=True)
        rows += [(f"{name} cold", cold), (f"{name} warm", warm)]
    print(f"\n{'bad input (exit 2 wanted)':30s} {'[s]':>9s}")
    for name, argv in BAD.items():
        t, status = _run(argv, tmp, env, 1)
        print(f"{name:30s} {t:9.2f}  exit {status}", flush=True)
        rows.append((name, t))
    return rows


def make_targets(tmp: Path) -> list[tuple[str, float]]:
    """``make test`` and ``make report`` on a fresh clone of this repository's HEAD."""
    clone = tmp / "clone"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
    env = {**os.environ, "LINETRACK_CACHE": str(tmp / "make-cache")}
    rows = []
    for target in ("setup", "test", "report"):
        t0 = time.perf_counter()
        proc = subprocess.run(["make", target], cwd=clone, env=env, capture_output=True, text=True)
        t = time.perf_counter() - t0
        print(f"make {target:8s} {t / 60:6.1f} min  exit {proc.returncode}", flush=True)
        rows.append((f"make {target}", t))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--make", action="store_true", help="also time make test and make report")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="linetrack-wall-") as tmp:
        rows = commands(Path(tmp))
        if args.make:
            rows += make_targets(Path(tmp))
    print()
    for name, t in rows:
        print(f"{name}: {t:.2f}")


if __name__ == "__main__":
    main()
