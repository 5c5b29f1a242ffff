"""Wall-clock of slow trials with 1, 2 and 4 workers: speed-up and the optimiser's own share.

    python benches/parallel_bench.py [--trials 160] [--sleep 0.05] [--no-ray]
                                     [--json parallel_bench.json] [--markdown parallel_bench.md]

Every trial sleeps ``--sleep`` seconds (50 ms: a short simulation or a
robot's motion) and then returns a bowl reward, so the ideal wall time with
k workers is trials · sleep / k whatever the number of cores. Measured:

- the sequential loop, ``rlpf.optimize(f, bounds, n)``;
- ``rlpf.optimize(..., executor=ex, n_workers=k)`` for k = 1, 2, 4 on a
  ``ProcessPoolExecutor(k)`` and (unless ``--no-ray``) on
  ``rlpf.ray.RayExecutor`` tasks and actors over a local ``ray.init``,
  results told as they complete; and ordered at k = 4.

Columns: wall time, speed-up over the sequential loop, efficiency
(ideal / wall), the optimiser's share (the time ask + tell take, measured
alone for the same number of trials, over the wall time) and the driver's
share (the CPU time of the calling thread over the wall time: ask, tell,
submitting, the executor's client side and the futures' bookkeeping; the
trials run elsewhere). Pools and actors are started before the
clock starts (and warmed with one call per worker).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from collections.abc import Callable
from concurrent.futures import Executor, ProcessPoolExecutor, wait
from typing import Any

import numpy as np

import rlpf

BOUNDS = [[-5.0, 5.0]] * 4


def slow_trial(theta: np.ndarray, sleep: float) -> float:
    time.sleep(sleep)
    return float(-np.sum((theta - 1.0) ** 2))


class SlowTrial:
    """A picklable ``theta -> reward`` that sleeps first."""

    def __init__(self, sleep: float) -> None:
        self.sleep = sleep

    def __call__(self, theta: np.ndarray) -> float:
        return slow_trial(theta, self.sleep)


def timed(f: Callable[..., float], n: int, **kwargs: Any) -> tuple[float, float]:
    """(wall seconds, CPU seconds of this thread) of ``rlpf.optimize(f, BOUNDS, n, **kwargs)``."""
    wall, cpu = time.perf_counter(), time.thread_time()
    rlpf.optimize(f, BOUNDS, n, seed=0, **kwargs)
    return time.perf_counter() - wall, time.thread_time() - cpu


def warm(ex: Executor, k: int) -> None:
    wait([ex.submit(time.sleep, 0.2) for _ in range(k)])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--trials", type=int, default=160)
    parser.add_argument("--sleep", type=float, default=0.05)
    parser.add_argument("--no-ray", action="store_true")
    parser.add_argument("--json", default="parallel_bench.json")
    parser.add_argument("--markdown", default="parallel_bench.md")
    args = parser.parse_args(argv)
    n, f = args.trials, SlowTrial(args.sleep)
    ideal1 = n * args.sleep
    rows: list[dict[str, Any]] = []

    def record(executor: str, k: int, ordered: bool, wall: float, cpu: float) -> None:
        rows.append(
            {
                "executor": executor,
                "workers": k,
                "ordered": ordered,
                "wall_s": wall,
                "speedup": None,
                "efficiency": ideal1 / k / wall,
                "driver_cpu_s": cpu,
                "driver_share": cpu / wall,
            }
        )
        print(f"{executor:>18} k={k} ordered={ordered!s:5}: {wall:6.2f} s", file=sys.stderr)

    wall, cpu = timed(f, n)
    record("sequential loop", 1, True, wall, cpu)

    for k in (1, 2, 4):
        with ProcessPoolExecutor(k) as ex:
            warm(ex, k)
            wall, cpu = timed(f, n, executor=ex, n_workers=k)
            record("ProcessPool", k, False, wall, cpu)
            if k == 4:
                wall, cpu = timed(f, n, executor=ex, n_workers=k, ordered=True)
                record("ProcessPool", k, True, wall, cpu)

    if not args.no_ray:
        import ray

        from rlpf.ray import RayExecutor

        ray.init(num_cpus=4, include_dashboard=False, log_to_driver=False)
        for actors in (False, True):
            name = "Ray actors" if actors else "Ray tasks"
            for k in (1, 2, 4):
                with RayExecutor(k, actors=actors) as ex:
                    warm(ex, k)
                    wall, cpu = timed(f, n, executor=ex, n_workers=k)
                    record(name, k, False, wall, cpu)
        ray.shutdown()

    base = rows[0]["wall_s"]
    for r in rows:
        r["speedup"] = base / r["wall_s"]

    # What the optimiser alone costs per trial at this size (ask + tell, no trial).
    opt = rlpf.RLPF(BOUNDS, seed=0)
    t0 = time.perf_counter()
    for _ in range(n):
        theta = opt.ask()
        opt.tell(theta, float(-np.sum((theta - 1.0) ** 2)))
    ask_tell_us = 1e6 * (time.perf_counter() - t0) / n

    for r in rows:
        r["ask_tell_share"] = n * ask_tell_us * 1e-6 / r["wall_s"]
    lines = [
        f"{n} trials of {1000 * args.sleep:.0f} ms (ideal: {ideal1:.1f} s / workers); "
        f"ask + tell alone: {ask_tell_us:.1f} µs per trial",
        "",
        "| executor | workers | told | wall (s) | speed-up | efficiency | optimiser share "
        "| driver share |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['executor']} | {r['workers']} | "
            f"{'in order' if r['ordered'] else 'as completed'} | {r['wall_s']:.2f} | "
            f"{r['speedup']:.2f}× | {100 * r['efficiency']:.0f}% | "
            f"{100 * r['ask_tell_share']:.3f}% | {100 * r['driver_share']:.2f}% |"
        )
    table = "\n".join(lines)
    print(table)
    meta = {
        "rlpf": rlpf.__version__,
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "trials": n,
        "sleep_s": args.sleep,
        "ask_tell_us": ask_tell_us,
    }
    with open(args.json, "w") as fh:
        json.dump({"meta": meta, "rows": rows}, fh, indent=1)
    with open(args.markdown, "w") as fh:
        fh.write(table + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
