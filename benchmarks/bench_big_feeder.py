"""A day on the IEEE 8500-node feeder against its bare floor, and the process's memory.

Run: ``python benchmarks/bench_big_feeder.py [--repeats 5] [--hubs auto:20] [--write]``.
One process, interleaved repeats of:

* the floor: one OpenDSS context (reused, cleared) compiles the feeder with the same hub
  generators, then each hour sets λ, idles the hubs, solves and reads every node voltage, and
  in the V2G hours sets the setpoints v2gctl dispatched, solves and reads again (48 solves at
  most);
* v2gctl: ``DaySimulator`` built from the scenario (compile included) and ``run`` with the
  open-loop droop (one action per hour), no EV limits, the aggressive day at load scale 0.4,
  and with ``--write`` also ``write_day`` into a temporary folder.

Times are this thread's CPU time (``_timing.clock``: OpenDSS solves in the calling thread), so
a loaded machine does not inflate them. Prints each repeat's times, then each target and
whether it is met: the median ratio (<= 1.3x), the peak RSS (<= 400 MB) and the growth of the
RSS from the first repeat's end to the last's (no growth: < 20 MB, as ``bench_env.py`` judges
it; a context per compile grew ~32 MB a day). The hubs are sited once before timing.
"""

from __future__ import annotations

import argparse
import gc
import resource
import statistics
import tempfile
from pathlib import Path

import numpy as np
import opendssdirect
from _floor import compile_bare
from _timing import clock

from v2gctl.hubs import parse_hub_spec
from v2gctl.resources import resolve_feeder
from v2gctl.simulation import DaySimulator, Scenario, site_scenario_hubs

TARGET_RATIO = 1.3
TARGET_PEAK_MB = 400.0
#: RSS growth over the repeats below which memory counts as not growing.
TARGET_GROWTH_MB = 20.0


def verdict(met: bool) -> str:
    return "met" if met else "MISSED"


def rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def floor_day(dss, master: Path, buses, lam, active, p_set, q_set) -> None:
    """Compile plus the day's direct-API solves and reads, nothing else (into one reused
    context: OpenDSS never returns a disposed context's memory)."""
    dss.Text.Command("clear")
    compile_bare(dss, master, buses)
    gens = dss.Generators
    n = len(buses)
    for hour, x in enumerate(lam):
        dss.Solution.LoadMult(float(x))
        for i in range(1, n + 1):
            gens.Idx(i)
            gens.kW(0.0)
            gens.kvar(0.0)
        dss.Solution.Solve()
        np.asarray(dss.Circuit.AllBusMagPu())
        if active[hour] and (p_set[hour].any() or q_set[hour].any()):
            for i in range(n):
                gens.Idx(i + 1)
                gens.kW(float(p_set[hour, i]))
                gens.kvar(float(q_set[hour, i]))
            dss.Solution.Solve()
            np.asarray(dss.Circuit.AllBusMagPu())


def v2gctl_day(scenario: Scenario, write: bool) -> None:
    sim = DaySimulator(scenario)
    result = sim.run(sim.make_controller("droop", {"loop": "open"}), name="droop")
    if write:
        from v2gctl.run_files import write_day

        with tempfile.TemporaryDirectory() as folder:
            write_day(result, Path(folder))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--hubs", default="auto:20")
    parser.add_argument("--profile", default="aggressive")
    parser.add_argument("--load-scale", type=float, default=0.4)
    parser.add_argument("--write", action="store_true", help="also write the day's files")
    args = parser.parse_args()
    scenario = Scenario(
        feeder="ieee8500",
        profile=args.profile,
        hubs=parse_hub_spec(args.hubs),
        ev_constraints=False,
        load_scale=args.load_scale,
    )
    scenario, _ = site_scenario_hubs(scenario)
    sim = DaySimulator(scenario)
    result = sim.run(sim.make_controller("droop", {"loop": "open"}), name="droop")
    n = len(scenario.hubs)
    p_set = result.columns["p_set_kw"].reshape(-1, n)
    q_set = result.columns["q_set_kvar"].reshape(-1, n)
    lam = sim.profile.load_multiplier
    active = np.asarray(sim.profile.v2g_active, dtype=bool)
    solves = 24 + int(sum(active[h] and (p_set[h].any() or q_set[h].any()) for h in range(24)))
    del sim, result
    gc.collect()
    master = resolve_feeder("ieee8500")
    print(f"ieee8500, {n} hubs {','.join(scenario.hubs)}")
    print(f"{args.profile} x{args.load_scale:g}, droop loop=open, no EV; floor: {solves} solves")
    floor_dss = opendssdirect.NewContext()
    floor_dss.Basic.AllowChangeDir(False)
    ratios, rss, own_growth = [], [], []
    for k in range(args.repeats):
        t0 = clock()
        floor_day(floor_dss, master, scenario.hubs, lam, active, p_set, q_set)
        floor = clock() - t0
        gc.collect()
        before = rss_mb()
        t0 = clock()
        v2gctl_day(scenario, args.write)
        day = clock() - t0
        gc.collect()
        rss.append(rss_mb())
        own_growth.append(rss[-1] - before)
        ratios.append(day / floor)
        print(
            f"repeat {k}: floor {floor:.3f} s, v2gctl {day:.3f} s CPU "
            f"({ratios[-1]:.2f}x), RSS {rss[-1]:.0f} MB"
        )
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    ratio = statistics.median(ratios)
    growth = rss[-1] - rss[0]
    print(
        f"median ratio {ratio:.2f}x (range {min(ratios):.2f} to {max(ratios):.2f}; "
        f"target <= {TARGET_RATIO}x: {verdict(ratio <= TARGET_RATIO)})"
    )
    print(
        f"peak RSS {peak:.0f} MB "
        f"(target <= {TARGET_PEAK_MB:.0f} MB: {verdict(peak <= TARGET_PEAK_MB)})"
    )
    print(
        f"RSS growth over {args.repeats} repeats {growth:+.0f} MB, of which during v2gctl's days "
        f"{sum(own_growth[1:]):+.0f} MB (target: no growth, < {TARGET_GROWTH_MB:.0f} MB: "
        f"{verdict(growth < TARGET_GROWTH_MB)})"
    )


if __name__ == "__main__":
    main()
