"""Wall time of a five-hub oracle day (planning included) against a ``none`` day, same run.

Run: ``python benchmarks/bench_oracle.py [--hubs 890,844,832,830,860] [--profile aggressive]``.
Prints both wall times and the ratio for each EV setting. Target: an oracle day under a
minute on the 2-core reference machine (its plan is built once per seed, in ``reset``).
"""

from __future__ import annotations

import argparse
import time

from v2gctl.hubs import parse_hub_buses
from v2gctl.simulation import DaySimulator, Scenario


def timed_day(sim: DaySimulator, name: str) -> tuple[float, dict]:
    start = time.perf_counter()
    result = sim.run(sim.make_controller(name), name=name)
    return time.perf_counter() - start, result.summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hubs", default="890,844,832,830,860")
    parser.add_argument("--profile", default="aggressive")
    args = parser.parse_args()
    buses = parse_hub_buses(args.hubs)
    for ev in (False, True):
        sim = DaySimulator(Scenario(profile=args.profile, hubs=buses, ev_constraints=ev))
        t_none, _ = timed_day(sim, "none")
        t_oracle, s = timed_day(sim, "oracle")
        print(
            f"{len(buses)} hubs, {args.profile}, EV constraints {'on' if ev else 'off'}: "
            f"none {t_none:.3f} s, oracle {t_oracle:.2f} s ({t_oracle / t_none:.0f}x); "
            f"oracle day {s['mean']:.4f}/{s['min']:.4f}/{s['max']:.4f}/{s['violation_hours']} h; "
            f"target < 60 s: {'met' if t_oracle < 60 else 'MISSED'}"
        )


if __name__ == "__main__":
    main()
