"""The figures of docs/droop.md: the InvControl check and the droop readings of Tables I and II.

Run from the repo root: ``python docs/droop_table.py`` rewrites the part of docs/droop.md
between its two ``droop_table.py`` markers (``--output PATH`` for another file, ``--print`` to
print it instead, ``--check`` to exit 1 where the file differs from a run); under a minute.
Every figure there comes from the days run here; the sentences that judge them (which reading
is closest to the paper's row) are decided here too.
"""

from __future__ import annotations

import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from v2gctl import doc_parts
from v2gctl.controllers.base import Controller, Observation
from v2gctl.hubs import PAPER_FIVE_HUBS
from v2gctl.invcontrol import flat_profile, volt_var_reference
from v2gctl.paper import paper_row
from v2gctl.resources import resolve_feeder
from v2gctl.simulation import DaySimulator, Scenario

SCRIPT = "droop_table.py"
BEGIN, END = doc_parts.markers(SCRIPT)
DOC = Path(__file__).with_name("droop.md")
ONE, FIVE = ("890",), tuple(PAPER_FIVE_HUBS)
PROFILES = ("mild", "aggressive")


class FullOutput(Controller):
    """Every hub at its full P and Q in every hour: what the hubs can do at most (a bound)."""

    def act(self, observation: Observation) -> np.ndarray:
        return np.ones((self.context.n_hubs, 2))


@dataclass(frozen=True)
class Reading:
    """One row of a table: a controller, its options and the hub model it runs with."""

    label: str
    controller: str = "droop"
    options: dict = field(default_factory=dict)
    vminpu: float = 0.9
    #: A reading of the paper's droop with the default hub model (a candidate for its row).
    candidate: bool = True


LOCAL = Reading("`droop` (local, phase mean)")
COORD = Reading("`droop-coord` (feeder min)", "droop-coord")
COMMON = (
    LOCAL,
    Reading("`signal=local-min`", options={"signal": "local-min"}),
    COORD,
    Reading("`signal=feeder-mean`", options={"signal": "feeder-mean"}),
)
FIVE_ONLY = (
    Reading("`droop-coord --hub-vminpu 0.5`", "droop-coord", vminpu=0.5, candidate=False),
    Reading("every hub at full P and Q in every active hour (a bound)", "full", candidate=False),
    Reading("`loop=open` (one look-up on the idle voltage)", options={"loop": "open"}),
)
#: A steeper local curve without a deadband (quoted).
STEEP = "0.95:1,1.0:0,1.05:-1"
#: Readings the text quotes, not in a table: (hubs, label) -> reading.
QUOTED = {
    (ONE, "local vminpu 0.5"): Reading("", vminpu=0.5, candidate=False),
    (FIVE, "full vminpu 0.5"): Reading("", "full", vminpu=0.5, candidate=False),
    (FIVE, "ieee1547-a"): Reading("", options={"curve": "ieee1547-a"}, candidate=False),
    (FIVE, "ieee1547-b"): Reading("", options={"curve": "ieee1547-b"}, candidate=False),
    (FIVE, "steep"): Reading("", options={"vv": STEEP, "vw": STEEP}, candidate=False),
}


QUOTED_FIVE = ("ieee1547-a", "ieee1547-b", "steep")


def run(hubs: tuple[str, ...], profile: str, reading: Reading) -> dict:
    """The day's summary, with the droop's inner iterations per active hour."""
    sim = DaySimulator(
        Scenario(hubs=hubs, profile=profile, ev_constraints=False, hub_vminpu=reading.vminpu)
    )
    if reading.controller == "full":
        controller: Controller = FullOutput(sim.context())
    else:
        controller = sim.make_controller(reading.controller, reading.options)
    result = sim.run(controller, name=reading.controller)
    summary = dict(result.summary)
    summary["iterations"] = result.hourly["inner_iterations"].to_numpy()
    print(f"{','.join(hubs)} {profile} {reading.label or reading.options}: done", file=sys.stderr)
    return summary


def run_days() -> dict:
    """Summaries by (hubs, reading label or quoted key, profile)."""
    days = {}
    for hubs, readings in ((ONE, COMMON), (FIVE, COMMON + FIVE_ONLY)):
        for reading in readings:
            for profile in PROFILES:
                days[hubs, reading.label, profile] = run(hubs, profile, reading)
    for (hubs, key), reading in QUOTED.items():
        for profile in PROFILES:
            days[hubs, key, profile] = run(hubs, profile, reading)
    return days


def cell(s) -> str:
    """Mean / Min / Max / hours, as the paper prints them."""
    return f"{s['mean']:.3f} / {s['min']:.3f} / {s['max']:.3f} / {s['violation_hours']} h"


def paper(hubs: tuple[str, ...], profile: str):
    row = paper_row(hubs, profile, "droop", False)
    assert row is not None, (hubs, profile)
    return row.figures()


def distance(s: dict, p: dict) -> tuple[int, float]:
    """How far a reading is from the paper's row: violation hours, then the largest pu gap."""
    gap = max(abs(s[k] - p[k]) for k in ("mean", "min", "max"))
    return abs(int(s["violation_hours"]) - int(p["violation_hours"])), gap


def closest(days: dict, hubs: tuple[str, ...], readings: tuple[Reading, ...]) -> Reading:
    """The candidate reading nearest the paper's row over both days (hours summed, then the
    largest pu gap)."""

    def both(r: Reading) -> tuple[int, float]:
        d = [distance(days[hubs, r.label, p], paper(hubs, p)) for p in PROFILES]
        return sum(h for h, _ in d), max(g for _, g in d)

    return min((r for r in readings if r.candidate), key=both)


def table(days: dict, hubs: tuple[str, ...], readings: tuple[Reading, ...]) -> list[str]:
    best = closest(days, hubs, readings)
    lines = ["| reading | mild | aggressive |", "|---|---|---|"]
    cells = [cell(paper(hubs, p)) for p in PROFILES]
    lines.append(f"| **paper** | {cells[0]} | {cells[1]} |")
    for r in readings:
        cells = [cell(days[hubs, r.label, p]) for p in PROFILES]
        if r is best:
            lines.append(f"| **{r.label}** | **{cells[0]}** | **{cells[1]}** |")
        else:
            lines.append(f"| {r.label} | {cells[0]} | {cells[1]} |")
    return lines


def invcontrol() -> list[str]:
    """The InvControl check's table and sentence (the test asks for 1 %)."""
    master = resolve_feeder("ieee34")
    cases = [
        ("λ = 0.8, Volt-Var only (`--option mode=volt-var`, P = 0)", 0.8, {"mode": "volt-var"}, 0),
        (
            "λ = 1.5, P at 500 kW request (`--option vw=0.5:1,1.5:1`, PVSystem at full irradiance)",
            1.5,
            {"vw": "0.5:1,1.5:1"},
            500.0,
        ),
    ]
    lines = ["| case | InvControl Q / V890 | v2gctl droop Q / V890 |", "|---|---|---|"]
    q_gap, v_gap, peak_p = 0.0, 0.0, ()
    with tempfile.TemporaryDirectory() as tmp:
        for text, lam, options, p_kw in cases:
            p_ref, q_ref, v_ref = volt_var_reference(master, lam, p_kw)
            profile = flat_profile(Path(tmp) / f"flat-{lam}.csv", lam)
            sim = DaySimulator(Scenario(hubs=ONE, profile=str(profile), ev_constraints=False))
            row = sim.run(sim.make_controller("droop", options), name="droop").hourly.iloc[0]
            q, v = float(row["q_grid_kvar"]), float(row["hub_voltage_pu"])
            lines.append(f"| {text} | {q_ref:.1f} kvar / {v_ref:.4f} | {q:.1f} kvar / {v:.4f} |")
            q_gap, v_gap = max(q_gap, abs(q / q_ref - 1)), max(v_gap, abs(v / v_ref - 1))
            if p_kw:
                peak_p = (p_ref, float(row["p_grid_kw"]))
    lines += [
        "",
        f"Q agrees within {q_gap:.2%} and V within {v_gap:.3%} (the test asks for 1 %); the "
        f"residue is InvControl's own stopping tolerance. At λ = 1.5 the models deliver "
        f"{peak_p[0]:.1f} kW (InvControl) and {peak_p[1]:.1f} kW (droop), not 500: phase a sags "
        "below the default `vminpu = 0.9` and OpenDSS's Generator and PVSystem both fall back "
        "to constant impedance alike.",
    ]
    return lines


def settling(days: dict) -> str:
    """Whether every droop day settled, and how many inner iterations its hours took."""
    droops = [s for (_, label, _), s in days.items() if "full" not in label]
    droops = [s for s in droops if s["iterations"].max() > 1]  # closed-loop days
    unsettled = sum(int(s.get("unsettled_hours", 0)) for s in droops)
    its = np.concatenate([s["iterations"][s["iterations"] > 0] for s in droops])
    lo, hi = np.percentile(its, [10, 90])
    return (
        f"Every closed-loop day below settles in every hour (`unsettled_hours` {unsettled} over "
        f"{len(droops)} days); an hour takes at most {its.max()} inner iterations, "
        f"{lo:.0f}-{hi:.0f} for 80 % of them."
    )


def table_one_text(days: dict) -> str:
    best = closest(days, ONE, COMMON)
    gaps = [distance(days[ONE, best.label, p], paper(ONE, p)) for p in PROFILES]
    coord = [days[ONE, COORD.label, p]["violation_hours"] for p in PROFILES]
    low = days[ONE, "local vminpu 0.5", "aggressive"]
    return (
        f"The closest reading to Table I is {best.label}: within {max(g for _, g in gaps):.3f} "
        f"pu and {max(h for h, _ in gaps)} h of the paper on both days (the tests assert "
        f"±0.005 pu / ±1 h). Reacting to the feeder minimum (for one hub at 890 it nearly "
        f"coincides with the worst phase: the feeder's lowest node is 890's phase a) gives "
        f"{coord[0]} h on the mild day where the paper has "
        f"{paper(ONE, 'mild')['violation_hours']}. The match needs OpenDSS's default generator "
        f"`vminpu = 0.9`; with `--hub-vminpu 0.5` the aggressive day reads "
        f"{low['mean']:.3f} / {low['min']:.3f}."
    )


def table_two_text(days: dict) -> list[str]:
    best = closest(days, FIVE, COMMON + FIVE_ONLY)
    p_mild, p_aggr = paper(FIVE, "mild"), paper(FIVE, "aggressive")
    b_mild, b_aggr = (days[FIVE, best.label, p] for p in PROFILES)
    local = days[FIVE, LOCAL.label, "mild"], days[FIVE, LOCAL.label, "aggressive"]
    bound = days[FIVE, FIVE_ONLY[1].label, "aggressive"]
    bound_low = days[FIVE, "full vminpu 0.5", "aggressive"]
    q = {k: (days[FIVE, k, "mild"], days[FIVE, k, "aggressive"]) for k in QUOTED_FIVE}
    readings = [r for r in COMMON + FIVE_ONLY if r.candidate]
    reach = min(days[FIVE, r.label, "aggressive"]["violation_hours"] for r in readings)
    local_min = days[FIVE, COMMON[1].label, "mild"]["min"]

    def short(s: dict) -> str:
        return f"{s['mean']:.3f} / {s['min']:.3f} / {s['violation_hours']} h"

    return [
        f"**What matches.** With the paper's curve, the reading nearest Table II is "
        f"{best.label}: mild {short(b_mild)} against the paper's {short(p_mild)}, aggressive "
        f"{short(b_aggr)} against {short(p_aggr)}, its maximum {b_aggr['max']:.3f} (the paper "
        f"{p_aggr['max']:.3f}; a local droop with a deadband never raises the day's maximum "
        f"above no control's). A plain local droop is far off on five hubs (mild mean "
        f"{local[0]['mean']:.3f} vs {p_mild['mean']:.3f}; aggressive "
        f"{local[1]['violation_hours']} h vs {p_aggr['violation_hours']} h). The paper's text "
        'calls its droop decentralised while the row is labelled "coord.": its two rows are '
        "best read as two droops, local for Table I and feeder-minimum for Table II.",
        "",
        f"**What does not, and why.** Mild: the nearest reading's minimum is "
        f"{b_mild['min']:.3f}, not {p_mild['min']:.3f}: at the mild peak (λ = 1.5) the feeder "
        f"minimum is still below 0.90 pu, so every hub saturates; no reading with the stated "
        f"curve lands on the paper's minimum (local-min {local_min:.3f}). Aggressive: no "
        f"reading with the default hub model reaches the paper's {p_aggr['violation_hours']} h "
        f"(the fewest is {reach} h): all five hubs at full P and Q in every active hour give "
        f"{short(bound)} "
        f"({bound_low['violation_hours']} h with `--hub-vminpu 0.5`). The shipped day shape "
        "meets all four baseline statistics but is not the paper's (its Fig. 2 is not in the "
        "text); the paper's hours need a narrower peak, more capacity than 5 × 500 kW / 400 "
        "kvar, or an injection model that does not sag with the bus voltage.",
        "",
        "Other curves do not help the local reading enough: the IEEE 1547 presets (five hubs, "
        f"`curve=ieee1547-b`: {short(q['ieee1547-b'][0])} mild, {short(q['ieee1547-b'][1])} "
        f"aggressive; `ieee1547-a`: {short(q['ieee1547-a'][0])} and "
        f"{short(q['ieee1547-a'][1])}), and a steeper local curve without a deadband "
        f"(`vv=vw={STEEP}`): {short(q['steep'][0])} and {short(q['steep'][1])}, without the "
        "paper's deadband and saturation points.",
    ]


def render(days: dict) -> str:
    lines = [
        BEGIN,
        "Produced by `python docs/droop_table.py` (it rewrites this part of the file).",
        "",
        "## Check against OpenDSS's InvControl",
        "",
        "`tests/test_droop.py::test_volt_var_agrees_with_opendss_invcontrol` builds an "
        "independent reference (`v2gctl/invcontrol.py`): a PVSystem at 890 (640 kVA, Pmpp 500, "
        "kvarMax 400) under `InvControl mode=VOLTVAR` with the paper's curve, "
        "`RefReactivePower=VARMAX`, the regulators disabled (`controlmode=static`), and "
        "compares it with `droop` on the same feeder:",
        "",
        *invcontrol(),
        "",
        "## Reproducing Tables I and II (no EV constraints)",
        "",
        "Every figure below comes from one day each:",
        "",
        "```",
        "v2gctl simulate --controller droop --hubs 890 --profile mild --no-ev-constraints "
        "--format json",
        "```",
        "",
        "with `--hubs 890,844,832,830,860`, `--profile aggressive`, `--controller droop-coord` "
        "or `--option signal=...` as the row says. Figures are Mean / Min / Max of the hourly "
        "feeder-mean voltage and the hours whose mean is below 0.95 pu; the shipped day "
        "profiles; generator `--hub-vminpu 0.9` (the default) unless stated. In bold: the "
        "reading nearest the paper's row (fewest hours apart over both days, then the largest "
        "pu gap). " + settling(days),
        "",
        '### One hub at 890 (Table I, "Droop (no EV)")',
        "",
        *table(days, ONE, COMMON),
        "",
        table_one_text(days),
        "",
        '### Five hubs (Table II, "Droop (coord.)")',
        "",
        *table(days, FIVE, COMMON + FIVE_ONLY),
        "",
        "(The full-output bound: a five-line controller returning `np.ones((n_hubs, 2))`, "
        "`FullOutput` in docs/droop_table.py; a plugin of the same lines runs as "
        "`--controller module:Class`.)",
        "",
        *table_two_text(days),
        END,
    ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    return doc_parts.generator_main(
        SCRIPT, DOC, lambda: render(run_days()), __doc__.splitlines()[0], argv
    )


if __name__ == "__main__":
    raise SystemExit(main())
