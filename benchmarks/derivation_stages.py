"""Time the symbolic core stage by stage, and `linetrack check --json` end to end.

Stages run in order in one fresh process (later stages reuse earlier,
cached, results, as `linetrack check` does): geometry (Eqs. 1-6, 8-9),
Kurashiki (Eq. 7), dynamics (Eqs. 10-11 and the ViSP cross-check), Lyapunov
(Eqs. 12-16), then the comparisons and checks. A baseline sympy workload in
the same run gives machine-independent ratios. Prints one line per stage and,
last, ``total_seconds`` and ``check_cli_seconds``.
"""

from __future__ import annotations

import subprocess
import sys
import time


def _baseline() -> float:
    import sympy as sp

    z = sp.Symbol("z")
    t0 = time.perf_counter()
    sp.factor(sp.expand((z + 1) ** 30 * (z - 2) ** 30 * (z**2 + 3) ** 10))
    return time.perf_counter() - t0


def main() -> None:
    t_import = time.perf_counter()
    import sympy as sp  # noqa: F401

    from linetrack_analysis.paper import forms as paper
    from linetrack_analysis.paper import verification
    from linetrack_analysis.symbolic import geometry, interaction, kinematics, kurashiki, lyapunov

    import_s = time.perf_counter() - t_import
    eq7 = paper.printed("7").printed.rhs
    stages = {
        "geometry": lambda: (
            geometry.line_coefficients(),
            geometry.normalised_line(),
            geometry.lateral_offset_from_image(),
            geometry.two_point_observation(),
            geometry.nearest_point(),
            geometry.convention_table(),
        ),
        "kurashiki": lambda: (
            kurashiki.analyse_sign_formula(eq7),
            kurashiki.recovery_case_split(eq7),
            kurashiki.conventions_for_eq7(eq7),
        ),
        "dynamics": lambda: (
            kinematics.unicycle(),
            kinematics.image_dynamics(),
            interaction.image_dynamics_via_interaction_matrix(),
        ),
        "lyapunov": lambda: (
            lyapunov.lyapunov_derivative(),
            lyapunov.control_law(),
            lyapunov.closed_loop(),
            lyapunov.limit_on_c1_zero(),
            lyapunov.invariant_set_on_c1_zero(),
        ),
        "verification": verification.verify,
    }
    base = _baseline()
    print(f"baseline_seconds (sympy expand+factor workload): {base:.3f}")
    print(f"import_seconds: {import_s:.3f}")
    total = import_s
    for name, run in stages.items():
        t0 = time.perf_counter()
        run()
        dt = time.perf_counter() - t0
        total += dt
        print(f"stage {name:<13} {dt:7.3f} s   ({dt / base:6.1f} x baseline)")
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "linetrack_analysis.cli", "check", "--json"],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    cli = time.perf_counter() - t0
    print(f"total_seconds: {total:.3f}")
    print(f"check_cli_seconds: {cli:.3f}")


if __name__ == "__main__":
    main()
