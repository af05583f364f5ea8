"""Cost of one simulated hour against a bare OpenDSS solve-and-read on the same feeder.

Run: ``python benchmarks/bench_hour.py [--hubs 890] [--days 200]``. Both are timed in this one
process, interleaved day by day, and the ratio is printed (target: <= 1.3x). The bare reference
sets the load multiplier and the hub setpoints through the direct API, solves, checks convergence
and reads every node voltage; the simulated hour is ``DaySimulator.run`` with the ``none``
controller (profile, controller call, supply, records and the day's metrics included) divided
by 24. A day's result columns are assembled when first read (most runs read only the summary);
the ratio with them read is printed too.
"""

from __future__ import annotations

import argparse

import numpy as np
import opendssdirect
from _floor import compile_bare
from _timing import clock, typical

from v2gctl.hubs import parse_hub_buses
from v2gctl.profiles import load_profile
from v2gctl.resources import resolve_feeder
from v2gctl.simulation import DaySimulator, Scenario

TARGET = 1.3


def bare_day(dss, profile, n_hubs: int) -> None:
    gens = dss.Generators
    for lam in profile.load_multiplier:
        dss.Solution.LoadMult(float(lam))
        for i in range(1, n_hubs + 1):
            gens.Idx(i)
            gens.kW(0.0)
            gens.kvar(0.0)
        dss.Solution.Solve()
        assert dss.Solution.Converged()
        np.asarray(dss.Circuit.AllBusMagPu())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hubs", default="890")
    parser.add_argument("--days", type=int, default=200)
    parser.add_argument("--profile", default="mild")
    args = parser.parse_args()
    buses = parse_hub_buses(args.hubs)
    profile = load_profile(args.profile)

    dss = opendssdirect.NewContext()
    dss.Basic.AllowChangeDir(False)
    compile_bare(dss, resolve_feeder("ieee34"), buses)

    sim = DaySimulator(Scenario(profile=args.profile, hubs=buses, ev_constraints=False))
    controller = sim.make_controller("none")
    bare_t, sim_t, read_t = [], [], []
    for _ in range(args.days):
        t0 = clock()
        bare_day(dss, profile, len(buses))
        t1 = clock()
        result = sim.run(controller, name="none")
        t2 = clock()
        result.columns  # noqa: B018 - assembled on first read
        bare_t.append(t1 - t0)
        sim_t.append(t2 - t1)
        read_t.append(clock() - t1)
    bare, simulated = typical(bare_t) / 24 * 1e3, typical(sim_t) / 24 * 1e3
    read = typical(read_t) / 24 * 1e3
    print(f"hubs {','.join(buses)}, {args.days} days, per hour (median CPU time: see _timing)")
    print(f"bare OpenDSS solve-and-read: {bare:.4f} ms")
    print(f"v2gctl simulated hour:       {simulated:.4f} ms ({read:.4f} with the columns read)")
    print(
        f"ratio: {simulated / bare:.2f}x (target <= {TARGET}x); "
        f"with the columns read {read / bare:.2f}x"
    )


if __name__ == "__main__":
    main()
