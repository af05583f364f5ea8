"""The tables in docs/day-policy.md: fleet-day SAC against droop and the paper-MDP sac.

Run from the repo root: ``python docs/day_policy_table.py [--policy PATH] [--seeds 0-4]
[--oracle] [--load-noise 0.05]``. Every row is EV constraints on, fleet seeds as given (never
shown in training: demonstrations use seeds from 1000), mean violation hours over the seeds
and the per-seed hours. ``--policy`` evaluates a candidate instead of the shipped ``policy=day``
on the rows of the candidate's hub set.

``--doc`` rewrites docs/day-policy.md's generated parts (the tables at seeds 0-4 with and
without load noise, the held-out seeds 5-9, and the sentence that reads the one-hub table;
about a minute); ``--check`` exits 1 where the file is not what this checkout computes.
"""

from __future__ import annotations

import argparse
import functools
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
    """Violation hours per seed (remembered: docs/readme_results.py reads the same days)."""
    return list(
        _hours(tuple(hubs), profile, name, tuple(sorted(options.items())), tuple(seeds), noise)
    )


@functools.cache
def _hours(hubs, profile, name, options, seeds, noise) -> tuple[int, ...]:
    out = []
    for seed in seeds:
        sim = DaySimulator(Scenario(hubs=hubs, profile=profile, seed=seed, load_noise=noise))
        day = sim.run(sim.make_controller(name, dict(options)), name=name)
        out.append(int(day.summary["violation_hours"]))
    return tuple(out)


def table(
    hubs_filter: str, seeds: range, noise: float, policy=None, oracle=False, echo=False
) -> tuple[list[str], dict]:
    """The table's lines and the hours by (hub count, profile label, row name)."""
    lines: list[str] = []
    hours_by: dict = {}

    def emit(line: str) -> None:
        lines.append(line)
        if echo:
            print(line, flush=True)

    emit(
        f"| hubs | profile | controller | mean viol. h (seeds {seeds[0]}-{seeds[-1]}) | per seed |"
    )
    emit("|---|---|---|---|---|")
    for hubs, profile in ROWS:
        if hubs_filter != "all" and (len(hubs) == 5) != (hubs_filter == "five"):
            continue
        label = Path(profile).stem
        for shown, name, options in controllers(policy, oracle, hubs):
            try:
                hours = hours_over_seeds(hubs, profile, name, options, seeds, noise)
            except Exception as exc:  # e.g. no shipped policy for this hub set: say so, go on
                emit(f"| {','.join(hubs)} | {label} | {shown} | error: {exc} | |")
                continue
            hours_by[len(hubs), label, shown] = hours
            emit(
                f"| {','.join(hubs)} | {label} | {shown} | {np.mean(hours):.1f} | "
                f"{' '.join(map(str, hours))} |"
            )
    return lines, hours_by


def _mean(hours: dict, key) -> str:
    return f"{np.mean(hours[key]):.1f}"


def one_hub_text(hours: dict, held_out: dict) -> list[str]:
    """The paragraph that reads the one-hub rows (seeds 0-4, then the held-out 5-9)."""
    day, unseen = "sac policy=day", Path(UNSEEN).stem

    def h(table: dict, profile: str, name: str) -> str:
        return _mean(table, (1, profile, name))

    per_seed = " ".join(map(str, held_out[1, "mild", day]))
    return [
        f"In the seeds 0-4 table: mild {h(hours, 'mild', day)} h against droop's "
        f"{h(hours, 'mild', 'droop')}, the paper-MDP `sac`'s {h(hours, 'mild', 'sac')} and the "
        "policy it replaces (11.0 when it was replaced: 48,000 SAC steps on fleet days with the "
        f"`day-fleet` observation, no demonstrations); aggressive {h(hours, 'aggressive', day)} "
        f"(droop {h(hours, 'aggressive', 'droop')}; the oracle too leaves 16 h with one hub, "
        "docs/fleet-aware.md); "
        f"the unseen evening-commuters day {h(hours, unseen, day)} (droop "
        f"{h(hours, unseen, 'droop')}). On fleet seeds 5-9, which played no part in any choice: "
        f"mild {h(held_out, 'mild', day)} ({per_seed}) against droop's "
        f"{h(held_out, 'mild', 'droop')}, aggressive {h(held_out, 'aggressive', day)} (droop "
        f"{h(held_out, 'aggressive', 'droop')}), evening-commuters {h(held_out, unseen, day)} "
        f"(droop {h(held_out, unseen, 'droop')}).",
    ]


def five_held_out_text(held_out: dict) -> list[str]:
    day = "sac policy=day"
    aggr, mild = held_out[5, "aggressive", day], held_out[5, "mild", day]
    return [
        "The number of cloning updates was chosen on seeds 0-4; on fleet seeds 5-9, which played "
        f"no part in any choice, the shipped policy gives aggressive {np.mean(aggr):.1f} h "
        f"({' '.join(map(str, aggr))}) and mild {np.mean(mild):.1f} h "
        f"({' '.join(map(str, mild))}).",
    ]


SCRIPT = "day_policy_table.py"
DOC = Path(__file__).with_name("day-policy.md")
PARTS = (
    "seeds 0-4",
    "five hubs, noise 0.05",
    "one hub, noise 0.05",
    "one hub text",
    "five hubs, seeds 5-9",
)


def doc_bodies() -> dict[str, str]:
    """Every generated part of docs/day-policy.md, markers included."""
    from v2gctl import doc_parts

    base, hours = table("all", range(0, 5), 0.0)
    five, _ = table("five", range(0, 5), 0.05)
    one, _ = table("one", range(0, 5), 0.05)
    _, held_out = table("all", range(5, 10), 0.0)
    bodies = {
        PARTS[0]: base,
        PARTS[1]: five,
        PARTS[2]: one,
        PARTS[3]: one_hub_text(hours, held_out),
        PARTS[4]: five_held_out_text(held_out),
    }
    return {part: doc_parts.wrap(SCRIPT, lines, part) for part, lines in bodies.items()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--policy", help="a policy .json to evaluate instead of policy=day")
    parser.add_argument("--seeds", default="0-4", help="fleet seeds, A-B")
    parser.add_argument("--oracle", action="store_true", help="add the oracle (slow)")
    parser.add_argument("--hubs", choices=("five", "one", "all"), default="all")
    parser.add_argument("--load-noise", type=float, default=0.0, help="forecast error (issue 13)")
    parser.add_argument("--doc", action="store_true", help="rewrite docs/day-policy.md's parts")
    parser.add_argument("--check", action="store_true", help="exit 1 if the doc is stale")
    args = parser.parse_args(argv)
    if args.doc or args.check:
        from v2gctl import doc_parts

        doc_parts.check_markers(SCRIPT, DOC, PARTS)
        return doc_parts.rewrite(SCRIPT, DOC, doc_bodies(), check=args.check)
    lo, hi = (int(x) for x in args.seeds.split("-"))
    table(args.hubs, range(lo, hi + 1), args.load_noise, args.policy, args.oracle, echo=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
