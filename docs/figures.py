"""Draws every figure of the site and the README into ``docs/figures/``, from the very runs the pages show: each
command below is one of their ``console`` blocks (with ``--out``), run in a temporary folder, and its PNGs are
copied under the names the pages use.

The histogram of replan times is a measurement that belongs with its table on the benchmarks page, so it is
redrawn only with ``--timing``, by the benchmark that measures it (``benches/replan.py``, nine flights on one
core); paste the table it prints into ``docs/benchmarks.md`` with it.

Run from the repository's root with the ``plot`` and ``mujoco`` extras installed: ``python docs/figures.py
[--timing]`` (about 25 s on 2 cores, 45 s with ``--timing``). Review the images before committing them."""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FIGURES = ROOT / "docs" / "figures"
HOPRS = [sys.executable, "-m", "hoprs"]

#: Each run: the command's arguments (after ``hoprs``), and which of the PNGs it writes go where.
RUNS = [
    (
        ["paper", "--out", "out/paper", "--no-progress"],
        {
            "out/paper/fig2_configuration.png": "paper_configuration.png",
            "out/paper/fig3_controls.png": "paper_controls.png",
            "out/paper/robot.png": "paper_snapshots.png",
        },
    ),
    (
        ["run", "examples/limited.toml", "--out", "out/limited", "--plot", "--no-progress"],
        {
            "out/limited/fig2_configuration.png": "limited_configuration.png",
            "out/limited/fig3_controls.png": "limited_controls.png",
        },
    ),
    (
        ["run", "examples/quadruped.toml", "--out", "out/quadruped", "--plot", "--no-progress"],
        {"out/quadruped/robot.png": "tree_snapshots.png"},
    ),
    (["compare", "--out", "out/compare"], {"out/compare/compare_controls.png": "compare_controls.png"}),
    (
        [
            "fly",
            "examples/heavy_thigh.xml",
            "--body-rate",
            "0.02",
            "--mass-error",
            "0.1",
            "--servo-lag",
            "0.01",
            "--noise",
            "1e-4",
            "--out",
            "out/fly",
        ],
        {"out/fly/flight.png": "replan_flight.png"},
    ),
    (
        ["hop", "examples/hopper.xml", "--speed", "0.5", "--out", "out/hop"],
        {"out/hop/hops.png": "hopper_hops.png"},
    ),
]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timing", action="store_true", help="also rerun benches/replan.py for replan_times.png")
    args = parser.parse_args()
    FIGURES.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as folder:
        (Path(folder) / "examples").symlink_to(ROOT / "examples", target_is_directory=True)
        for arguments, pngs in RUNS:
            print("hoprs " + " ".join(arguments), flush=True)
            subprocess.run([*HOPRS, *arguments], cwd=folder, check=True, stdout=subprocess.DEVNULL)
            for made, name in pngs.items():
                shutil.copyfile(Path(folder) / made, FIGURES / name)
                print(f"  wrote docs/figures/{name}")
    if args.timing:  # it draws replan_flight.png too, from the same flight as hoprs fly above
        subprocess.run([sys.executable, str(ROOT / "benches" / "replan.py"), "--out", str(FIGURES)], check=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
