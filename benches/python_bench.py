"""Per-trial optimiser overhead of rlpf beside cmaes and pycma, from Python.

    python benches/python_bench.py [--quick] [--json PATH]

Measured, on the sphere f(θ) = θ·θ (minimised; trivial on purpose):

- rlpf, single: one ``ask()`` + f + ``tell(theta, cost)`` with n particles
  already in the set (n = 10^3 and 10^5, pre-filled by one batched tell of
  uniform random θ, then 64 ordinary trials to end the initial phase);
- rlpf, batch: one ``ask(1024)`` + f on the rows + ``tell(thetas, costs)``,
  divided by 1024, with n particles in the set when the batch is asked;
- cmaes (``cmaes.CMA``) and cma (pycma ``CMAEvolutionStrategy``): one
  generation of ``popsize`` asks, f and one tell, divided by popsize.

Every tell adds particles, so the rlpf measurements restore the prepared
state (``RLPF.from_bytes``, outside the timing) whenever the set has grown by
n/20 (by one batch at least: at n = 10^3 a batch of 1024 doubles the set, the
unavoidable case). CMA-ES is restarted (outside the timing) when it reports
convergence. The objective is timed inside each loop, then measured alone on
the same arrays and subtracted: the "net" columns are optimiser overhead
only. Each measurement is repeated and the median of the repeats reported.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from typing import Any

import cma
import cmaes
import numpy as np

import rlpf

BATCH = 1024
LOW, HIGH = -5.0, 5.0
WARM = 64


def sphere(x: np.ndarray) -> float:
    return float(x @ x)


def sphere_rows(xs: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", xs, xs)


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> dict[str, Any]:
    return {
        "cpu": cpu_model(),
        "processor": platform.processor(),
        "machine": platform.machine(),
        "cores": os.cpu_count(),
        "system": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(),
        "numpy": np.__version__,
        "rlpf": rlpf.__version__,
        "cmaes": getattr(cmaes, "__version__", "?"),
        "cma": getattr(cma, "__version__", "?"),
    }


def median_of(repeats: int, once: Callable[[], float]) -> tuple[float, list[float]]:
    """Median (and all values) of `repeats` calls of `once`, with the GC off."""
    values = []
    for _ in range(repeats):
        gc.collect()
        gc.disable()
        try:
            values.append(once())
        finally:
            gc.enable()
    return statistics.median(values), values


def prepared(d: int, n: int, seed: int = 0) -> bytes:
    """The state of an RLPF on [-5, 5]^d holding exactly n particles."""
    opt = rlpf.RLPF([(LOW, HIGH)] * d, seed=seed, maximize=False)
    rng = np.random.default_rng(seed)
    thetas = rng.uniform(LOW, HIGH, size=(n - WARM, d))
    opt.tell(thetas, sphere_rows(thetas))
    for _ in range(WARM):
        theta = opt.ask()
        opt.tell(theta, sphere(theta))
    assert len(opt) == n
    return opt.to_bytes()


def rlpf_single(state: bytes, n: int, trials: int) -> float:
    """ns per ask() + f + tell(), over `trials` trials in chunks of n/20."""
    chunk = max(1, n // 20)
    total, done = 0, 0
    while done < trials:
        k = min(chunk, trials - done)
        opt = rlpf.RLPF.from_bytes(state)
        t0 = time.perf_counter_ns()
        for _ in range(k):
            theta = opt.ask()
            opt.tell(theta, sphere(theta))
        total += time.perf_counter_ns() - t0
        done += k
    return total / trials


def rlpf_batch(state: bytes, n: int, batches: int) -> float:
    """ns per trial of ask(1024) + f + tell(1024), restoring after n/20 growth."""
    per_restore = max(1, (n // 20) // BATCH)
    total, done = 0, 0
    while done < batches:
        k = min(per_restore, batches - done)
        opt = rlpf.RLPF.from_bytes(state)
        t0 = time.perf_counter_ns()
        for _ in range(k):
            thetas = opt.ask(BATCH)
            opt.tell(thetas, sphere_rows(thetas))
        total += time.perf_counter_ns() - t0
        done += k
    return total / (batches * BATCH)


def cmaes_trial(d: int, generations: int) -> tuple[float, int]:
    """ns per trial (generation / popsize) of cmaes.CMA, and the popsize."""
    seed = 1

    def fresh() -> cmaes.CMA:
        nonlocal seed
        seed += 1
        return cmaes.CMA(mean=np.full(d, 1.0), sigma=2.0, seed=seed)

    es = fresh()
    pop = es.population_size
    total = 0
    for _ in range(generations):
        if es.should_stop():
            es = fresh()
        t0 = time.perf_counter_ns()
        solutions = []
        for _ in range(pop):
            x = es.ask()
            solutions.append((x, sphere(x)))
        es.tell(solutions)
        total += time.perf_counter_ns() - t0
    return total / (generations * pop), pop


def pycma_trial(d: int, generations: int) -> tuple[float, int]:
    """ns per trial (generation / popsize) of pycma, and the popsize."""
    seed = 1

    def fresh() -> cma.CMAEvolutionStrategy:
        nonlocal seed
        seed += 1
        return cma.CMAEvolutionStrategy(np.full(d, 1.0), 2.0, {"verbose": -9, "seed": seed})

    es = fresh()
    pop = es.popsize
    total = 0
    for _ in range(generations):
        if es.stop():
            es = fresh()
        t0 = time.perf_counter_ns()
        xs = es.ask()
        es.tell(xs, [sphere(x) for x in xs])
        total += time.perf_counter_ns() - t0
    return total / (generations * pop), pop


def objective_single(d: int, calls: int) -> float:
    """ns per f(θ) on a (d,) array, as in the single-trial loops."""
    xs = list(np.random.default_rng(0).uniform(LOW, HIGH, size=(calls, d)))
    t0 = time.perf_counter_ns()
    for x in xs:
        sphere(x)
    return (time.perf_counter_ns() - t0) / calls


def objective_batch(d: int, batches: int) -> float:
    """ns per row of f on a (1024, d) array, as in the batch loops."""
    xs = np.random.default_rng(0).uniform(LOW, HIGH, size=(BATCH, d))
    t0 = time.perf_counter_ns()
    for _ in range(batches):
        sphere_rows(xs)
    return (time.perf_counter_ns() - t0) / (batches * BATCH)


def run(quick: bool) -> dict[str, Any]:
    repeats = 3 if quick else 7
    dims = [2] if quick else [2, 10]
    sizes = [1_000, 100_000]
    single_trials = 4_000 if quick else 20_000
    batches = 8 if quick else 40
    generations = 100 if quick else 400
    rows: list[dict[str, Any]] = []

    def add(
        method: str,
        d: int,
        n: int | None,
        raw: float,
        obj: float,
        pop: int | None = None,
        values: list[float] | None = None,
    ) -> None:
        rows.append(
            {
                "method": method,
                "d": d,
                "n": n,
                "popsize": pop,
                "ns_per_trial": raw,
                "objective_ns": obj,
                "net_ns_per_trial": raw - obj,
                "repeats_ns": values,
            }
        )

    for d in dims:
        f1, _ = median_of(repeats, lambda d=d: objective_single(d, single_trials))
        fb, _ = median_of(repeats, lambda d=d: objective_batch(d, 200))
        for n in sizes:
            state = prepared(d, n)
            raw, vals = median_of(repeats, lambda s=state, n=n: rlpf_single(s, n, single_trials))
            add("rlpf ask()+tell()", d, n, raw, f1, values=vals)
            raw, vals = median_of(repeats, lambda s=state, n=n: rlpf_batch(s, n, batches))
            add(f"rlpf ask({BATCH})+tell({BATCH})", d, n, raw, fb, values=vals)
        raw, vals = median_of(repeats, lambda d=d: cmaes_trial(d, generations)[0])
        add("cmaes CMA", d, None, raw, f1, cmaes_trial(d, 1)[1], vals)
        raw, vals = median_of(repeats, lambda d=d: pycma_trial(d, generations)[0])
        add("pycma CMAEvolutionStrategy", d, None, raw, f1, pycma_trial(d, 1)[1], vals)

    # Ratios: cmaes (and pycma) net per-trial cost over each rlpf row's, same d.
    for row in rows:
        if row["method"].startswith("rlpf"):
            for other, key in (
                ("cmaes CMA", "cmaes_over_rlpf"),
                ("pycma CMAEvolutionStrategy", "pycma_over_rlpf"),
            ):
                ref = next(r for r in rows if r["method"] == other and r["d"] == row["d"])
                row[key] = ref["net_ns_per_trial"] / row["net_ns_per_trial"]
    return {
        "machine": machine(),
        "settings": {
            "quick": quick,
            "repeats": repeats,
            "batch": BATCH,
            "single_trials": single_trials,
            "batches": batches,
            "generations": generations,
            "objective": "sphere, minimised; timed in the loop and subtracted for net",
        },
        "results": rows,
    }


def fmt_ns(x: float) -> str:
    return f"{x / 1000:.2f} µs" if x >= 1000 else f"{x:.0f} ns"


def table(report: dict[str, Any]) -> str:
    m = report["machine"]
    s = report["settings"]
    lines = [
        f"Machine: {m['cpu']} ({m['machine']}), {m['cores']} cores, {m['system']}; "
        f"Python {m['python']}, numpy {m['numpy']}, rlpf {m['rlpf']}, "
        f"cmaes {m['cmaes']}, cma {m['cma']}",
        f"Medians of {s['repeats']} repeats; net = per-trial time minus the objective's "
        "(measured alone).",
        "",
        "| method | d | particles | popsize | per trial | objective | net per trial "
        "| cmaes / rlpf | pycma / rlpf |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in report["results"]:
        ratio = (
            (f"{r['cmaes_over_rlpf']:.0f}×", f"{r['pycma_over_rlpf']:.0f}×")
            if "cmaes_over_rlpf" in r
            else ("", "")
        )
        lines.append(
            f"| {r['method']} | {r['d']} | {r['n'] if r['n'] is not None else ''} "
            f"| {r['popsize'] if r['popsize'] is not None else ''} "
            f"| {fmt_ns(r['ns_per_trial'])} | {fmt_ns(r['objective_ns'])} "
            f"| {fmt_ns(r['net_ns_per_trial'])} | {ratio[0]} | {ratio[1]} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="fewer repeats and trials, d = 2 only")
    p.add_argument("--json", metavar="PATH", help="also write the results as JSON")
    args = p.parse_args(argv)
    report = run(args.quick)
    print(table(report))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=2)
            f.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
