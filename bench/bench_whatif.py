"""Benchmarks of the what-if studio's library: sweeps, local sensitivity and Sobol' indices.

Each figure is printed with a baseline measured in the same process (these
machines are shared and noisy): the 100 x 100 sweep of exact spindle and
roller torques against a one-core loop over ``steady_torques`` at the same
points. Targets: sweep <= 0.4 s warm and >= 1.6x the loop; local sensitivity
over all parameters for 3 outputs <= 50 ms; Sobol' with 6 parameters and
N = 1024 (8,192 evaluations) of steady outputs <= 3 s.
Run: ``python bench/bench_whatif.py``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import cmpmodel  # noqa: E402
import cmpmodel.sensitivity as sensitivity  # noqa: E402
from cmpmodel import LocalEngine, Params, local_sensitivity, sobol, steady_torques, sweep  # noqa: E402


def best_of(fn, repeat=5):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench_sweep() -> None:
    p = Params()
    v = np.linspace(0.25, 4.0, 100)
    w = np.linspace(0.5, 12.0, 100)
    grid = {"process.pad_speed": v, "process.carrier_speed": w}
    outputs = ["spindle_torque", "roller_torque"]
    sweep(p, grid, outputs)  # warm: kernels, thread pool

    points = [p.updated({"process": {"pad_speed": float(vi), "carrier_speed": float(wj)}})
              for vi in v for wj in w]  # built before timing: the baseline is the torque calls alone

    def loop():
        for q in points:
            t = steady_torques(q)
            t.spindle_torque, t.roller_torque  # noqa: B018

    one = LocalEngine(1)
    t_sweep = best_of(lambda: sweep(p, grid, outputs))
    t_one = best_of(lambda: sweep(p, grid, outputs, engine=one))
    t_loop = best_of(loop, repeat=3)
    print(f"sweep 100x100 exact M_s, M_r: {t_sweep * 1e3:7.1f} ms (1 thread {t_one * 1e3:7.1f} ms)   "
          f"one-core loop over steady_torques: {t_loop * 1e3:7.1f} ms   speed-up {t_loop / t_sweep:5.1f}x   "
          "(target <= 400 ms, >= 1.6x)")


def bench_local() -> None:
    p = Params()
    outputs = ["spindle_torque", "roller_torque", "friction_coefficient"]
    r = local_sensitivity(p, outputs)
    t = best_of(lambda: local_sensitivity(p, outputs), repeat=7)
    print(f"local sensitivity, {len(r.parameters)} parameters x 3 outputs: {t * 1e3:8.1f} ms   "
          "(target <= 50 ms)")
    # the tornado of lesson 8: the roller ripple reads 12 of the 34 parameters (cmpmodel.reads); the
    # baseline evaluates every parameter's difference, as before the trace
    one = ["roller_ripple"]
    r = local_sensitivity(p, one)
    traced = best_of(lambda: local_sensitivity(p, one), repeat=15)
    keep = sensitivity._traced
    sensitivity._traced = lambda output: False
    try:
        every = best_of(lambda: local_sensitivity(p, one), repeat=15)
    finally:
        sensitivity._traced = keep
    print(f"local sensitivity of the roller ripple, {r.evaluations} runs: {traced * 1e3:6.2f} ms; every "
          f"parameter evaluated ({1 + 2 * len(r.parameters)} runs): {every * 1e3:6.2f} ms; "
          f"ratio {traced / every:.2f}")


def bench_sobol() -> None:
    p = Params()
    params = ["process.pad_speed", "process.carrier_speed", "process.pressure", "friction.mu_c",
              "friction.mu_s", "friction.stribeck_velocity"]
    outputs = ["spindle_torque", "roller_torque"]
    sobol(p, outputs, params, samples=64)  # warm
    t0 = time.perf_counter()
    r = sobol(p, outputs, params, samples=1024)
    t = time.perf_counter() - t0
    print(f"Sobol' 6 parameters, N = 1024 ({r.evaluations} evaluations), 2 outputs: {t:8.2f} s   "
          "(target <= 3 s)")


def main() -> None:
    cmpmodel.warmup()
    bench_sweep()
    bench_local()
    bench_sobol()


if __name__ == "__main__":
    main()
