"""The tables in docs/day-policy.md: fleet-day SAC against droop and the paper-MDP sac.

Run from the repo root: ``python docs/day_policy_table.py [--policy PATH] [--seeds 0-4]
[--oracle] [--load-noise 0.05]``. Every row is EV constraints on, fleet seeds as given (never
shown in training: demonstrations use seeds from 1000), mean violation hours over the seeds
and the per-seed hours. ``--policy`` evaluates a candidate instead of the shipped ``policy=day``
on the rows of the candidate's hub set.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from v2gctl.rl.policy_files import read_metadata
from v2gctl.simulation import DaySimulator, Scenario

FIVE = ("890", "844", "832", "830", "860")
#: The day shape no shipped profile has (evening peak, commuters away at midday).
UNSEEN = str(Path(__file__).resolve().parents[1] / "tests" / "data" / "evening-commuters.csv")
ROWS = [
    (FIVE, "mild"),
    (FIVE, "aggressive"),
    (FIVE, UNSEEN),
    (("890",), "mild"),
    (("890",), "aggressive"),
    (("890",), UNSEEN),
]


def controllers(
    policy: str | None, oracle: bool, hubs: tuple[str, ...]
) -> list[tuple[str, str, dict[str, str]]]:
    """The rows' controllers; a candidate ``policy`` replaces ``policy=day`` on the rows of its
    own hub set only (the other hub set keeps its shipped day policy)."""
    runs = [("droop", "droop", {}), ("sac", "sac", {})]
    fits = policy is not None and tuple(read_metadata(policy)["hubs"]) == tuple(hubs)
    runs.append(("sac policy=day", "sac", {"policy": policy if fits else "day"}))
    if oracle:
        runs.append(("oracle", "oracle", {}))
    return runs


def hours_over_seeds(hubs, profile, name, options, seeds, noise=0.0) -> list[int]:
    out = []
    for seed in seeds:
        sim = DaySimulator(Scenario(hubs=hubs, profile=profile, seed=seed, load_noise=noise))
        out.append(
            int(sim.run(sim.make_controller(name, options), name=name).summary["violation_hours"])
        )
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--policy", help="a policy .json to evaluate instead of policy=day")
    parser.add_argument("--seeds", default="0-4", help="fleet seeds, A-B")
    parser.add_argument("--oracle", action="store_true", help="add the oracle (slow)")
    parser.add_argument("--hubs", choices=("five", "one", "all"), default="all")
    parser.add_argument("--load-noise", type=float, default=0.0, help="forecast error (issue 13)")
    args = parser.parse_args(argv)
    lo, hi = (int(x) for x in args.seeds.split("-"))
    seeds = range(lo, hi + 1)
    print(f"| hubs | profile | controller | mean viol. h (seeds {args.seeds}) | per seed |")
    print("|---|---|---|---|---|")
    for hubs, profile in ROWS:
        if args.hubs != "all" and (len(hubs) == 5) != (args.hubs == "five"):
            continue
        label = Path(profile).stem
        for shown, name, options in controllers(args.policy, args.oracle, hubs):
            try:
                hours = hours_over_seeds(hubs, profile, name, options, seeds, args.load_noise)
            except Exception as exc:  # e.g. no shipped policy for this hub set: say so, go on
                print(f"| {','.join(hubs)} | {label} | {shown} | error: {exc} | |", flush=True)
                continue
            print(
                f"| {','.join(hubs)} | {label} | {shown} | {np.mean(hours):.1f} | "
                f"{' '.join(map(str, hours))} |",
                flush=True,
            )


if __name__ == "__main__":
    main(sys.argv[1:])
