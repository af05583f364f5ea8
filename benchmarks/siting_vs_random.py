"""``--hubs auto:N`` against random placements of N hubs on the same candidate buses.

Run: ``python benchmarks/siting_vs_random.py [--feeder ieee123] [--count 8] [--draws 20]
[--controller droop] [--profiles mild,aggressive] [--ev-constraints]``.
For each profile it simulates one day with the sited hubs and one per random placement
(:func:`v2gctl.siting.random_placements`, seed 0) and prints the violation hours, the feeder
mean and the node minimum of the sited day beside the random placements' median and range.
"""

from __future__ import annotations

import argparse
import statistics
import time

from v2gctl.resources import resolve_feeder
from v2gctl.simulation import DaySimulator, Scenario
from v2gctl.siting import random_placements


def day(scenario: Scenario, controller: str) -> dict:
    sim = DaySimulator(scenario)
    summary = sim.run(sim.make_controller(controller), name=controller).summary
    return {"buses": sim.scenario.hubs, **summary}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--feeder", default="ieee123")
    parser.add_argument("--count", type=int, default=8)
    parser.add_argument("--draws", type=int, default=20)
    parser.add_argument("--controller", default="droop")
    parser.add_argument("--profiles", default="mild,aggressive")
    parser.add_argument("--load-scale", type=float, default=1.0)
    parser.add_argument("--ev-constraints", action="store_true")
    args = parser.parse_args()
    placements = random_placements(resolve_feeder(args.feeder), args.count, args.draws)
    t0 = time.perf_counter()
    for profile in args.profiles.split(","):
        base = Scenario(
            feeder=args.feeder,
            profile=profile,
            ev_constraints=args.ev_constraints,
            load_scale=args.load_scale,
        )
        sited = day(
            Scenario(**{**base.as_dict(), "hubs": (f"auto:{args.count}",)}), args.controller
        )
        rand = [day(Scenario(**{**base.as_dict(), "hubs": p}), args.controller) for p in placements]
        print(
            f"{args.feeder} {profile} x{args.load_scale:g}, {args.controller}, "
            f"EV {'on' if args.ev_constraints else 'off'}: "
            f"auto:{args.count} = {','.join(sited['buses'])}"
        )
        for key in ("violation_hours", "mean", "min", "node_min_pu"):
            values = [r[key] for r in rand]
            print(
                f"  {key:16s} auto {sited[key]:<9g} random median {statistics.median(values):<9g} "
                f"range {min(values):g} to {max(values):g}"
            )
        beats = sum(r["violation_hours"] > sited["violation_hours"] for r in rand)
        ties = sum(r["violation_hours"] == sited["violation_hours"] for r in rand)
        print(f"  violation hours: auto fewer than {beats} of {len(rand)} random, equal to {ties}")
    print(f"({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
