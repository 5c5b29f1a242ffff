"""The ``rlpf`` command."""

from __future__ import annotations

import argparse
import sys


def _demo(args: argparse.Namespace) -> int:
    import rlpf
    from rlpf.problems import PAPER_2D_BOUNDS, paper_2d

    result = rlpf.optimize(
        paper_2d, PAPER_2D_BOUNDS, args.trials, seed=args.seed, n_explore=400, progress=True
    )
    theta = ", ".join(f"{x:.4f}" for x in result.best_theta)
    print(f"eq. (2) of the paper, {args.trials} trials, seed {args.seed}")
    print(f"best policy theta = [{theta}], reward = {result.best_reward:.6f}")
    print("(the maximum, 1000, lies on the lines theta1 = -25 and theta1 = +25)")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="rlpf", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="optimise the paper's 2D problem and print the best policy")
    demo.add_argument("--trials", type=int, default=2000)
    demo.add_argument("--seed", type=int, default=0)
    demo.set_defaults(run=_demo)
    args = parser.parse_args(argv)
    return int(args.run(args))


if __name__ == "__main__":
    sys.exit(main())
