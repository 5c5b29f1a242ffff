"""A long run from Python: SIR with a capacity over 10^7 trials keeps memory flat.

Prints, at 10^5, 10^6 and 10^7 trials, the resident and peak resident memory of the
process (VmRSS, VmHWM) and how far the CDF's total is from the sum of the weights
g(R_i) computed fresh (``|sum(opt.weights) - 1|``). The prefix sums themselves are
compared with a rebuild by the Rust example ``cargo run --release --example long_run``.
Run by hand::

    python benches/long_run.py [trials] [capacity] [dim] [batch]
"""

from __future__ import annotations

import sys
import time

import numpy as np

import rlpf


def status_kb(key: str) -> int:
    """A kB figure of /proc/self/status (Linux), 0 elsewhere."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(key):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def reward(thetas: np.ndarray) -> np.ndarray:
    """Two peaks of height 1000 at θ0 = ±25."""
    x = thetas[:, 0]
    rest = np.sum(thetas[:, 1:] ** 2, axis=1)
    return np.asarray(1000.0 - np.minimum(np.abs(x + 25), np.abs(x - 25)) ** 2 - rest)


def main(argv: list[str]) -> None:
    args = [int(a) for a in argv[1:]]
    trials, capacity, d, batch = (args + [10_000_000, 1024, 2, 1000][len(args) :])[:4]
    opt = rlpf.RLPF([[-50.0, 50.0]] * d, seed=1, variant="sir", capacity=capacity)
    print(f"SIR, capacity {capacity}, d = {d}, batch {batch}, {trials} trials")
    print(
        f"{'trials':>10} {'seconds':>8} {'RSS kB':>9} {'peak kB':>9} {'n':>6} {'|sum w - 1|':>12}"
    )
    start, done, report = time.perf_counter(), 0, 100_000
    while done < trials:
        m = min(batch, trials - done)
        thetas = opt.ask(m)
        opt.tell(thetas, reward(thetas))
        done += m
        if done >= report or done == trials:
            drift = abs(float(np.sum(opt.weights)) - 1.0)
            seconds = time.perf_counter() - start
            print(
                f"{done:>10} {seconds:>8.1f} {status_kb('VmRSS'):>9} {status_kb('VmHWM'):>9} "
                f"{len(opt):>6} {drift:>12.1e}"
            )
            report *= 10
    best = opt.best
    assert best is not None
    print(f"best reward {best[1]:.6f}")


if __name__ == "__main__":
    main(sys.argv)
