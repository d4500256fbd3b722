"""The ``hoprs`` command line.

argparse (standard library) rather than a CLI framework: the commands are few, and the package then needs
nothing beyond numpy to run.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .config import Problem, Swarm
from .planning import optimize

__all__ = ["main"]


def _paper(args: argparse.Namespace) -> int:
    problem, swarm = Problem(), Swarm()
    print("hoprs paper: Sec. 5 of the paper (I = 16.66, m = 10, d = 0.5; T = 5 s, N = 5; 15 particles x 500)")
    result = optimize(problem, swarm, seed=args.seed)
    print(result.summary())
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hoprs", description=__doc__.splitlines()[0] if __doc__ else None)
    commands = parser.add_subparsers(dest="command", required=True)
    paper = commands.add_parser("paper", help="run the paper's Sec. 5 experiment and print a summary")
    paper.add_argument("--seed", type=int, default=0, help="seed of the swarm (default 0)")
    paper.set_defaults(run=_paper)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line; returns the exit code (0 success, 2 bad usage, 1 failure)."""
    args = _parser().parse_args(argv)
    try:
        return int(args.run(args))
    except (ValueError, TypeError) as e:
        print(f"hoprs: error: {e}", file=sys.stderr)
        return 2
    except RuntimeError as e:
        print(f"hoprs: failed: {e}", file=sys.stderr)
        return 1
