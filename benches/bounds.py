"""Optima near the bounds: trials to 10^-8 for the lineages, where the box's bounds matter.

A lineage's sample outside the box is drawn again, up to ten draws; only when all of them
leave the box is the last reflected into it, and the child's step is then measured from the
sample drawn (``rust/src/lineage.rs``). Redrawn, an optimum just *inside* a bound is
approached through points in the box (reflected, it gained a mirror twin outside the bound,
which slowed the early generations); reflected, an optimum *on* a bound (or a corner) is a
plain minimum of the mirror image of f beyond it, which a CMA-ES converges to. This
measures both, in [-5, 5]^10, one trial per ask, the library's defaults, 20 seeds: the
median [interquartile range] of the trials until the best f is within 10^-8 of f's
minimum (budget 20000):

- the sphere ‖θ − c‖² with c = 1.3 (inside), 4 (one unit inside the bound) and 5 (on the
  corner); not c = 0, the centre of the box, which is the lineages' first trial;
- a linear function Σ |a_i|·5 − a_i·θ_i, minimal at the corner 5·sign(a) (bbob's f5 has
  this shape).

Run:  python benches/bounds.py [--seeds 20] [--markdown benches/results/bounds.md]
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

import numpy as np

import rlpf

D, BUDGET, GOAL = 10, 20_000, 1e-8
SLOPE = np.array([1.0, -2.0, 3.0, -1.5, 0.5, 2.5, -1.0, 1.5, -3.0, 0.75])


def sphere(c: float) -> Callable[[np.ndarray], np.ndarray]:
    return lambda x: np.sum((x - c) ** 2, axis=-1)


def linear(x: np.ndarray) -> np.ndarray:
    return np.sum(5.0 * np.abs(SLOPE) - SLOPE * x, axis=-1)


PROBLEMS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "sphere, c = 1.3": sphere(1.3),
    "sphere, one unit inside the bound (c = 4)": sphere(4.0),
    "sphere, optimum on the corner (c = 5)": sphere(5.0),
    "linear, optimum on a corner": linear,
}


def trials_to_goal(f: Callable[[np.ndarray], np.ndarray], seed: int) -> int | None:
    opt = rlpf.RLPF([(-5.0, 5.0)] * D, seed=seed, maximize=False)
    for n in range(1, BUDGET + 1):
        x = opt.ask(1)
        opt.tell(x, f(x))
        if opt.best[1] <= GOAL:
            return n
    return None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--markdown", default=None)
    args = parser.parse_args(argv)
    lines = [
        f"Trials to f − min f ≤ 1e-8 in [−5, 5]^{D}, rlpf defaults, one trial per ask, "
        f"median [IQR] over {args.seeds} seeds (budget {BUDGET}).",
        "",
        "| problem | trials | reached |",
        "|---|---|---|",
    ]
    for name, f in PROBLEMS.items():
        runs = [trials_to_goal(f, s) for s in range(args.seeds)]
        hit = np.array([n for n in runs if n is not None], dtype=float)
        cell = "—"
        if len(hit) > len(runs) / 2:
            # Unreached runs count as the longest, so the median is of every run.
            allruns = np.array([BUDGET + 1 if n is None else n for n in runs], dtype=float)
            q1, med, q3 = np.percentile(allruns, [25, 50, 75])
            cell = f"{med:.0f} [{q1:.0f}, {q3:.0f}]"
        lines.append(f"| {name} | {cell} | {len(hit)}/{len(runs)} |")
        print(lines[-1], flush=True)
    if args.markdown:
        with open(args.markdown, "w") as fh:
            fh.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
