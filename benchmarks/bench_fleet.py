"""Cost of a day with the EV fleet against the same day without it (target: <= 2x; <= 1.6x
with ``none`` on several hubs).

Run: ``python benchmarks/bench_fleet.py [--hubs 890] [--days 30] [--none-days 150]
[--controller droop]``.
Both days are timed in this one process, interleaved day by day: the same scenario with
``--ev-constraints`` (the default fleet, 160 EVs per hub) and ``--no-ev-constraints``. With a
closed-loop controller the two days may take different numbers of inner iterations (the fleet
limits the request), so the ``none`` controller is also timed: it isolates the fleet's own
per-hour cost (start_hour, limit, commit with the SOC/SOH update).
"""

from __future__ import annotations

import argparse

from _timing import clock, typical

from v2gctl.hubs import parse_hub_buses
from v2gctl.simulation import DaySimulator, Scenario

#: The fleet's cost: at most 2x a plain day, and with ``none`` on several hubs (800 EVs, where
#: the fleet's own work is not hidden behind closed-loop solves) at most 1.6x.
TARGET, TARGET_NONE_MULTI_HUB = 2.0, 1.6


def interleaved(sims: dict[bool, DaySimulator], controller: str, days: int) -> dict:
    """Median day CPU time, the same with the day's columns read, and solves in the V2G
    window per simulator, the days alternating.

    Alternating the two scenarios day by day keeps a shared machine's load changes out of
    the ratio. A day's columns are assembled when first read (most runs read only the
    summary): the second time counts them too.
    """
    ctrls = {ev: sim.make_controller(controller) for ev, sim in sims.items()}
    times: dict[bool, list[float]] = {ev: [] for ev in sims}
    with_columns: dict[bool, list[float]] = {ev: [] for ev in sims}
    iterations = dict.fromkeys(sims, 0)
    for _ in range(days):
        for ev, sim in sims.items():
            t0 = clock()
            result = sim.run(ctrls[ev], name=controller)
            t1 = clock()
            result.columns  # noqa: B018 - assembled now
            times[ev].append(t1 - t0)
            with_columns[ev].append(clock() - t0)
            hours = result.hourly.groupby("hour")["inner_iterations"].first()
            iterations[ev] = int(hours.sum())
    return {ev: (typical(times[ev]), typical(with_columns[ev]), iterations[ev]) for ev in sims}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hubs", default="890")
    parser.add_argument("--profile", default="mild")
    parser.add_argument("--days", type=int, default=30)
    # A `none` day takes milliseconds: more of them keep a loaded machine's noise out of the
    # median (30 moved the five-hub ratio by +-0.05 between runs).
    parser.add_argument("--none-days", type=int, default=150)
    parser.add_argument("--controller", default="droop")
    args = parser.parse_args()
    hubs = parse_hub_buses(args.hubs)
    sims = {
        ev: DaySimulator(Scenario(profile=args.profile, hubs=hubs, ev_constraints=ev))
        for ev in (True, False)
    }
    for controller in dict.fromkeys(("none", args.controller)):
        for sim in sims.values():  # warm up
            sim.run(sim.make_controller(controller))
        timed = interleaved(sims, controller, args.none_days if controller == "none" else args.days)
        (with_fleet, read_fleet, it_fleet), (without, read_plain, it_plain) = (
            timed[True],
            timed[False],
        )
        target = TARGET_NONE_MULTI_HUB if controller == "none" and len(hubs) > 1 else TARGET
        print(
            f"{controller:>8}: with fleet {with_fleet * 1e3:7.2f} ms/day ({it_fleet} solves in "
            f"the window), without {without * 1e3:7.2f} ms/day ({it_plain}); "
            f"ratio {with_fleet / without:.2f}x (target <= {target}x); "
            f"with the columns read {read_fleet / read_plain:.2f}x"
        )


if __name__ == "__main__":
    main()
