"""``--hubs auto:N`` against random placements of N hubs on the same candidate buses, as a sweep.

Run: ``python benchmarks/siting_vs_random.py [--feeder ieee123] [--count 8] [--draws 20]
[--controller droop] [--profiles mild,aggressive] [--load-scale 1.0] [--ev-constraints]
[--workers 2] [--output DIR]``.

It writes a sweep grid, ``DIR/siting-vs-random.toml``, whose hub sets are ``auto:N`` and
``--draws`` random placements (:func:`v2gctl.siting.random_placements`, seed 0), runs it as
``v2gctl sweep --grid DIR/siting-vs-random.toml --output DIR`` would (the sweep sites
``auto:N`` once per profile), and prints, per profile, the violation hours, the feeder mean
and the node minimum of the sited day beside the random placements' median and range.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

from v2gctl.resources import resolve_feeder
from v2gctl.siting import random_placements
from v2gctl.sweep.executors import make_executor
from v2gctl.sweep.grid import load_grid, validate_grid
from v2gctl.sweep.runner import run_sweep

GRID_FILE = "siting-vs-random.toml"


def grid_text(args: argparse.Namespace) -> str:
    """The TOML grid: ``auto:N`` and the random placements as hub sets (JSON arrays are TOML)."""
    placements = random_placements(resolve_feeder(args.feeder), args.count, args.draws)
    hubs = [f"auto:{args.count}", *(",".join(p) for p in placements)]
    return "\n".join(
        [
            f"# auto:{args.count} against {args.draws} random placements (seed 0); "
            "written by benchmarks/siting_vs_random.py",
            "[grid]",
            f"profiles = {json.dumps(args.profiles.split(','))}",
            "hubs = [",
            *(f"  {json.dumps(h)}," for h in hubs),
            "]",
            f"controllers = {json.dumps([args.controller])}",
            f"ev_constraints = {json.dumps([args.ev_constraints])}",
            f"load_scale = [{args.load_scale!r}]",
            "[scenario]",
            f"feeder = {json.dumps(args.feeder)}",
            "",
        ]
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
    args = parser.parse_args()
    folder = Path(args.output or tempfile.mkdtemp(prefix="siting-vs-random-"))
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / GRID_FILE
    path.write_text(grid_text(args), encoding="utf-8")
    t0 = time.perf_counter()
    grid = load_grid(path)
    validate_grid(grid)
    tasks = grid.tasks()
    outcome = run_sweep(tasks, folder, make_executor("local", args.workers), grid=grid.as_dict())
    frame = outcome.frame
    if (frame["status"] != "ok").any():
        raise SystemExit(f"failed tasks: {frame.loc[frame['status'] != 'ok', 'error'].tolist()}")
    print(f"sweep: v2gctl sweep --grid {path} --output {folder} ({outcome.total} tasks)")
    for profile in grid.profiles:
        rows = frame[frame["profile"] == profile]
        sited = rows[rows["hub_siting"] != ""].iloc[0]
        rand = rows[rows["hub_siting"] == ""]
        print(
            f"{args.feeder} {profile} x{args.load_scale:g}, {args.controller}, "
            f"EV {'on' if args.ev_constraints else 'off'}: "
            f"auto:{args.count} = {sited['hubs']}"
        )
        for key in ("violation_hours", "mean", "min", "node_min_pu"):
            values = rand[key].astype(float).tolist()
            print(
                f"  {key:16s} auto {sited[key]:<9g} random median {statistics.median(values):<9g} "
                f"range {min(values):g} to {max(values):g}"
            )
        hours = rand["violation_hours"]
        beats = int((hours > sited["violation_hours"]).sum())
        ties = int((hours == sited["violation_hours"]).sum())
        print(f"  violation hours: auto fewer than {beats} of {len(rand)} random, equal to {ties}")
    print(f"({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
