"""How the default fleet's EVs per hub was chosen: a grid against the paper's Table I rows.

Run: ``python benchmarks/calibrate_fleet.py`` (about 10 s). For every combination of EVs per
hub, driving power and SOC reserve it simulates the single-hub droop day (hub at 890, EV
constraints on, seed 0) under the mild and aggressive profiles and scores it against
Table I's "Droop (EV-constr.)" rows: mild 0.972 / 0.908 / 11 h, aggressive 0.889 / 0.807 /
17 h. A profile's score is its largest deviation in units of the tolerance (0.005 pu for Mean
and Min, 1 h for violation hours); a score <= 1 for both is a match. The best rows are
printed (ties on the largest deviation broken by the summed one), then the shipped
default's rows for seeds 0-4.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools

from v2gctl.fleet import FleetSupply, load_fleet
from v2gctl.simulation import DaySimulator, Scenario

TARGETS = {"mild": (0.972, 0.908, 11), "aggressive": (0.889, 0.807, 17)}


def rows(cfg, sims) -> dict[str, tuple[float, float, int]]:
    out = {}
    for profile, sim in sims.items():
        sim.supply = FleetSupply(cfg, sim.hubs, sim.scenario.seed)
        s = sim.run(sim.make_controller("droop"), name="droop").summary
        out[profile] = (round(s["mean"], 4), round(s["min"], 4), int(s["violation_hours"]))
    return out


def score(result: dict[str, tuple[float, float, int]]) -> tuple[float, float]:
    """(largest, summed) deviation in tolerance units over both profiles' three figures."""
    devs = []
    for profile, (mean, vmin, hours) in result.items():
        t_mean, t_min, t_hours = TARGETS[profile]
        devs += [abs(mean - t_mean) / 0.005, abs(vmin - t_min) / 0.005, abs(hours - t_hours)]
    return max(devs), sum(devs)


def simulators(seed: int) -> dict[str, DaySimulator]:
    return {
        p: DaySimulator(Scenario(profile=p, hubs=("890",), ev_constraints=False, seed=seed))
        for p in TARGETS
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evs", default="20,40,60,100,120,140,160,180,200,250,300")
    parser.add_argument("--driving-kw", default="0,4,8,12")
    parser.add_argument("--reserve", default="0.2,0.3")
    parser.add_argument("--top", type=int, default=10)
    args = parser.parse_args()
    base = load_fleet("default")
    sims = simulators(0)
    table = []
    for n, d, r in itertools.product(
        (int(x) for x in args.evs.split(",")),
        (float(x) for x in args.driving_kw.split(",")),
        (float(x) for x in args.reserve.split(",")),
    ):
        cfg = dataclasses.replace(base, evs_per_hub=n, driving_kw=d, soc_min=r)
        result = rows(cfg, sims)
        table.append((score(result), n, d, r, result))
    table.sort(key=lambda row: (row[0], row[1]))
    print(
        "worst   sum  evs  driving_kw  reserve  mild (mean, min, h)      aggressive (mean, min, h)"
    )
    for (worst, total), n, d, r, res in table[: args.top]:
        print(
            f"{worst:5.2f} {total:5.2f}  {n:4d}  {d:10.1f}  {r:7.2f}  "
            f"{res['mild']!s:24} {res['aggressive']}"
        )
    print(f"\nshipped default ({base.evs_per_hub} EVs, {base.driving_kw:g} kW, {base.soc_min:g}):")
    for seed in range(5):
        print(f"  seed {seed}: {rows(base, simulators(seed))}")


if __name__ == "__main__":
    main()
