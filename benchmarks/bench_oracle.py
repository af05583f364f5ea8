"""CPU time of a five-hub oracle day (planning included) against a ``none`` day, same process.

Run: ``python benchmarks/bench_oracle.py [--hubs 890,844,832,830,860] [--profile aggressive]
[--repeats 3]``. Per EV setting: the median of ``--repeats`` interleaved ``none`` and oracle
days (each oracle day with a freshly built controller, so its planning counts every time),
by this thread's CPU time (:mod:`_timing`), and their ratio. Targets (issue #18): an oracle
day <= 20x a ``none`` day without EV constraints, <= 60x with them.
"""

from __future__ import annotations

import argparse

from _timing import clock, typical

from v2gctl.hubs import parse_hub_buses
from v2gctl.simulation import DaySimulator, Scenario

#: Oracle day / none day, per EV setting (issue #18).
TARGETS = {False: 20.0, True: 60.0}


def timed_day(sim: DaySimulator, name: str) -> tuple[float, dict]:
    start = clock()
    result = sim.run(sim.make_controller(name), name=name)
    return clock() - start, result.summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hubs", default="890,844,832,830,860")
    parser.add_argument("--profile", default="aggressive")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    buses = parse_hub_buses(args.hubs)
    for ev in (False, True):
        sim = DaySimulator(Scenario(profile=args.profile, hubs=buses, ev_constraints=ev))
        t_none, t_oracle = [], []
        for _ in range(args.repeats):
            t_none.append(timed_day(sim, "none")[0])
            t, s = timed_day(sim, "oracle")
            t_oracle.append(t)
        none, oracle = typical(t_none), typical(t_oracle)
        ratio, target = oracle / none, TARGETS[ev]
        print(
            f"{len(buses)} hubs, {args.profile}, EV constraints {'on' if ev else 'off'}: "
            f"none {none:.3f} s, oracle {oracle:.2f} s CPU ({ratio:.0f}x); "
            f"oracle day {s['mean']:.4f}/{s['min']:.4f}/{s['max']:.4f}/{s['violation_hours']} h; "
            f"target <= {target:.0f}x: {'met' if ratio <= target else 'MISSED'}",
            flush=True,
        )


if __name__ == "__main__":
    main()
