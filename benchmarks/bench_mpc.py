"""Wall time of an ``mpc`` day against an ``oracle`` day and a ``none`` day, same scenario.

Run: ``python benchmarks/bench_mpc.py [--hubs 890,844,832,830,860] [--profile aggressive]
[--load-noise 0.05] [--repeats 2]``. The three controllers are timed in this one process,
interleaved (``none``, ``oracle``, ``mpc`` per repeat; each day with a freshly built controller,
so the oracle's planning is counted every time), by this thread's CPU time (:mod:`_timing`),
and the ratios printed per repeat. Target: ``mpc`` within 3x an oracle day.
"""

from __future__ import annotations

import argparse

from _timing import clock

from v2gctl.hubs import parse_hub_buses
from v2gctl.simulation import DaySimulator, Scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hubs", default="890,844,832,830,860")
    parser.add_argument("--profile", default="aggressive")
    parser.add_argument("--load-noise", type=float, default=0.05)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    scenario = Scenario(
        profile=args.profile,
        hubs=parse_hub_buses(args.hubs),
        load_noise=args.load_noise,
        seed=args.seed,
    )
    sim = DaySimulator(scenario)
    for repeat in range(1, args.repeats + 1):
        t = {}
        hours = {}
        for name in ("none", "oracle", "mpc"):
            start = clock()
            summary = sim.run(sim.make_controller(name), name=name).summary
            t[name], hours[name] = clock() - start, summary["violation_hours"]
        ratio = t["mpc"] / t["oracle"]
        print(
            f"repeat {repeat}: {len(scenario.hubs)} hubs, {args.profile}, load noise "
            f"{args.load_noise:g}: none {t['none']:.3f} s, oracle {t['oracle']:.2f} s, "
            f"mpc {t['mpc']:.2f} s; mpc/oracle {ratio:.2f}x, mpc/none "
            f"{t['mpc'] / t['none']:.0f}x; violation h none/oracle/mpc "
            f"{hours['none']}/{hours['oracle']}/{hours['mpc']}; target mpc <= 3x oracle: "
            f"{'met' if ratio <= 3 else 'MISSED'}",
            flush=True,
        )


if __name__ == "__main__":
    main()
