"""Time one slider move of the explorer: the record (``explore``) and the figure (``render``).

A move re-runs the 20 s loop at 30 fps (600 frames) with the moved value, its poles and
margins, and redraws the kept figure as a PNG, as ``publish.explorer.app`` does. Each of the
six sliders is moved five times to values across its range (after one warm-up state: the
first call compiles the sympy forms). The baseline is the same update drawing a new figure
each time (``figure`` then ``savefig``). Last line: ``explorer_update_seconds: X`` (median
per move, record and figure).
"""

from __future__ import annotations

import io
import statistics
import time

from linetrack_analysis.publish import explorer


def main() -> None:
    defaults = {k: v[3] for k, v in explorer.SLIDERS.items()}
    plot = explorer._Plot()
    explorer.render(explorer.explore(**defaults), plot)  # warm-up
    rows = []
    for name, (lo, hi, _step, _default) in explorer.SLIDERS.items():
        for frac in (0.1, 0.3, 0.5, 0.7, 0.9):
            value = lo + frac * (hi - lo)
            if name == "latency_frames":
                value = round(value)
            state_args = {**defaults, name: value}
            t0 = time.perf_counter()
            state = explorer.explore(**state_args)
            t1 = time.perf_counter()
            explorer.render(state, plot)
            t2 = time.perf_counter()
            buf = io.BytesIO()
            explorer.figure(state).savefig(buf, format="png", dpi=72)
            t3 = time.perf_counter()
            rows.append((name, t1 - t0, t2 - t1, t3 - t2))
    for name in explorer.SLIDERS:
        mine = [r for r in rows if r[0] == name]
        rec = statistics.median(r[1] for r in mine)
        fig = statistics.median(r[2] for r in mine)
        print(f"{name:15s} record {rec:.3f} s  figure {fig:.3f} s  move {rec + fig:.3f} s")
    move = statistics.median(r[1] + r[2] for r in rows)
    worst = max(r[1] + r[2] for r in rows)
    fresh = statistics.median(r[1] + r[3] for r in rows)
    print(
        f"median move {move:.3f} s, worst {worst:.3f} s; with a new figure each time {fresh:.3f} s"
    )
    print(f"explorer_update_seconds: {move:.3f}")


if __name__ == "__main__":
    main()
