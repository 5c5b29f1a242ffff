"""Noisy rewards: what each method's answer is worth when every trial is a noisy draw.

RL returns are noisy: a θ that scored well once may have been lucky. This measures, on
the sphere f(θ) = ‖θ − 1.3‖² in [−5, 5]^5 with additive Gaussian noise of standard
deviation s on every evaluation (s = 0, 0.1 and 1: none, moderate, and far above the
f of every θ within 1 of the optimum), the *true* f of each method's answer after a
budget of 5000 trials, median [interquartile range] over 20 seeds:

- rlpf defaults (the lineages) and rlpf ``search="particles"``: the best draw, ``opt.best``;
- CMA-ES (``cmaes.CMA``, one run, σ0 = 2): its best draw, and the mean of its final
  distribution. (rlpf's running lineage at the end of a budget is often a fresh restart,
  so its mean, ``opt.lineages["mean"]``, is not an answer to compare.)

Run:  python benches/noisy.py [--seeds 20] [--markdown benches/results/noisy.md]
"""

from __future__ import annotations

import argparse
import sys

import cmaes
import numpy as np

import rlpf

D, BUDGET, NOISE = 5, 5000, (0.0, 0.1, 1.0)
BOUNDS = [(-5.0, 5.0)] * D


def true_cost(x: np.ndarray) -> float:
    return float(np.sum((np.asarray(x) - 1.3) ** 2))


def noisy(x: np.ndarray, s: float, rng: np.random.Generator) -> np.ndarray:
    x = np.atleast_2d(x)
    return np.sum((x - 1.3) ** 2, axis=1) + s * rng.standard_normal(len(x))


def run_rlpf(s: float, seed: int, **options: object) -> dict[str, float]:
    rng = np.random.default_rng(10_000 + seed)
    opt = rlpf.RLPF(BOUNDS, seed=seed, maximize=False, **options)
    for _ in range(BUDGET // 10):
        x = opt.ask(10)
        opt.tell(x, noisy(x, s, rng))
    return {"best": true_cost(opt.best[0])}


def run_cmaes(s: float, seed: int) -> dict[str, float]:
    rng = np.random.default_rng(10_000 + seed)
    init = np.random.default_rng(seed)
    es = cmaes.CMA(mean=init.uniform(-4, 4, D), sigma=2.0, bounds=np.array(BOUNDS), seed=seed)
    best, best_x, n = np.inf, None, 0
    while n < BUDGET:
        xs = [es.ask() for _ in range(es.population_size)]
        ys = noisy(np.array(xs), s, rng)
        n += len(xs)
        k = int(np.argmin(ys))
        if ys[k] < best:
            best, best_x = float(ys[k]), xs[k]
        es.tell(list(zip(xs, ys)))
        if es.should_stop():
            break
    return {"best": true_cost(best_x), "mean": true_cost(es.mean)}


METHODS = {
    "rlpf defaults": lambda s, seed: run_rlpf(s, seed),
    "rlpf search='particles'": lambda s, seed: run_rlpf(s, seed, search="particles"),
    "CMA-ES (cmaes, one run)": run_cmaes,
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--markdown", default=None)
    args = parser.parse_args(argv)
    lines = [
        f"True f(θ) of the answer on the {D}-D sphere after {BUDGET} noisy trials, "
        f"median [IQR] over {args.seeds} seeds.",
        "",
        "| method | answer | " + " | ".join(f"s = {s:g}" for s in NOISE) + " |",
        "|---|---|" + "---|" * len(NOISE),
    ]
    for name, run in METHODS.items():
        results = {s: [run(s, seed) for seed in range(args.seeds)] for s in NOISE}
        for answer in ("best", "mean"):
            if answer not in results[NOISE[0]][0]:
                continue
            cells = []
            for s in NOISE:
                v = np.array([r[answer] for r in results[s]])
                q1, med, q3 = np.percentile(v, [25, 50, 75])
                cells.append(f"{med:.2g} [{q1:.2g}, {q3:.2g}]")
            label = "best draw" if answer == "best" else "mean of the distribution"
            lines.append(f"| {name} | {label} | " + " | ".join(cells) + " |")
            print(lines[-1], flush=True)
    table = "\n".join(lines) + "\n"
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(table)
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
