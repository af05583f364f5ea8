"""The results part of docs/oracle.md: every controller on the shipped scenarios, the summary of
unavoidable hours and the energy the optimum needs, and the sentences that quote them.

Run from the repo root: ``python docs/oracle_table.py`` rewrites the part of docs/oracle.md
between its two ``oracle_table.py`` markers (``--output PATH`` for another file, ``--print``
to print it instead). Every figure there comes from the days run here.
"""

from __future__ import annotations

import sys
from pathlib import Path

from v2gctl import doc_parts
from v2gctl.simulation import DaySimulator, Scenario

HUB_SETS = {"890": ("890",), "890,844,832,830,860": ("890", "844", "832", "830", "860")}
NAMES = {"890": "one hub", "890,844,832,830,860": "five hubs"}
SHORT = {"890": "890", "890,844,832,830,860": "five"}
RUNS = [("none", {}), ("droop", {}), ("droop-coord", {}), ("sac", {})]
RUNS += [("oracle", {"objective": "hours"}), ("oracle", {})]
#: The oracle is judged against these rows.
RIVALS = ("droop", "droop-coord", "sac")
SCRIPT = "oracle_table.py"
BEGIN, END = doc_parts.markers(SCRIPT)
DOC = Path(__file__).with_name("oracle.md")


def label(name: str, options: dict) -> str:
    return (
        name
        + (f" ({options['objective']})" if "objective" in options else "")
        + (" (no charging)" if options.get("charge") == "no" else "")
    )


def run_days() -> dict[tuple[str, str, bool], dict[str, dict]]:
    """Summaries by (hubs, profile, EV) and row label, printed as they come."""
    days: dict[tuple[str, str, bool], dict[str, dict]] = {}
    for key, hubs in HUB_SETS.items():
        for profile in ("mild", "aggressive"):
            for ev in (False, True):
                sim = DaySimulator(Scenario(hubs=hubs, profile=profile, ev_constraints=ev))
                runs = RUNS + ([("oracle", {"charge": "no"})] if ev else [])
                for name, options in runs:
                    s = sim.run(sim.make_controller(name, options), name=name).summary
                    days.setdefault((key, profile, ev), {})[label(name, options)] = s
                    print(f"{key} {profile} EV {ev} {label(name, options)}: done", file=sys.stderr)
    return days


def kwh(s: dict) -> float:
    return float(s.get("energy_discharged_kwh", 0))


def main_table(days: dict) -> list[str]:
    lines = ["| hubs | profile | EV | controller | mean | min | max | viol. h | energy kWh |"]
    lines.append("|---|---|---|---|---|---|---|---|---|")
    for (key, profile, ev), rows in days.items():
        for name, s in rows.items():
            if name.endswith("(no charging)"):
                continue
            lines.append(
                f"| {key} | {profile} | {'on' if ev else 'off'} | {name} | {s['mean']:.4f} | "
                f"{s['min']:.4f} | {s['max']:.4f} | {s['violation_hours']} | {kwh(s):.0f} |"
            )
    return lines


def verdict(days: dict) -> str:
    """Whether the oracle beats every rival on hours and Min, and where a 4-decimal tie is
    decided further down."""
    worse, ties = [], []
    for (key, profile, ev), rows in days.items():
        where = f"{NAMES[key]}, {profile}" + (", EV" if ev else "")
        oracle = rows["oracle"]
        for rival in RIVALS:
            r = rows[rival]
            if r["violation_hours"] < oracle["violation_hours"] or r["min"] > oracle["min"]:
                worse.append(f"{where}: {rival}")
            elif f"{r['min']:.4f}" == f"{oracle['min']:.4f}" and r["min"] != oracle["min"]:
                ties.append(f"{where}: {oracle['min']:.6f} vs {rival} {r['min']:.6f}")
    rivals = ", ".join(f"`{r}`" for r in RIVALS)
    text = (
        f"The oracle (`objective=table`) has no more violation hours and no lower Min than {rivals}"
    )
    text += " on every row" if not worse else f" except on {'; '.join(worse)}"
    if ties:
        text += (
            "; where the table shows a tie at 4 decimals the oracle is ahead further down ("
            + "; ".join(ties)
            + ")"
        )
    return text + "."


def summary_table(days: dict) -> list[str]:
    lines = [
        "| hubs, profile | no EV: unavoidable h | oracle kWh (table / hours) | droop kWh "
        "| EV: oracle h (droop h) | oracle kWh (table / hours) | droop kWh |",
        "|---|---|---|---|---|---|---|",
    ]
    for key in HUB_SETS:
        for profile in ("mild", "aggressive"):
            off, on = days[(key, profile, False)], days[(key, profile, True)]
            lines.append(
                f"| {SHORT[key]}, {profile} | {off['oracle']['violation_hours']} | "
                f"{kwh(off['oracle']):.0f} / {kwh(off['oracle (hours)']):.0f} | "
                f"{kwh(off['droop']):.0f} | {on['oracle']['violation_hours']} "
                f"({on['droop']['violation_hours']}) | {kwh(on['oracle']):.0f} / "
                f"{kwh(on['oracle (hours)']):.0f} | {kwh(on['droop']):.0f} |"
            )
    return lines


def quoted(days: dict) -> list[str]:
    """The bullet on what `table` buys and the paragraph on charging, with their figures."""
    five, one = "890,844,832,830,860", "890"
    fm, oa = days[(five, "mild", False)], days[(one, "aggressive", False)]
    share = kwh(fm["oracle (hours)"]) / kwh(fm["droop"])
    one_ev, five_ev = days[(one, "mild", True)], days[(five, "mild", True)]
    charged = float(one_ev["oracle"].get("energy_charged_kwh", 0))
    return [
        f"- `table` buys the highest Min: on five hubs, mild, no EV, every active hour is lifted "
        f"to the day's floor, Min {fm['oracle']['min']:.4f} pu ({kwh(fm['oracle']) / 1e3:.1f} "
        f"MWh, {kwh(fm['oracle']) / kwh(fm['droop']):.1f}x droop's); the least energy that "
        f"removes all {fm['none']['violation_hours']} violation hours is "
        f"{kwh(fm['oracle (hours)']) / 1e3:.1f} MWh (`objective=hours`), {share:.0%} of "
        f"droop's. On one hub, aggressive, `table` needs {kwh(oa['oracle']) / 1e3:.1f} MWh "
        f"where droop spends {kwh(oa['droop']) / 1e3:.1f} for {oa['oracle']['violation_hours']} "
        f"h and Min {oa['oracle']['min']:.4f} (droop {oa['droop']['violation_hours']} h, "
        f"{oa['droop']['min']:.4f}): only the worst hour needs full output.",
        "",
        "With EV constraints the rows are the plan with charging where it is the better one (one "
        f"hub, mild, `table`: charging {charged:.0f} kWh buys Min {one_ev['oracle']['min']:.4f} "
        f"instead of {one_ev['oracle (no charging)']['min']:.4f} "
        f"({one_ev['oracle']['violation_hours']} h against "
        f"{one_ev['oracle (no charging)']['violation_hours']}); five hubs, mild: "
        f"{five_ev['oracle']['min']:.4f} instead of {five_ev['oracle (no charging)']['min']:.4f}"
        f" ({five_ev['oracle']['violation_hours']} h against "
        f"{five_ev['oracle (no charging)']['violation_hours']})).",
    ]


def render(days: dict) -> str:
    lines = [
        BEGIN,
        "Produced by `python docs/oracle_table.py` (it rewrites this part of the file; a few "
        "minutes on 2 cores), `sac` with the shipped policies. Energy: kWh discharged over the "
        "day (battery side with EVs).",
        "",
        *main_table(days),
        "",
        verdict(days),
        "",
        "## Physically unavoidable violation hours, and the energy the optimum needs",
        "",
        *summary_table(days),
        "",
        *quoted(days),
        END,
    ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    return doc_parts.generator_main(
        SCRIPT, DOC, lambda: render(run_days()), __doc__.splitlines()[0], argv
    )


if __name__ == "__main__":
    raise SystemExit(main())
