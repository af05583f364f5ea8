"""The "In short" results of docs/shared-policy.md, read from docs/feeders.md's tables.

Run from the repo root after ``python -m v2gctl.feeders_doc`` (which runs every day of those
tables): ``python docs/shared_policy_summary.py`` rewrites the part of docs/shared-policy.md
between its ``shared_policy_summary.py`` markers, ``--check`` exits 1 where it is stale. It runs
no day itself: every figure is a cell of docs/feeders.md.
"""

from __future__ import annotations

import argparse
import re
import textwrap
from pathlib import Path

from v2gctl import doc_parts

SCRIPT = "shared_policy_summary.py"
DOCS = Path(__file__).resolve().parent
DOC = DOCS / "shared-policy.md"
FEEDERS = DOCS / "feeders.md"
SHARED = "sac policy=shared"


def feeder_rows(text: str) -> dict[tuple[str, str, str], dict[str, float]]:
    """Every row of docs/feeders.md's controller tables by (feeder, day, run label): the
    all-node mean, min, max, hours and the kWh discharged. ``day`` is ``mild`` or
    ``aggressive`` (the tables at the feeder's own load scale)."""
    rows: dict = {}
    feeder = day = None
    for line in text.splitlines():
        if line.startswith("## "):
            feeder, day = line[3:].split()[0], None
        elif line.startswith("### "):
            match = re.match(r"### (mild|aggressive) day ", line)
            day = match.group(1) if match else None
        elif feeder and day and line.startswith("| ") and " · " in line:
            cols = [c.strip() for c in line.strip().strip("|").split("|")]
            figures = cols[1].split(" · ")
            if len(cols) != 5 or len(figures) != 4 or cols[0] == "run":
                continue
            mean, low, high = (float(x) for x in figures[:3])
            rows[feeder, day, cols[0]] = {
                "mean": mean,
                "min": low,
                "max": high,
                "hours": int(figures[3].split()[0]),
                "kwh": float(cols[4]),
            }
    if not rows:
        raise SystemExit(f"{SCRIPT}: no controller table in {FEEDERS}")
    return rows


def summary(rows: dict) -> list[str]:
    """The bullets, every figure from ``rows``."""

    def r(feeder: str, day: str, label: str) -> dict[str, float]:
        key = (feeder, day, label)
        if key not in rows:
            raise SystemExit(f"{SCRIPT}: docs/feeders.md has no row {label!r} ({feeder}, {day})")
        return rows[key]

    def both(feeder: str, label: str, figure: str, fmt: str = "{}") -> str:
        return " / ".join(fmt.format(r(feeder, d, label)[figure]) for d in ("mild", "aggressive"))

    def mwh(feeder: str, label: str) -> str:
        return " / ".join(f"{r(feeder, d, label)['kwh'] / 1e3:.1f}" for d in ("mild", "aggressive"))

    no_ev, ev = f"{SHARED} (no EV)", f"{SHARED} (EV-constr.)"
    s123 = {d: r("ieee123", d, no_ev) for d in ("mild", "aggressive")}
    o123 = {d: r("ieee123", d, "oracle (no EV)") for d in ("mild", "aggressive")}
    more = all(s123[d]["kwh"] >= o123[d]["kwh"] for d in s123)
    spend = "more than the oracle on both days" if more else "less than the oracle on a day"
    s34 = {d: r("ieee34", d, no_ev) for d in ("mild", "aggressive")}
    others34 = [
        r("ieee34", d, label)["max"]
        for d in ("mild", "aggressive")
        for label in ("Baseline (no EV)", "Droop (no EV)", "oracle (no EV)", "RL (no EV)")
    ]
    idle123 = max(r("ieee123", d, "Baseline (no EV)")["max"] for d in ("mild", "aggressive"))
    s85 = {d: r("ieee8500", d, no_ev) for d in ("mild", "aggressive")}
    d85 = {d: r("ieee8500", d, "Droop (no EV)") for d in ("mild", "aggressive")}
    worse = all(s85[d]["hours"] >= d85[d]["hours"] for d in s85) and any(
        s85[d]["hours"] > d85[d]["hours"] or s85[d]["max"] > d85[d]["max"] for d in s85
    )
    bullets = [
        f"**IEEE 123, no EV**: {both('ieee123', no_ev, 'hours')} h on the mild / aggressive day "
        f"(droop {both('ieee123', 'Droop (no EV)', 'hours')}, `droop-coord` "
        f"{both('ieee123', 'droop-coord (no EV)', 'hours')}, `oracle` "
        f"{both('ieee123', 'oracle (no EV)', 'hours')}), Min of the hourly mean "
        f"{both('ieee123', no_ev, 'min', '{:.3f}')}; it discharges {spend} "
        f"({mwh('ieee123', no_ev)} MWh, oracle {mwh('ieee123', 'oracle (no EV)')}: without EV "
        "limits vars cost no battery energy, and the oracle spends kWh only where vars fall "
        "short).",
        f"**IEEE 34, paper's five hubs, no EV (zero-shot)**: {both('ieee34', no_ev, 'hours')} h "
        f"(oracle {both('ieee34', 'oracle (no EV)', 'hours')}, droop "
        f"{both('ieee34', 'Droop (no EV)', 'hours')}, the IEEE 34-trained paper-MDP `sac` "
        f"{both('ieee34', 'RL (no EV)', 'hours')}), but it overshoots in the light hours: the "
        f"hourly mean's maximum is {s34['mild']['max']:.3f} (mild) and "
        f"{s34['aggressive']['max']:.3f} (aggressive), above the band, where the baseline, "
        f"droop, oracle and paper-MDP `sac` stay at or below {max(others34):.3f}. IEEE 123 never "
        f"showed it a light hour with a high voltage (its idle hourly mean stays ≤ {idle123:.3f}).",
        f"**IEEE 8500, day × 0.4 (zero-shot)**: {'worse than' if worse else 'not worse than'} "
        f"droop. Mild: {s85['mild']['hours']} h (droop {d85['mild']['hours']}); aggressive: "
        f"{s85['aggressive']['hours']} h (droop {d85['aggressive']['hours']}) with the hourly "
        f"mean up to {s85['aggressive']['max']:.3f} ({s85['aggressive']['kwh'] / 1e3:.0f} MWh "
        f"discharged, droop {d85['aggressive']['kwh'] / 1e3:.0f} MWh).",
        f"**EV constraints (zero-shot: trained with a full fleet)**: IEEE 123 "
        f"{both('ieee123', ev, 'hours')} h on the mild / aggressive day (droop "
        f"{both('ieee123', 'Droop (EV-constr.)', 'hours')}).",
    ]
    lines = []
    for bullet in bullets:
        wrapped = textwrap.wrap(bullet, 97, break_long_words=False, break_on_hyphens=False)
        lines += ["- " + wrapped[0], *("  " + w for w in wrapped[1:])]
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if the doc is stale")
    args = parser.parse_args(argv)
    doc_parts.check_markers(SCRIPT, DOC)
    body = doc_parts.wrap(SCRIPT, summary(feeder_rows(FEEDERS.read_text(encoding="utf-8"))))
    return doc_parts.rewrite(SCRIPT, DOC, {"": body}, check=args.check)


if __name__ == "__main__":
    raise SystemExit(main())
