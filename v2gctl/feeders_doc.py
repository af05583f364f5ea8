"""Regenerate ``docs/feeders.md``: the controllers on the IEEE 123- and 8500-node feeders.

Run ``python -m v2gctl.feeders_doc`` (``--output PATH`` to write elsewhere, ``--feeders
ieee123`` for one). For each feeder it sites its hubs with ``auto:N`` (:mod:`v2gctl.siting`;
IEEE 34 keeps the paper's five hubs), runs every controller of :data:`STUDIES` and the shared
SAC policy with and without EV constraints on both shipped days
(scaled where the feeder's nominal load asks for it), taps held as in the paper, and writes the
day's figures over all nodes and over the primary nodes alone; on the feeders of
:data:`SITING_SCALES` it also runs ``auto:N`` against random placements
(:mod:`v2gctl.siting_vs_random`). Minutes on two cores (the
8500-node days dominate); the output holds no timings, so it changes only with a number.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from v2gctl.comparison import ComparisonRow, ev_label, run_comparison
from v2gctl.metrics import day_summary, metric_node_indices
from v2gctl.simulation import Scenario, day_profile, site_scenario_hubs

DEFAULT_OUTPUT = Path("docs/feeders.md")
COMMAND = "python -m v2gctl.feeders_doc"
PROFILES = ("mild", "aggressive")


#: A row run with controller options, beside the comparison's: (label, controller, options).
OptionRow = tuple[str, str, tuple[tuple[str, str], ...]]
#: The shared-weights SAC policy (trained on IEEE 123, auto:8, no EV): zero-shot elsewhere.
SHARED_POLICY: OptionRow = ("sac policy=shared", "sac", (("policy", "shared"),))


@dataclass(frozen=True)
class FeederStudy:
    """One feeder's rows: hubs (N of ``auto:N``, or the buses), load scale, controllers, rows
    run with options, and why any is left out."""

    feeder: str
    hubs: int | tuple[str, ...]
    load_scale: float
    controllers: tuple[str, ...]
    left_out: str = ""
    option_rows: tuple[OptionRow, ...] = (SHARED_POLICY,)
    title: str = ""


#: Feeders whose ``auto:N`` is also compared with random placements, at these load scales.
SITING_SCALES = {"ieee123": (1.0, 1.4)}

STUDIES = {
    "ieee123": FeederStudy("ieee123", 8, 1.0, ("none", "droop", "droop-coord", "oracle", "mpc")),
    "ieee8500": FeederStudy(
        "ieee8500",
        20,
        0.4,
        ("none", "droop", "droop-coord"),
        "oracle and mpc: one LP per hour over 8531 nodes and 20 hubs, each re-linearised by a "
        "solve per hub, is far slower here than the other rows together (mpc re-plans the rest "
        "of the day every hour with the same planner); run them with `v2gctl compare --feeder "
        "ieee8500 --load-scale 0.4 --hubs auto:20 --controllers oracle,mpc`",
    ),
    "ieee34": FeederStudy(
        "ieee34",
        ("890", "844", "832", "830", "860"),
        1.0,
        ("none", "droop", "droop-coord", "oracle", "sac"),
        title="ieee34 (zero-shot: the shared policy on the paper's five hubs)",
    ),
}


def _figures(summary: dict) -> str:
    return (
        f"{summary['mean']:.3f} · {summary['min']:.3f} · {summary['max']:.3f} · "
        f"{summary['violation_hours']} h"
    )


def _row(label: str, row: ComparisonRow, primary: np.ndarray) -> str:
    if not row.ok:
        return f"| {label} | failed: {row.error} | | | |"
    assert row.result is not None
    v, names = row.result.voltage_matrix, row.result.node_names
    on_primary = day_summary(v[:, primary], [names[i] for i in primary])
    s = row.summary
    return (
        f"| {label} | {_figures(s)} | {_figures(on_primary)} | "
        f"{on_primary['node_min_pu']:.3f} ({on_primary['worst_bus']}) | "
        f"{s['energy_discharged_kwh']:.0f} |"
    )


def study_section(study: FeederStudy) -> list[str]:
    """Markdown for one feeder: the siting line and a table per day."""
    from v2gctl.engine import FeederEngine
    from v2gctl.resources import resolve_feeder

    engine = FeederEngine(resolve_feeder(study.feeder))
    kv = engine.node_base_kv_ll()
    primary = metric_node_indices("primary", kv)
    lines = [f"## {study.title or study.feeder}", ""]
    sited = isinstance(study.hubs, int)
    for profile in PROFILES:
        base = Scenario(
            feeder=study.feeder,
            profile=profile,
            hubs=(f"auto:{study.hubs}",) if sited else study.hubs,
            load_scale=study.load_scale,
        )
        scenario, siting = site_scenario_hubs(base)
        comparison = run_comparison(scenario, list(study.controllers))
        rows = [(r.label, r) for r in comparison.rows]
        for label, controller, options in study.option_rows:
            extra = run_comparison(scenario, [controller], options={controller: dict(options)})
            rows += [(f"{label} ({ev_label(r.ev_constraints)})", r) for r in extra.rows]
        rows.sort(key=lambda pair: pair[1].ev_constraints)  # stable: no-EV rows first
        peak = max(day_profile(scenario).load_multiplier)
        if siting is not None:
            hubs = (
                f"Hubs `auto:{study.hubs}`: {', '.join(siting.buses)} (of {siting.candidates} "
                "three-phase primary buses; minimum electrical distance "
                f"{siting.min_distance:g})."
            )
        else:
            hubs = f"Hubs {', '.join(scenario.hubs)}."
        lines += [
            f"### {profile} day × {study.load_scale:g} (peak λ {peak:g})",
            "",
            hubs,
            "",
            f"| run | all {len(kv)} nodes: mean · min · max · h | primary {len(primary)} nodes: "
            "mean · min · max · h | primary node min (bus) | V2G discharged kWh |",
            "|---|---|---|---|---|",
            *(_row(label, r, primary) for label, r in rows),
            "",
        ]
    if study.left_out:
        lines += [f"Left out: {study.left_out}.", ""]
    return lines


def siting_section(feeder: str, load_scales: tuple[float, ...]) -> list[str]:
    """Markdown: ``auto:N`` against random placements with droop, no EV limits (issue 16)."""
    import tempfile

    from v2gctl.siting_vs_random import SitingSetup, compare_with_random

    study = STUDIES[feeder]
    setup = SitingSetup(feeder, study.hubs, profiles=PROFILES)
    days = []
    for scale in load_scales:
        with tempfile.TemporaryDirectory(prefix="siting-vs-random-") as folder:
            days += compare_with_random(replace(setup, load_scale=scale), Path(folder))
    lines = [
        f"### `auto:{setup.count}` against {setup.draws} random placements",
        "",
        f"{setup.draws} placements of {setup.count} hubs drawn uniformly from the same "
        f"candidates (`siting.random_placements`, seed 0), each day with {setup.controller} "
        "and no EV limits; `python benchmarks/siting_vs_random.py [--load-scale X]` prints "
        "the same sweep. Figures: auto · random median (random range).",
        "",
        "| day | auto buses | violation h | random with more h / equal | mean | min | node min |",
        "|---|---|---|---|---|---|---|",
    ]
    for day in days:
        cells = [
            f"{day.sited[k]:{fmt}} · {day.median(k):{fmt}} "
            f"({min(day.random[k]):{fmt}}-{max(day.random[k]):{fmt}})"
            for k, fmt in (("violation_hours", ".0f"), ("mean", ".4f"), ("min", ".4f"),
                           ("node_min_pu", ".3f"))
        ]  # fmt: skip
        lines.append(
            f"| {day.profile} × {day.load_scale:g} | {', '.join(day.buses)} | {cells[0]} | "
            f"{day.fewer_hours_than()} / {day.equal_hours()} | {' | '.join(cells[1:])} |"
        )
    return [*lines, ""]


def render(feeders: list[str]) -> str:
    lines = [
        "# Beyond IEEE 34: the 123- and 8500-node feeders",
        "",
        f"Generated by `{COMMAND}`; do not edit by hand.",
        "",
        "Each day: the shipped profile times the feeder's load scale, hubs of 500 kW / 400 kvar "
        "sited by `--hubs auto:N` (IEEE 34: the paper's five hubs), regulator taps and capacitor "
        "controls held (the paper's setup), the default fleet where EV-constrained. Figures are "
        "the paper's four (Mean, Min and Max of the hourly mean voltage, hours with the mean "
        "below 0.95 pu) over all nodes (`--metric-nodes all`, the default) and over the primary "
        "nodes (`--metric-nodes primary`, base >= 1 kV). The IEEE 8500 day is scaled by 0.4: its "
        "nominal load is 10x IEEE 34's, and at the unscaled peaks (λ 1.5 and 3.0) the feeder "
        "collapses (see `feeders/ieee8500/README.md`). `sac policy=shared` is one shared-weights "
        "SAC policy (`policies/shared-ieee123-auto8.json`, docs/shared-policy.md) trained on IEEE"
        " 123 without EV on eight buses of an earlier siting (its metadata's `hubs`): every row "
        "of it here is on hubs it was not trained on.",
        "",
    ]
    for name in feeders:
        lines += study_section(STUDIES[name])
        if name in SITING_SCALES:
            lines += siting_section(name, SITING_SCALES[name])
    return "\n".join(lines).rstrip() + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=DEFAULT_OUTPUT)
    parser.add_argument("--feeders", default=",".join(STUDIES))
    args = parser.parse_args(argv)
    names = [n.strip() for n in args.feeders.split(",")]
    unknown = [n for n in names if n not in STUDIES]
    if unknown:
        print(
            f"v2gctl: error: unknown feeder(s) {', '.join(unknown)}; valid: {', '.join(STUDIES)}",
            file=sys.stderr,
        )
        return 2
    args.output.write_text(render(names), encoding="utf-8")
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
