"""The end-point maps against the batch simulator, in one process and one run.

The same number of closed loops over the same 20 s horizon:

- the batch simulator (RODAS4, numba, both cores) on the paper's loop, Eqs. (11) + (14), with
  the paper's gains from the paper's pose: the baseline;
- the end-point maps (RK4 at the study's step, numba, both cores), every controller, from a grid
  of starts of the packaged ``endpoint.toml``;
- the camera loop (noise, latency, exact arcs over frames) of the same.

Each is run three times, interleaved; medians. The last lines are
``maps_loops_per_second: X``, ``camera_loops_per_second: Y``, ``batch_loops_per_second: Z`` and
``ratio_maps_vs_batch: R``.
"""

from __future__ import annotations

import math
import time

import numpy as np

from linetrack_analysis.endpoint import laws, maps, study
from linetrack_analysis.numeric import batch, simulation
from linetrack_analysis.numeric.scenario import paper_scenario
from linetrack_analysis.publish.results import endpoint_scenario


def main() -> None:
    sc = endpoint_scenario()
    rect = study.image_rectangle(sc)
    prm = laws.parameters(sc, rect)
    ep, sn = sc.endpoint, sc.sensor
    rng = np.random.default_rng(1)
    m = 1000
    P = rng.uniform(rect[0], rect[1], m)
    Q = rng.uniform(rect[2], rect[3], m)
    TH = rng.uniform(-math.pi, math.pi, m)
    n_ctrl = len(laws.controller_names())
    ctrl = np.repeat(np.arange(n_ctrl), m)
    p0, q0, th0 = np.tile(P, n_ctrl), np.tile(Q, n_ctrl), np.tile(TH, n_ctrl)
    n = p0.size
    horizon = ep.horizon
    settings = (sn.frame_rate, sn.latency_frames, sn.noise_px, ep.line_length, ep.seed)

    paper = paper_scenario()
    params = np.tile([paper.K1, paper.K2, paper.K3, paper.f, paper.h, paper.s], (n, 1))
    c0 = np.tile(simulation.initial_coefficients(paper), (n, 1))

    t0 = time.perf_counter()
    maps.run_continuous(ctrl[:10], p0[:10], q0[:10], th0[:10], prm, 1.0, ep.dt)
    maps.run_sampled(ctrl[:10], p0[:10], q0[:10], th0[:10], np.arange(10), prm, 1.0, settings)
    batch.simulate_batch(params[:2], c0[:2], 1.0)
    print(f"compile_seconds: {time.perf_counter() - t0:.2f}")

    times: dict[str, list[float]] = {"maps": [], "camera": [], "batch": []}
    for _ in range(3):
        t0 = time.perf_counter()
        maps.run_continuous(ctrl, p0, q0, th0, prm, horizon, ep.dt)
        times["maps"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        maps.run_sampled(ctrl, p0, q0, th0, np.arange(n), prm, horizon, settings)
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
        maps.run_continuous(ctrl[sel], p0[sel], q0[sel], th0[sel], prm, horizon, ep.dt)
        print(f"maps_loops_per_second[{name}]: {sel.sum() / (time.perf_counter() - t0):.0f}")
    print(f"maps_loops_per_second: {n / med['maps']:.0f}")
    print(f"camera_loops_per_second: {n / med['camera']:.0f}")
    print(f"batch_loops_per_second: {n / med['batch']:.0f}")
    print(f"ratio_maps_vs_batch: {med['batch'] / med['maps']:.2f}")


if __name__ == "__main__":
    main()
