"""The ``rlpf`` command: ``rlpf reproduce`` (the paper's experiments), ``rlpf demo`` and
``rlpf plot`` (figures of a saved run).

A mistake in the command line (a bad number, an output directory that cannot be
written, a file that is not a checkpoint) is reported in one line on stderr with
exit status 2, as argparse does; Ctrl-C stops the run with one line and exit
status 130.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

#: Seeds of the compiled core are unsigned 64-bit integers.
_SEED_LIMIT = 2**64

_DESCRIPTION = (
    "RLPF: global direct policy search by particle filtering "
    "(Kormushev and Caldwell, EWRL 2012). "
    "'rlpf reproduce' runs the paper's four experiments and writes figures and a report; "
    "'rlpf demo' optimises the paper's 2D problem and prints the best policy."
)


class _Parser(argparse.ArgumentParser):
    """argparse, but a mistake is one line: what is wrong, and where the help is."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


class _UsageError(Exception):
    """A mistake found after parsing (the output directory, a seed range)."""


def _demo(args: argparse.Namespace) -> int:
    import rlpf
    from rlpf.problems import PAPER_2D_BOUNDS, paper_2d

    result = rlpf.optimize(
        paper_2d,
        PAPER_2D_BOUNDS,
        args.trials,
        seed=args.seed,
        n_explore=400,
        progress=not args.no_progress,
    )
    theta = ", ".join(f"{x:.4f}" for x in result.best_theta)
    print(f"eq. (2) of the paper, {args.trials} trials, seed {args.seed}")
    print(f"best policy theta = [{theta}], reward = {result.best_reward:.6f}")
    print("(the maximum, 1000, lies on the lines theta1 = -25 and theta1 = +25)")
    return 0


def _writable_directory(out: str) -> Path:
    """``out`` as a directory that exists and takes files, or a :class:`_UsageError`."""
    if not out:
        raise _UsageError("argument --out: must be a directory path, got ''")
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise _UsageError(f"argument --out: {out!r} is a file, not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise _UsageError(f"argument --out: cannot create {out!r}: {e.strerror}") from None
    try:
        # A directory may exist and still refuse files (permissions, a read-only mount).
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as e:
        raise _UsageError(f"argument --out: cannot write into {out!r}: {e.strerror}") from None
    return path


def _reproduce(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from rlpf.experiments.reproduce import FULL, QUICK, reproduce

    config = QUICK if args.quick else FULL
    if args.runs is not None:
        config = config.with_runs(args.runs)
    if args.seed is not None:
        config = replace(config, seed0=args.seed)
    last = config.seed0 + config.runs - 1
    if last >= _SEED_LIMIT:
        raise _UsageError(
            f"argument --seed: the runs use seeds {config.seed0} .. {last}, "
            f"and a seed must be < 2**64; use --seed <= {_SEED_LIMIT - config.runs}"
        )
    out = _writable_directory(args.out)
    summary = reproduce(out, config, progress=not args.no_progress)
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

    try:
        opt = rlpf.RLPF.load(args.checkpoint)
    except (OSError, ValueError) as e:
        raise _UsageError(f"checkpoint {args.checkpoint!r}: {e}") from None
    if max(args.dims) >= opt.dim:
        raise _UsageError(f"argument --dims: must be below d = {opt.dim}, got {args.dims}")
    for path in save_all(opt, _writable_directory(args.out), dims=args.dims):
        print(f"wrote {path}")
    return 0


def _integer(minimum: int, limit: int | None = None) -> Callable[[str], int]:
    """An argparse type: an integer >= ``minimum`` (and < ``limit``, a power of two)."""
    rule = f"an integer >= {minimum}"
    if limit is not None:
        rule += f" and < 2**{limit.bit_length() - 1}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {rule}, got {text!r}") from None
        if value < minimum or (limit is not None and value >= limit):
            raise argparse.ArgumentTypeError(f"must be {rule}, got {text!r}")
        return value

    return parse


def _version() -> str:
    from rlpf import __version__

    return f"rlpf {__version__}"


def parser() -> argparse.ArgumentParser:
    """The command line of ``rlpf``."""
    top = _Parser(prog="rlpf", description=_DESCRIPTION)
    top.add_argument("--version", action="version", version=_version())
    sub = top.add_subparsers(
        dest="command", required=True, metavar="{reproduce,demo,plot}", help="the command to run"
    )
    rep = sub.add_parser(
        "reproduce",
        help="run the paper's four experiments; write figures and a report",
        description="Run Figures 1-4 of the paper (RLPF, GRS and PoWER) and a sensitivity "
        "sweep, and write figure1.png .. figure4.png, report.md and report.json.",
    )
    rep.add_argument(
        "--out",
        default="rlpf-reproduce",
        metavar="DIR",
        help="output directory, created if missing (default: %(default)s)",
    )
    rep.add_argument(
        "--runs",
        type=_integer(2),
        default=None,
        metavar="N",
        help="runs of Figure 2 and seeds behind every count (default 50; 20 with --quick)",
    )
    rep.add_argument(
        "--quick", action="store_true", help="20 runs instead of 50 and a thinner sweep (seconds)"
    )
    rep.add_argument(
        "--seed",
        type=_integer(0, _SEED_LIMIT),
        default=None,
        metavar="S",
        help="first seed; run i uses seed S + i (default 0)",
    )
    rep.add_argument("--no-progress", action="store_true", help="no progress bar")
    rep.set_defaults(run=_reproduce)
    demo = sub.add_parser(
        "demo",
        help="optimise the paper's 2D problem and print the best policy",
        description="Run RLPF on eq. (2) of the paper (the first 400 trials exploratory) "
        "and print the best policy found.",
    )
    demo.add_argument(
        "--trials",
        type=_integer(1),
        default=2000,
        metavar="N",
        help="trials to run (default: %(default)s)",
    )
    demo.add_argument(
        "--seed",
        type=_integer(0, _SEED_LIMIT),
        default=0,
        metavar="S",
        help="seed of the optimiser; the same seed gives the same run (default: %(default)s)",
    )
    demo.add_argument("--no-progress", action="store_true", help="no progress bar")
    demo.set_defaults(run=_demo)
    plot = sub.add_parser(
        "plot",
        help="draw a saved run: rewards, particles, step sizes and explorations",
        description="Load a checkpoint written by RLPF.save and write rewards.png, "
        "particles.png, scales.png and explorations.png.",
    )
    plot.add_argument("checkpoint", help="a file written by RLPF.save")
    plot.add_argument(
        "--out", default="rlpf-plots", metavar="DIR", help="output directory (default: %(default)s)"
    )
    plot.add_argument(
        "--dims",
        type=_integer(0),
        nargs=2,
        default=[0, 1],
        metavar=("I", "J"),
        help="the two dimensions of the particle plot (default: 0 1)",
    )
    plot.set_defaults(run=_plot)
    return top


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``rlpf`` with ``argv`` (default: the command line); return the exit status."""
    cli = parser()
    args = cli.parse_args(argv)
    prog = f"rlpf {args.command}"
    try:
        return int(args.run(args))
    except _UsageError as e:
        print(f"{prog}: error: {e} (see '{prog} --help')", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except OSError as e:
        # Not a mistake in the command line (the disk filled, the directory went away), but
        # still one line: what failed, on which file.
        where = f": {e.filename}" if e.filename else ""
        print(f"{prog}: error: {e.strerror or e}{where}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
