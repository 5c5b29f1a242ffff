"""The spread of the bbob figures over seeds: the all-function ECDF fraction at the budget
per seed, method and dimension, and rlpf's ratio to CMA-ES IPOP, from the raw files that
``benches/bbob.py --seed S --out DIR`` writes.

    python benches/bbob.py --methods rlpf,cmaes-ipop --dims 2,3,5,10 --instances 1-15 \\
        --seed 1000 --no-figures --out benches/results/bbob/seeds/1000
    python benches/bbob_seeds.py benches/results/bbob/instances-1-15 \\
        benches/results/bbob/seeds/1000 benches/results/bbob/seeds/2000

A run's fraction is the share of the 51 targets it hit within the budget; a method's is the
mean over its runs (24 functions × the instances), as in ``benches/bbob.py``'s reports.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

METHODS = {"rlpf": "rlpf defaults", "cmaes-ipop": "CMA-ES IPOP (cmaes)"}


def fractions(folder: Path, method: str, instances: set[int]) -> dict[int, float]:
    """Dimension -> the method's mean fraction of targets hit, over the given instances."""
    runs = json.loads((folder / "raw" / f"{method}_1000.json").read_text())["runs"]
    by_dim: dict[int, list[float]] = {}
    for r in runs:
        if r["instance"] in instances:
            hits = sum(h is not None for h in r["first_hits"]) / len(r["first_hits"])
            by_dim.setdefault(r["dim"], []).append(hits)
    return {d: float(np.mean(v)) for d, v in by_dim.items()}


def seed_of(folder: Path) -> int:
    """The --seed of a run: bbob.py seeds each problem with seed·10⁶ + f·10⁴ + d·100 + i."""
    r = json.loads((folder / "raw" / "rlpf_1000.json").read_text())["runs"][0]
    return (r["seed"] - (r["function"] * 10000 + r["dim"] * 100 + r["instance"])) // 10**6


def main(folders: list[str]) -> int:
    instances = set(range(1, 16))
    table = {Path(f): {m: fractions(Path(f), m, instances) for m in METHODS} for f in folders}
    common = (set(t["rlpf"]) & set(t["cmaes-ipop"]) for t in table.values())
    dims = sorted(set.intersection(*common))
    print("| seed | method | " + " | ".join(f"d = {d}" for d in dims) + " |")
    print("|---|---|" + "---:|" * len(dims))
    ratios: dict[int, list[float]] = {d: [] for d in dims}
    for folder, t in table.items():
        for m, name in METHODS.items():
            cells = " | ".join(f"{t[m][d]:.3f}" for d in dims)
            print(f"| {seed_of(folder)} | {name} | {cells} |")
        for d in dims:
            ratios[d].append(t["rlpf"][d] / t["cmaes-ipop"][d])
        cells = " | ".join(f"{t['rlpf'][d] / t['cmaes-ipop'][d]:.2f}" for d in dims)
        print(f"| {seed_of(folder)} | ratio rlpf / CMA-ES | {cells} |")
    cells = " | ".join(f"{min(ratios[d]):.2f}–{max(ratios[d]):.2f}" for d in dims)
    print(f"| all | ratio, range over seeds | {cells} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
