"""A design study on Dask: leg masses x random targets through ``hoprs.sweep`` on a LocalCluster of this
machine's cores (started and closed by the call), timed, with the median energy per leg mass. Needs the dask
extra. Run: ``python benches/sweep.py [--targets 500] [--out sweep.parquet]``."""

from __future__ import annotations

import argparse
import time

import numpy as np

import hoprs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=500)
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    n = args.targets
    targets = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(0, 0.45, n), rng.uniform(-0.5, 0.5, n)])
    robots = [hoprs.Robot(leg_mass=m) for m in (8.0, 10.0, 12.0)]
    started = time.perf_counter()
    table = hoprs.sweep(None, targets, robots=robots, chunk=250, out=args.out)
    elapsed = time.perf_counter() - started
    print(
        f"{len(robots)} leg masses x {n} targets = {len(table)} rows in {elapsed:.1f} s "
        f"(LocalCluster started and closed by the call), {int(table['ok'].sum())} ok"
    )
    print(table.groupby("leg_mass")["energy"].median().rename("median energy").to_string())


if __name__ == "__main__":  # a LocalCluster's workers import this file again
    main()
