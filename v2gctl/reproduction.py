"""Regenerate ``docs/reproduction.md``: every row of the paper's Tables I and II beside ours.

Run ``python -m v2gctl.reproduction`` (``--output PATH`` to write elsewhere, ``--check`` to
fail when the committed file is out of date). It runs every registered controller that loads,
with and without EV constraints, on the paper's four scenarios (hub 890 or five hubs, mild or
aggressive) and writes, for each published row, the paper's figures, ours and the difference;
then our rows the paper does not publish; then each calibration choice the paper leaves open,
with the evidence, gathered from the code, the shipped data and the other engineers' notes
(``profiles/README.md``, ``fleets/README.md``, ``docs/droop.md``, ``policies/``). The output
holds no dates or timings, so it changes only when a number or a choice changes.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import inspect
import sys
from pathlib import Path

from v2gctl.comparison import Comparison, ComparisonRow, run_comparison
from v2gctl.hubs import PAPER_FIVE_HUBS, PAPER_SINGLE_HUB
from v2gctl.paper import FIGURES, PAPER_ROWS, PaperRow
from v2gctl.simulation import Scenario

DEFAULT_OUTPUT = Path("docs/reproduction.md")
COMMAND = "python -m v2gctl.reproduction"
HUB_SETS = {"I": PAPER_SINGLE_HUB, "II": PAPER_FIVE_HUBS}


def run_all(controllers: list[str] | None = None) -> dict[tuple[str, str], Comparison]:
    """The comparison of every paper scenario: (table, profile) -> Comparison."""
    out = {}
    for table, hubs in HUB_SETS.items():
        for profile in ("mild", "aggressive"):
            out[table, profile] = run_comparison(Scenario(profile=profile, hubs=hubs), controllers)
    return out


def _figs(values: dict[str, object] | None) -> str:
    if not values:
        return "—"
    return " · ".join(str(values[k]) if k == "violation_hours" else _pu(values[k]) for k in FIGURES)


def _pu(value: object, sign: str = "") -> str:
    return f"{round(float(value), 3) + 0.0:{sign}.3f}"  # + 0.0: no "-0.000"


def _diff(row: ComparisonRow) -> str:
    d = row.difference
    if not d:
        return "—"
    figures = " / ".join(_pu(d[k], "+") for k in ("mean", "min", "max"))
    return f"{figures} / {d['violation_hours']:+d} h"


def _matching(comparison: Comparison, paper: PaperRow) -> list[ComparisonRow]:
    return [r for r in comparison.rows if r.paper is paper]


def tables_section(results: dict[tuple[str, str], Comparison]) -> list[str]:
    lines = []
    for table, label in (("I", "single hub at bus 890"), ("II", "five hubs")):
        lines += [
            f"## Table {table}: {label}",
            "",
            "Mean / Min / Max of the hourly feeder mean voltage (pu) and violation hours;",
            "Δ = ours − paper (mean / min / max / hours).",
            "",
            "| paper row | profile | ours (controller, EV) | paper Mean · Min · Max · Viol. "
            "| ours Mean · Min · Max · Viol. | Δ |",
            "|---|---|---|---|---|---|",
        ]
        for paper in (r for r in PAPER_ROWS if r.table == table):
            comparison = results[table, paper.profile]
            ours = _matching(comparison, paper)
            if not ours:
                lines.append(
                    f"| {paper.row} | {paper.profile} | not run (no `{paper.controller}` "
                    f"controller loads) | {_figs(paper.figures())} | — | — |"
                )
            for row in ours:
                ev = "EV on" if row.ev_constraints else "EV off"
                ours_cell = _figs(row.summary) if row.ok else f"error: {row.error}"
                lines.append(
                    f"| {paper.row} | {paper.profile} | `{row.controller}`, {ev} | "
                    f"{_figs(paper.figures())} | {ours_cell} | {_diff(row)} |"
                )
        lines.append("")
    return lines


def extra_rows_section(results: dict[tuple[str, str], Comparison]) -> list[str]:
    lines = [
        "## Our rows the paper does not publish",
        "",
        "| hubs | profile | controller, EV | Mean · Min · Max · Viol. | E out kWh | end SOC |",
        "|---|---|---|---|---|---|",
    ]
    for (table, profile), comparison in results.items():
        for row in comparison.rows:
            if row.paper is not None:
                continue
            ev = "EV on" if row.ev_constraints else "EV off"
            hubs = "890" if table == "I" else "five"
            if not row.ok:
                lines.append(f"| {hubs} | {profile} | `{row.controller}`, {ev} | "
                             f"error: {row.error} | | |")  # fmt: skip
                continue
            s = row.summary
            soc = s.get("end_mean_soc")
            lines.append(
                f"| {hubs} | {profile} | `{row.controller}`, {ev} | {_figs(s)} | "
                f"{s.get('energy_discharged_kwh', 0):.0f} | "
                f"{'—' if soc is None else f'{soc:.3f}'} |"
            )
    return [*lines, ""]


def _doc(module: str) -> str:
    try:
        return inspect.getdoc(importlib.import_module(module)) or ""
    except Exception as exc:  # a module another engineer has not landed yet
        return f"(not available: {type(exc).__name__}: {exc})"


def _read(path: Path, limit: int = 60) -> list[str]:
    if not path.is_file():
        return [f"(`{path.as_posix()}` not present)"]
    return path.read_text(encoding="utf-8").splitlines()[:limit]


def _sections(path: Path, *titles: str, limit: int = 80) -> list[str]:
    """The sections of a Markdown file whose heading contains one of ``titles`` (quoted)."""
    lines = _read(path, 10_000)
    picked: list[str] = []
    keep, level = False, 0
    for line in lines:
        if line.startswith("#"):
            depth = len(line) - len(line.lstrip("#"))
            if keep and depth <= level:
                keep = False
            if not keep and any(t.lower() in line.lower() for t in titles):
                keep, level = True, depth
        if keep:
            picked.append(line)
    chosen = picked or lines
    return [f"> {line}".rstrip() for line in chosen[:limit]]


def _vminpu_evidence() -> list[str]:
    """The single-hub droop rows under both generator models, measured now."""
    lines = [
        "| hub_vminpu | profile | Mean · Min · Max · Viol. (droop, one hub, EV off) | paper |",
        "|---|---|---|---|",
    ]
    for vmin in (0.9, 0.5):
        for profile in ("mild", "aggressive"):
            scenario = dataclasses.replace(Scenario(profile=profile), hub_vminpu=vmin)
            row = run_comparison(scenario, ["droop"], ev_settings=(False,)).rows[0]
            paper = row.paper.figures() if row.paper else None
            cell = _figs(row.summary) if row.ok else f"error: {row.error}"
            lines.append(f"| {vmin} | {profile} | {cell} | {_figs(paper)} |")
    return lines


def calibration_section(root: Path) -> list[str]:
    from v2gctl.engine import HubModel
    from v2gctl.profiles import load_profile

    lines = ["## Calibration choices the paper leaves open", ""]
    lines += ["### Day shape (profiles)", "",
              "The paper's Fig. 2 is not in its source; the shipped profiles meet its four "
              "baseline statistics (Table I/II baseline rows above). Hourly values:", "",
              "| profile | λ, hours 0–23 | participation |", "|---|---|---|"]  # fmt: skip
    for name in ("mild", "aggressive"):
        p = load_profile(name)
        lam = " ".join(f"{x:g}" for x in p.load_multiplier)
        part = " ".join(f"{x:g}" for x in p.participation)
        lines.append(f"| {name} | {lam} | {part} |")
    lines += ["", "From `profiles/README.md`:", ""]
    lines += _sections(root / "profiles" / "README.md", "shipped profiles")
    lines += ["", "### EVs per hub and the fleet (fleets/default.toml)", "", "```toml"]
    lines += [*_read(root / "fleets" / "default.toml", 40), "```", ""]
    lines += ["From `fleets/README.md`:", ""]
    lines += _sections(root / "fleets" / "README.md", "per hub", "calibrat")
    lines += ["", "### Generator voltage model", "",
              f"Hubs are three-phase OpenDSS generators, `model={HubModel.model}`; by default "
              f"`vminpu={HubModel.vminpu}` (OpenDSS's default: below it a generator falls back "
              "to a constant impedance). `--hub-vminpu` changes it. Evidence, measured by this "
              "command:", ""]  # fmt: skip
    lines += [*_vminpu_evidence(), ""]
    lines += ["### Droop reading", "", "From `docs/droop.md` (its reproduction sections):", ""]
    lines += _sections(root / "docs" / "droop.md", "Reproducing Tables", limit=120)
    lines += ["", "### Allocation formula (v2gctl.fleet.allocation)", "", "```text"]
    lines += [_doc("v2gctl.fleet.allocation"), "```", ""]
    lines += ["### RL policies (policies/)", ""]
    policies = sorted((root / "policies").glob("*.json")) if (root / "policies").is_dir() else []
    for path in policies:
        lines += [f"`{path.name}`:", "", "```json", *_read(path, 40), "```", ""]
    if not policies:
        lines += ["No policy metadata is shipped: the RL rows are not run (see above).", ""]
    lines += _sections(root / "policies" / "README.md", "metadata", "shipped", limit=40)
    return [*lines, ""]


def render(results: dict[tuple[str, str], Comparison], root: Path) -> str:
    from v2gctl.run_files import versions

    v = versions()
    head = [
        "# Reproduction record: the paper's Tables I and II, and ours",
        "",
        f"Generated by `{COMMAND}` (do not edit by hand; rerun it). Scenario defaults: IEEE "
        "34-bus feeder, regulator taps at neutral, hubs 500 kW / 400 kvar, seed 0. Versions: "
        + ", ".join(f"{k} {v[k]}" for k in sorted(v))
        + ".",
        "",
        "Controllers are matched to the paper's rows by family: `none` is the baseline, "
        "`droop` and its variants (`droop-coord`) are the droop rows, `sac` the RL rows. The "
        "paper's multi-hub rows assume sufficient EV capacity at each hub: they are compared "
        "with our runs with EV constraints off.",
        "",
    ]
    notes = []
    for (table, profile), comparison in sorted(results.items()):
        hubs = ",".join(HUB_SETS[table])
        notes += [f"- Table {table} (hubs {hubs}), {profile}: {n}" for n in comparison.notes]
    if notes:
        head += ["Notes from the runs (each controller's gap to the oracle):", "", *notes, ""]
    body = tables_section(results) + extra_rows_section(results) + calibration_section(root)
    return "\n".join(head + body).rstrip() + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=COMMAND, description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=DEFAULT_OUTPUT)
    parser.add_argument("--check", action="store_true", help="exit 1 if the file would change")
    parser.add_argument("--controllers", help="comma-separated (default: all that load)")
    args = parser.parse_args(argv)
    names = [n for n in args.controllers.split(",") if n] if args.controllers else None
    text = render(run_all(names), Path.cwd())
    if args.check:
        current = args.output.read_text(encoding="utf-8") if args.output.is_file() else ""
        return 0 if current == text else 1
    from v2gctl.outputs import atomic_write_text

    atomic_write_text(args.output, text)
    print(args.output)
    return 0


__all__ = ["main", "render", "run_all"]

if __name__ == "__main__":
    sys.exit(main())
