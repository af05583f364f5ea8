"""The README's results: the table "Results at a glance" and the sentence under it, the
shipped policies against droop, the fleet-day policies' figures, and the fleet-aware headline.

Run from the repo root: ``python docs/readme_results.py`` rewrites those parts of README.md
between their ``readme_results.py`` markers (``--check`` exits 1 where they are stale); about
a minute. Every day in the table is run here, on the shipped defaults (seed 0), except the
fleet-aware rows over 20 seeds: those are read from docs/fleet-aware.md's generated tables
(``python docs/fleet_aware_table.py``, a 20-minute sweep), so rerun that first when they move.
"""

from __future__ import annotations

import re
import sys
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

from v2gctl import doc_parts
from v2gctl.hubs import PAPER_FIVE_HUBS, PAPER_SINGLE_HUB
from v2gctl.paper import paper_row
from v2gctl.simulation import DaySimulator, Scenario, site_scenario_hubs

SCRIPT = "readme_results.py"
ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
FLEET_AWARE = ROOT / "docs" / "fleet-aware.md"
PARTS = (
    "results at a glance",
    "shipped policies",
    "day policy, one hub",
    "day policy, five hubs",
    "shared policy",
    "fleet-aware headline",
)
ONE, FIVE = tuple(PAPER_SINGLE_HUB), tuple(PAPER_FIVE_HUBS)
PROFILES = ("mild", "aggressive")


@dataclass(frozen=True)
class Day:
    """One day run for the table: a controller on a scenario."""

    controller: str
    hubs: tuple[str, ...] = ONE
    profile: str = "mild"
    ev: bool = True
    options: dict = field(default_factory=dict)
    feeder: str = "ieee34"


#: Days already run in this process (the tables share many), by the day's repr.
_RUNS: dict[str, dict] = {}


def run(day: Day) -> dict:
    """The day's summary (run once per process)."""
    if repr(day) not in _RUNS:
        _RUNS[repr(day)] = _run(day)
    return _RUNS[repr(day)]


def _run(day: Day) -> dict:
    scenario = Scenario(
        feeder=day.feeder, hubs=day.hubs, profile=day.profile, ev_constraints=day.ev
    )
    scenario, _ = site_scenario_hubs(scenario)
    sim = DaySimulator(scenario)
    result = sim.run(sim.make_controller(day.controller, day.options), name=day.controller)
    print(f"{day}: done", file=sys.stderr)
    return dict(result.summary)


def figs(s: dict, *, bold_hours: bool = False) -> str:
    hours = f"{s['violation_hours']} h"
    hours = f"**{hours}**" if bold_hours else hours
    return f"{s['mean']:.3f} / {s['min']:.3f} / {s['max']:.3f} / {hours}"


def paper_figs(hubs, profile, controller, ev, *, bold_hours=False) -> str:
    row = paper_row(hubs, profile, controller, ev)
    if row is None:
        return "—"
    return figs(row.figures(), bold_hours=bold_hours)


def fleet_aware_cells(text: str) -> dict[tuple[str, str, str, str], tuple[float, float]]:
    """Mean violation hours and kWh by (load noise, hubs, profile, controller), as the
    generated tables of docs/fleet-aware.md print them."""
    cells = {}
    noise = None
    for line in text.splitlines():
        heading = re.match(r"## Load noise ([0-9.]+) ", line)
        if heading:
            noise = heading.group(1)
            continue
        cols = [c.strip() for c in line.strip().strip("|").split("|")]
        if noise is None or len(cols) != 7 or not re.match(r"[0-9.]+ ±", cols[3]):
            continue
        hours, kwh = float(cols[3].split("±")[0]), float(cols[5].split("±")[0])
        cells[noise, cols[0], cols[1], cols[2]] = (hours, kwh)
    if not cells:
        raise SystemExit(f"{SCRIPT}: no fleet-aware table in {FLEET_AWARE}")
    return cells


def _h(value: float) -> str:
    """Mean hours as the fleet-aware tables give them, without trailing zeros."""
    return f"{value:.2f}".rstrip("0").rstrip(".") if value % 1 else f"{value:.0f}"


def paragraph(text: str) -> list[str]:
    """A sentence of the README wrapped as its prose is (100 columns)."""
    return textwrap.wrap(text, 99, break_long_words=False, break_on_hyphens=False)


def glance(days: dict[str, dict], fleet: dict) -> list[str]:
    d = days
    one_mild = {c: fleet["0.05", "890", "mild", c] for c in ("mpc", "droop", "oracle")}
    rows = [
        (label, paper_figs(day.hubs, day.profile, day.controller, day.ev), figs(d[key]))
        for label, key in (
            ("baseline, mild", "none mild"),
            ("baseline, aggressive", "none aggressive"),
            ("one hub, droop, no EV, mild", "droop mild no EV"),
            ("one hub, droop, EV-constrained, mild", "droop mild"),
            ("one hub, droop, EV-constrained, aggressive", "droop aggressive"),
        )
        for day in [DAYS[key]]
    ]
    rows += [
        (
            "five hubs, RL, no EV, mild",
            paper_figs(FIVE, "mild", "sac", False),
            f"{figs(d['five sac mild no EV'])} (`sac`)",
        ),
        (
            "five hubs, RL, no EV, aggressive",
            paper_figs(FIVE, "aggressive", "sac", False, bold_hours=True),
            f"{figs(d['five sac aggressive no EV'], bold_hours=True)} (`sac`)",
        ),
        (
            "five hubs, droop, no EV, aggressive",
            paper_figs(FIVE, "aggressive", "droop", False),
            f"{figs(d['five droop aggressive no EV'])} (`droop`), "
            f"{figs(d['five droop-coord aggressive no EV'])} (`droop-coord`)",
        ),
        (
            "five hubs, best possible, no EV, aggressive",
            "—",
            f"{figs(d['five oracle aggressive no EV'])} (`oracle`)",
        ),
        (
            "one hub, `mpc`, EV-constrained, mild, load noise 0.05 (seeds 0-19)",
            "—",
            f"**{_h(one_mild['mpc'][0])} h** (`droop` {_h(one_mild['droop'][0])} h, `oracle` "
            f"{_h(one_mild['oracle'][0])} h; [docs/fleet-aware.md](docs/fleet-aware.md))",
        ),
        (
            "one hub, RL, EV-constrained, mild",
            paper_figs(ONE, "mild", "sac", True),
            f"{figs(d['sac mild'])} (`sac`), {figs(d['sac day mild'], bold_hours=True)} "
            "(`sac --option policy=day`)",
        ),
        (
            "five hubs, RL, EV-constrained, mild",
            "—",
            f"{figs(d['five sac mild'])} (`sac`), {figs(d['five sac day mild'], bold_hours=True)}"
            f" (`sac --option policy=day`; droop {d['five droop mild']['violation_hours']} h)",
        ),
        (
            "eight hubs (IEEE 123, `auto:8`), RL, no EV, aggressive",
            "—",
            f"{figs(d['ieee123 shared'], bold_hours=True)} (`sac --option policy=shared`, one "
            f"policy for any hub set; droop {d['ieee123 droop']['violation_hours']} h; "
            "[docs/shared-policy.md](docs/shared-policy.md))",
        ),
        (
            "five hubs, RL, EV-constrained, aggressive",
            "—",
            f"{figs(d['five sac aggressive'])} (`sac`), "
            f"{figs(d['five sac day aggressive'], bold_hours=True)} (`sac --option policy=day`; "
            f"droop {d['five droop aggressive']['violation_hours']} h, `oracle` "
            f"{d['five oracle aggressive']['violation_hours']} h)",
        ),
    ]
    lines = ["| scenario | paper | v2gctl |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in rows]
    paper_rl = paper_row(FIVE, "aggressive", "sac", False)
    paper_droop = paper_row(FIVE, "aggressive", "droop", False)
    sac, oracle = d["five sac aggressive no EV"], d["five oracle aggressive no EV"]
    local = d["five droop aggressive no EV"]
    removed = paper_rl.violation_hours - sac["violation_hours"]
    beats = "beats" if sac["violation_hours"] < local["violation_hours"] else "does not beat"
    lines += [""]
    lines += paragraph(
        f"Our SAC, trained on the paper's MDP, removes {removed} of the paper's RL's "
        f"{paper_rl.violation_hours} aggressive violation hours and {beats} our local droop "
        f"({local['violation_hours']} h); the `oracle` shows that {oracle['violation_hours']} h "
        "are physically unavoidable with five 500 kW / 400 kvar hubs on this day, which is also "
        f"why the paper's five-hub droop row ({paper_droop.violation_hours} h) cannot be "
        "reproduced with this day shape (see [docs/droop.md](docs/droop.md))."
    )
    return lines


def _short(value: float) -> str:
    """0.985 as .985 (the policies table's compact style)."""
    text = f"{value:.3f}"
    return text[1:] if text.startswith("0.") else text


def policies_table() -> list[str]:
    """The shipped SAC policies against the local droop, with and without EV constraints."""
    lines = [
        "| hubs, profile | droop, no EV | SAC, no EV | droop, EV | SAC, EV |",
        "|---|---|---|---|---|",
    ]
    for hubs, name in ((ONE, "890"), (FIVE, "five")):
        for profile in ("mild", "aggressive"):
            cells = []
            for ev in (False, True):
                for controller in ("droop", "sac"):
                    s = run(Day(controller, hubs, profile, ev))
                    cells.append(
                        " / ".join(_short(s[k]) for k in ("mean", "min", "max"))
                        + f" / {s['violation_hours']}"
                    )
            lines.append(f"| {name}, {profile} | " + " | ".join(cells) + " |")
    return lines


def _sibling(name: str):
    """``docs/<name>.py``, a script beside this one whose rows a part reads (one module per
    process, so the days it remembers serve both docs)."""
    return doc_parts.script_module(Path(__file__).with_name(f"{name}.py"))


def _seeds(hours: list[int]) -> str:
    return (
        f"{hours[0]} h on every seed" if len(set(hours)) == 1 else ", ".join(map(str, hours)) + " h"
    )


def day_policy_one_hub() -> list[str]:
    """The one-hub day policy per seed against the paper-MDP policy and droop, and what it
    removes."""
    table = _sibling("day_policy_table")
    seeds, day = range(5), {"policy": "day"}

    def hours(profile, name, options=None, noise=0.0, hubs=ONE):
        return table.hours_over_seeds(hubs, profile, name, options or {}, seeds, noise)

    rows = {p: (hours(p, "sac", day), hours(p, "sac"), hours(p, "droop")) for p in PROFILES}
    lines = ["| hub 890, EV constraints, fleet seeds 0-4 | day policy | paper-MDP policy | droop |"]
    lines.append("|---|---|---|---|")
    for profile, (d, sac, droop) in rows.items():
        lines.append(f"| {profile} | {_seeds(d)} | {_seeds(sac)} | {_seeds(droop)} |")
    d, sac, droop = rows["mild"]
    fewer = [b - a for a, b in zip(d, droop, strict=True)]
    oracle = table.hours_over_seeds(ONE, "mild", "oracle", {}, [0])[0]  # only seed 0 is quoted
    noisy_day = sum(hours("mild", "sac", day, 0.05)) / 5
    noisy_droop = sum(hours("mild", "droop", noise=0.05)) / 5
    unseen = table.UNSEEN
    unseen_day = sum(hours(unseen, "sac", day)) / 5
    unseen_droop = sum(hours(unseen, "droop")) / 5
    free = {p: run(Day("sac", ONE, p, False, {"policy": "day"})) for p in PROFILES}
    free_sac = {p: run(Day("sac", ONE, p, False)) for p in PROFILES}
    paper_rl = paper_row(ONE, "mild", "sac", True)
    as_droop = "as droop" if unseen_day == unseen_droop else f"against droop's {unseen_droop:.1f}"
    lines += [""]
    lines += paragraph(
        f"It removes {sac[0] - d[0]} of the paper-MDP policy's {sac[0]} mild hours on seed 0 "
        f"(the paper's RL: {paper_rl.violation_hours}) and {min(fewer)}-{max(fewer)} of droop's "
        f"per seed (the `oracle`, with the same fleet: {oracle} h); at `--load-noise 0.05` "
        f"{noisy_day:.1f} h against droop's {noisy_droop:.1f}, on the unseen evening-commuters "
        f"day {unseen_day:.0f} h {as_droop}. Without EV limits (no training day had none) it "
        f"gives mild {free['mild']['violation_hours']} h and aggressive "
        f"{free['aggressive']['violation_hours']} h (the paper-MDP policy: "
        f"{free_sac['mild']['violation_hours']} and {free_sac['aggressive']['violation_hours']})."
    )
    return lines


def day_policy_five_hubs() -> list[str]:
    """The five-hub day policy's mean hours against droop and the paper-MDP policy."""
    table = _sibling("day_policy_table")
    seeds, day = range(5), {"policy": "day"}

    def mean(profile, name, options, noise):
        return sum(table.hours_over_seeds(FIVE, profile, name, options, seeds, noise)) / 5

    def cells(noise):
        out = {}
        for profile in ("mild", "aggressive", table.UNSEEN):
            got = [mean(profile, "sac", day, noise), mean(profile, "droop", {}, noise)]
            got.append(mean(profile, "sac", {}, noise))
            out[profile] = got
        return out

    plain, noisy = cells(0.0), cells(0.05)
    m, a, u = (plain[p] for p in ("mild", "aggressive", table.UNSEEN))
    nm, na, nu = (noisy[p] for p in ("mild", "aggressive", table.UNSEEN))
    return paragraph(
        f"EV constraints, fleet seeds 0-4, mean violation hours: mild {m[0]:.1f} (droop "
        f"{m[1]:.1f}, paper-MDP `sac` {m[2]:.1f}), aggressive {a[0]:.1f} ({a[1]:.1f}, "
        f"{a[2]:.1f}), and on a day shape it never saw (evening peak, commuters away at midday, "
        f"`tests/data/evening-commuters.csv`) {u[0]:.1f} ({u[1]:.1f}, {u[2]:.1f}); at "
        f"`--load-noise 0.05` mild {nm[0]:.1f} ({nm[1]:.1f}, {nm[2]:.1f}), aggressive "
        f"{na[0]:.1f} ({na[1]:.1f}, {na[2]:.1f}), evening-commuters {nu[0]:.1f} ({nu[1]:.1f}, "
        f"{nu[2]:.1f})."
    )


def shared_policy() -> list[str]:
    """The shared policy's hours, read from docs/feeders.md (as docs/shared-policy.md's are)."""
    summary = _sibling("shared_policy_summary")
    rows = summary.feeder_rows(summary.FEEDERS.read_text(encoding="utf-8"))
    shared, droop = f"{summary.SHARED} (no EV)", "Droop (no EV)"

    def h(feeder: str, day: str, label: str) -> int:
        return rows[feeder, day, label]["hours"]

    ev = f"{summary.SHARED} (EV-constr.)"
    s85, d85 = (h("ieee8500", "mild", x) for x in (shared, droop))
    return paragraph(
        f"IEEE 123 without EVs: {h('ieee123', 'mild', shared)} / "
        f"{h('ieee123', 'aggressive', shared)} violation hours on the mild / aggressive day (droop "
        f"{h('ieee123', 'mild', droop)} / {h('ieee123', 'aggressive', droop)}). Zero-shot "
        "([docs/feeders.md](docs/feeders.md), `sac policy=shared`): IEEE 34's five hubs "
        f"{h('ieee34', 'mild', shared)} h mild and {h('ieee34', 'aggressive', shared)} h "
        f"aggressive (droop {h('ieee34', 'aggressive', droop)}, the oracle "
        f"{h('ieee34', 'aggressive', 'oracle (no EV)')}) but an hourly mean up to "
        f"{rows['ieee34', 'mild', shared]['max']:.3f} in light hours; IEEE 8500 "
        f"{'worse than' if s85 > d85 else 'as'} droop ({s85} h mild against {d85}); with EV "
        f"constraints IEEE 123 mild {h('ieee123', 'mild', ev)} h (droop "
        f"{h('ieee123', 'mild', 'Droop (EV-constr.)')})."
    )


def headline(fleet: dict) -> list[str]:
    one = {c: fleet["0.05", "890", "mild", c] for c in ("droop", "mpc", "oracle")}
    five = {c: fleet["0.05", "five", "aggressive", c] for c in ("droop", "mpc", "oracle")}
    priced = fleet["0.05", "890", "mild", "mpc hour_kwh=450"]
    bounded = [
        f"{hubs} {profile} at noise {noise}"
        for (noise, hubs, profile, name), (hours, _) in fleet.items()
        if name == "mpc" and hours < fleet[noise, hubs, profile, "oracle"][0]
    ]
    verdict = (
        "`mpc`'s mean hours are at or above the oracle's in every cell"
        if not bounded
        else f"`mpc`'s mean hours are below the oracle's in {', '.join(bounded)}"
    )

    def pair(cell: tuple[float, float]) -> str:
        return f"{_h(cell[0])} h / {cell[1]:.0f} kWh"

    return paragraph(
        "Headline (EV constraints, load noise 0.05, fleet seeds 0-19, mean violation hours and "
        "battery kWh; [docs/fleet-aware.md](docs/fleet-aware.md)): one hub, mild: `droop` "
        f"{pair(one['droop'])}, `mpc` {pair(one['mpc'])}, `oracle` {_h(one['oracle'][0])} h; "
        f"five hubs, aggressive: {pair(five['droop'])}, {pair(five['mpc'])}, "
        f"{_h(five['oracle'][0])} h. {verdict[0].upper()}{verdict[1:]}, and "
        f"`hour_kwh=450` (one hub, mild) keeps {_h(priced[0])} h at "
        f"{priced[1] / one['droop'][1]:.2f}x droop's energy."
    )


DAYS = {
    "none mild": Day("none"),
    "none aggressive": Day("none", profile="aggressive"),
    "droop mild no EV": Day("droop", ev=False),
    "droop mild": Day("droop"),
    "droop aggressive": Day("droop", profile="aggressive"),
    "sac mild": Day("sac"),
    "sac day mild": Day("sac", options={"policy": "day"}),
    "five sac mild no EV": Day("sac", FIVE, ev=False),
    "five sac aggressive no EV": Day("sac", FIVE, "aggressive", ev=False),
    "five droop aggressive no EV": Day("droop", FIVE, "aggressive", ev=False),
    "five droop-coord aggressive no EV": Day("droop-coord", FIVE, "aggressive", ev=False),
    "five oracle aggressive no EV": Day("oracle", FIVE, "aggressive", ev=False),
    "five sac mild": Day("sac", FIVE),
    "five sac day mild": Day("sac", FIVE, options={"policy": "day"}),
    "five droop mild": Day("droop", FIVE),
    "five sac aggressive": Day("sac", FIVE, "aggressive"),
    "five sac day aggressive": Day("sac", FIVE, "aggressive", options={"policy": "day"}),
    "five droop aggressive": Day("droop", FIVE, "aggressive"),
    "five oracle aggressive": Day("oracle", FIVE, "aggressive"),
    "ieee123 shared": Day(
        "sac", ("auto:8",), "aggressive", False, {"policy": "shared"}, feeder="ieee123"
    ),
    "ieee123 droop": Day("droop", ("auto:8",), "aggressive", False, feeder="ieee123"),
}


def bodies() -> dict[str, str]:
    fleet = fleet_aware_cells(FLEET_AWARE.read_text(encoding="utf-8"))
    days = {key: run(day) for key, day in DAYS.items()}
    return {
        PARTS[0]: doc_parts.wrap(SCRIPT, glance(days, fleet), PARTS[0]),
        PARTS[1]: doc_parts.wrap(SCRIPT, policies_table(), PARTS[1]),
        PARTS[2]: doc_parts.wrap(SCRIPT, day_policy_one_hub(), PARTS[2]),
        PARTS[3]: doc_parts.wrap(SCRIPT, day_policy_five_hubs(), PARTS[3]),
        PARTS[4]: doc_parts.wrap(SCRIPT, shared_policy(), PARTS[4]),
        PARTS[5]: doc_parts.wrap(SCRIPT, headline(fleet), PARTS[5]),
    }


def main(argv: list[str] | None = None) -> int:
    return doc_parts.generator_main(SCRIPT, README, bodies, __doc__.splitlines()[0], argv, PARTS)


if __name__ == "__main__":
    raise SystemExit(main())
