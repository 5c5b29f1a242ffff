"""The ``rlpf`` command: ``rlpf reproduce`` (the paper's experiments), ``rlpf demo`` and
``rlpf plot`` (figures of a saved run)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable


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


def _reproduce(args: argparse.Namespace) -> int:
    from rlpf.experiments.reproduce import FULL, QUICK, reproduce

    config = QUICK if args.quick else FULL
    if args.runs is not None:
        config = config.with_runs(args.runs)
    if args.seed is not None:
        from dataclasses import replace

        config = replace(config, seed0=args.seed)
    summary = reproduce(args.out, config, progress=not args.no_progress)
    checked = [row for row in summary.rows if row.holds is not None]
    held = sum(1 for row in checked if row.holds)
    print(f"{held} of {len(checked)} checked claims of the paper hold ({summary.elapsed:.1f} s)")
    for row in checked:
        if not row.holds:
            print(f"  does not hold: {row.experiment}: {row.metric}: {row.measured}")
    for path in summary.files:
        print(f"wrote {path}")
    return 0


def _plot(args: argparse.Namespace) -> int:
    import rlpf
    from rlpf.plot import save_all

    opt = rlpf.RLPF.load(args.checkpoint)
    for path in save_all(opt, args.out, dims=args.dims):
        print(f"wrote {path}")
    return 0


def _at_least(minimum: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = minimum - 1
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}, got {text!r}")
        return value

    return parse


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="rlpf", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    rep = sub.add_parser(
        "reproduce",
        help="run the paper's four experiments; write figures and a report",
        description="Run Figures 1-4 of the paper (RLPF, GRS and PoWER), a sensitivity sweep, "
        "and write figure1.png .. figure4.png, report.md and report.json.",
    )
    rep.add_argument(
        "--out", default="rlpf-reproduce", help="output directory (default: %(default)s)"
    )
    rep.add_argument(
        "--runs",
        type=_at_least(2),
        default=None,
        help="runs of Figure 2 and seeds behind every count (default 50; 20 with --quick)",
    )
    rep.add_argument(
        "--quick", action="store_true", help="20 runs instead of 50 and a thinner sweep (seconds)"
    )
    rep.add_argument("--seed", type=_at_least(0), default=None, help="first seed (default 0)")
    rep.add_argument("--no-progress", action="store_true", help="no progress bar")
    rep.set_defaults(run=_reproduce)
    demo = sub.add_parser("demo", help="optimise the paper's 2D problem and print the best policy")
    demo.add_argument("--trials", type=int, default=2000)
    demo.add_argument("--seed", type=int, default=0)
    demo.set_defaults(run=_demo)
    plot = sub.add_parser(
        "plot",
        help="draw a saved run: rewards, particles and step sizes",
        description="Load a checkpoint written by RLPF.save and write rewards.png, "
        "particles.png and scales.png.",
    )
    plot.add_argument("checkpoint", help="a file written by RLPF.save")
    plot.add_argument("--out", default="rlpf-plots", help="output directory (default: %(default)s)")
    plot.add_argument(
        "--dims",
        type=_at_least(0),
        nargs=2,
        default=[0, 1],
        metavar=("I", "J"),
        help="the two dimensions of the particle plot (default: 0 1)",
    )
    plot.set_defaults(run=_plot)
    args = parser.parse_args(argv)
    return int(args.run(args))


if __name__ == "__main__":
    sys.exit(main())
