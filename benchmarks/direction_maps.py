"""The directed-line maps against the batch simulator, in one process and one run.

The same number of closed loops over the same 30 s horizon:

- the batch simulator (RODAS4, numba, both cores) on the paper's loop, Eqs. (11) + (14), with
  the paper's gains from the paper's pose: the baseline;
- the directed-line maps (RK4 at the study's step, numba, both cores), ours and every other
  controller, from a grid of initial poses of the packaged ``direction.toml``;
- the camera loop (noise, latency, exact arcs over frames) of the same.

Each is run three times, interleaved; medians. The last lines are
``maps_loops_per_second: X``, ``camera_loops_per_second: Y``, ``batch_loops_per_second: Z`` and
``ratio_maps_vs_batch: R``.
"""

from __future__ import annotations

import time

import numpy as np

from linetrack_analysis.direction import laws, maps, study
from linetrack_analysis.numeric import batch, simulation
from linetrack_analysis.numeric.scenario import paper_scenario
from linetrack_analysis.publish.results import direction_scenario


def main() -> None:
    sc = direction_scenario()
    lo, hi = study.effective_limits(sc)
    p = laws.parameters(sc, lo, hi)
    dr = sc.direction
    _, _, Y, TH = study.grid_poses(lo, hi, 50, 80)  # 4,000 poses
    n_ctrl = len(laws.controller_names())
    ctrl = np.repeat(np.arange(n_ctrl), Y.size)
    y0, th0 = np.tile(Y, n_ctrl), np.tile(TH, n_ctrl)
    n = y0.size
    horizon = dr.horizon
    settings = (dr.frame_rate, dr.latency_frames, dr.noise, sc.spacing, dr.seed)

    paper = paper_scenario()
    params = np.tile([paper.K1, paper.K2, paper.K3, paper.f, paper.h, paper.s], (n, 1))
    c0 = np.tile(simulation.initial_coefficients(paper), (n, 1))

    # compile everything first
    t0 = time.perf_counter()
    maps.run_continuous(ctrl[:10], y0[:10], th0[:10], p, 1.0, dr.dt)
    maps.run_sampled(ctrl[:10], y0[:10], th0[:10], np.arange(10), p, 1.0, settings)
    batch.simulate_batch(params[:2], c0[:2], 1.0)
    print(f"compile_seconds: {time.perf_counter() - t0:.2f}")

    times: dict[str, list[float]] = {"maps": [], "camera": [], "batch": []}
    for _ in range(3):
        t0 = time.perf_counter()
        maps.run_continuous(ctrl, y0, th0, p, horizon, dr.dt)
        times["maps"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        maps.run_sampled(ctrl, y0, th0, np.arange(n), p, horizon, settings)
        times["camera"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        batch.simulate_batch(params, c0, horizon)
        times["batch"].append(time.perf_counter() - t0)
    med = {k: float(np.median(v)) for k, v in times.items()}
    for k, v in med.items():
        print(f"{k}_seconds ({n} loops, {horizon:g} s, median of 3): {v:.3f}")
    for i, name in enumerate(laws.controller_names()):
        sel = ctrl == i
        t0 = time.perf_counter()
        maps.run_continuous(ctrl[sel], y0[sel], th0[sel], p, horizon, dr.dt)
        print(f"maps_loops_per_second[{name}]: {sel.sum() / (time.perf_counter() - t0):.0f}")
    print(f"maps_loops_per_second: {n / med['maps']:.0f}")
    print(f"camera_loops_per_second: {n / med['camera']:.0f}")
    print(f"batch_loops_per_second: {n / med['batch']:.0f}")
    print(f"ratio_maps_vs_batch: {med['batch'] / med['maps']:.2f}")


if __name__ == "__main__":
    main()
