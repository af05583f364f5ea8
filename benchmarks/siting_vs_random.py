"""``--hubs auto:N`` against random placements of N hubs on the same candidate buses, as a sweep.

Run: ``python benchmarks/siting_vs_random.py [--feeder ieee123] [--count 8] [--draws 20]
[--controller droop] [--profiles mild,aggressive] [--load-scale 1.0] [--ev-constraints]
[--workers 2] [--output DIR] [--one-swap]``.

It writes a sweep grid, ``DIR/siting-vs-random.toml``, whose hub sets are ``auto:N`` and
``--draws`` random placements (:func:`v2gctl.siting.random_placements`, seed 0), runs it as
``v2gctl sweep --grid DIR/siting-vs-random.toml --output DIR`` would (the sweep sites
``auto:N`` once per profile), and prints, per profile, the violation hours, the feeder mean
and the node minimum of the sited day beside the random placements' median and range
(:mod:`v2gctl.siting_vs_random`; ``docs/feeders.md`` tabulates the same comparison), and
the verdict against the random median. ``--one-swap`` also runs, on each day that ties with
hours left, every placement one swap away from ``auto:N`` and prints the best.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from v2gctl.siting_vs_random import (
    GRID_FILE,
    SitingSetup,
    compare_with_random,
    describe,
    one_swap_search,
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--feeder", default="ieee123")
    parser.add_argument("--count", type=int, default=8)
    parser.add_argument("--draws", type=int, default=20)
    parser.add_argument("--controller", default="droop")
    parser.add_argument("--profiles", default="mild,aggressive")
    parser.add_argument("--load-scale", type=float, default=1.0)
    parser.add_argument("--ev-constraints", action="store_true")
    parser.add_argument("--workers", type=int, default=None, help="default: the CPU count")
    parser.add_argument("--output", help="the sweep folder (default: a temporary one)")
    parser.add_argument("--one-swap", action="store_true", help="search one swap from a tie")
    args = parser.parse_args()
    setup = SitingSetup(
        args.feeder,
        args.count,
        args.draws,
        args.controller,
        tuple(args.profiles.split(",")),
        args.load_scale,
        args.ev_constraints,
    )
    folder = Path(args.output or tempfile.mkdtemp(prefix="siting-vs-random-"))
    t0 = time.perf_counter()
    days = compare_with_random(setup, folder, args.workers)
    print(f"sweep: v2gctl sweep --grid {folder / GRID_FILE} --output {folder}")
    for day in days:
        print("\n".join(describe(setup, day)))
        if args.one_swap and day.verdict() == "ties" and day.sited["violation_hours"] > 0:
            found = one_swap_search(setup, day, folder / f"one-swap-{day.profile}", args.workers)
            swap = f"swap {found.swap[0]} for {found.swap[1]}" if found.swap else "no swap"
            print(
                f"  one swap: best of {found.tried} placements {found.violation_hours:g} h "
                f"({swap} does better on hours, then Min)"
            )
    print(f"({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
