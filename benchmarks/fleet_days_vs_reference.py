"""Fleet-aware days of this tree against a reference sweep's, day by day (planner changes).

Run: ``python benchmarks/fleet_days_vs_reference.py --reference REF/results.csv
[--folder DIR] [--controllers oracle,mpc] [--hubs 890,844,832,830,860]
[--profile aggressive] [--seeds 0-19] [--noise 0,0.05,0.1] [--report-only]``.

It runs the days ``docs/fleet_aware_table.py`` runs for those controllers (default options,
EV constraints on, the same tasks) as one serial sweep into ``--folder`` (resumable; use a
fresh folder per tree), then prints every day whose violation hours, Min (4 decimals) or
energy differ from the reference's ``results.csv`` (e.g. the table's sweep folder on the
base commit), each marked worse or better in the table's order (hours, then Min), and per
controller and noise level the mean hours, Min and kWh of both.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from v2gctl.simulation import Scenario
from v2gctl.sweep.executors import make_executor
from v2gctl.sweep.grid import parse_seeds
from v2gctl.sweep.results import load_sweep
from v2gctl.sweep.runner import run_sweep
from v2gctl.sweep.tasks import SweepTask

KEYS = ["controller", "load_noise", "seed"]


def plain_days(frame: pd.DataFrame, hubs: str, profile: str) -> pd.DataFrame:
    """The finished days of ``hubs`` and ``profile`` run with default options."""
    plain = frame["options"].fillna("") == ""
    return frame[plain & (frame["hubs"] == hubs) & (frame["profile"] == profile)]


def table_order(hours: float, low: float) -> tuple[float, float]:
    """Smaller is better: violation hours, then the Min negated (4 decimals, as published)."""
    return hours, -round(low, 4)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference", required=True, help="The reference sweep's results.csv.")
    parser.add_argument("--folder", default="v2gctl-runs/fleet-days")
    parser.add_argument("--controllers", default="oracle,mpc")
    parser.add_argument("--hubs", default="890,844,832,830,860")
    parser.add_argument("--profile", default="aggressive")
    parser.add_argument("--seeds", default="0-19")
    parser.add_argument("--noise", default="0,0.05,0.1")
    parser.add_argument("--report-only", action="store_true")
    args = parser.parse_args()
    seeds = list(parse_seeds("--seeds", args.seeds))
    noises = [float(x) for x in args.noise.split(",")]
    controllers = args.controllers.split(",")
    hubs = tuple(args.hubs.split(","))
    folder = Path(args.folder)
    if not args.report_only:
        folder.mkdir(parents=True, exist_ok=True)
        todo = [
            SweepTask(Scenario(hubs=hubs, profile=args.profile, seed=s, load_noise=n), c, ())
            for s in seeds
            for n in noises
            for c in controllers
        ]
        run_sweep(todo, folder, make_executor("local", 1))
    new = load_sweep(folder)
    new = plain_days(new[new["status"] == "ok"], args.hubs, args.profile)
    ref = plain_days(pd.read_csv(args.reference), args.hubs, args.profile)
    days = new.merge(ref, on=KEYS, suffixes=("", "_ref"))
    days = days[
        days["controller"].isin(controllers)
        & days["seed"].isin(seeds)
        & days["load_noise"].isin(noises)
    ].sort_values(KEYS)
    worse = better = 0
    for _, d in days.iterrows():
        now = table_order(d["violation_hours"], d["min"])
        was = table_order(d["violation_hours_ref"], d["min_ref"])
        kwh, kwh_ref = d["energy_discharged_kwh"], d["energy_discharged_kwh_ref"]
        worse, better = worse + (now > was), better + (now < was)
        if now != was or abs(kwh - kwh_ref) > 1e-3:
            verdict = "worse" if now > was else "better" if now < was else ""
            print(
                f"{d['controller']:6} noise {d['load_noise']:<4} seed {int(d['seed']):2}: "
                f"{int(d['violation_hours_ref'])} -> {int(d['violation_hours'])} h, "
                f"Min {d['min_ref']:.4f} -> {d['min']:.4f}, {kwh_ref:.1f} -> {kwh:.1f} kWh "
                f"{verdict}"
            )
    print(f"{len(days)} days: {worse} worse, {better} better (hours, then Min to 4 decimals)")
    for (controller, noise), cell in days.groupby(["controller", "load_noise"]):
        means = {
            c: cell[c].mean() for c in cell.columns if c.startswith(("violation", "min", "en"))
        }
        print(
            f"{controller:6} noise {noise}: {len(cell)} days, hours "
            f"{means['violation_hours_ref']:.2f} -> {means['violation_hours']:.2f}, Min "
            f"{means['min_ref']:.4f} -> {means['min']:.4f}, kWh "
            f"{means['energy_discharged_kwh_ref']:.0f} -> {means['energy_discharged_kwh']:.0f}"
        )


if __name__ == "__main__":
    main()
