"""Regenerate ``docs/feeders.md``: the controllers on the IEEE 123- and 8500-node feeders.

Run ``python -m v2gctl.feeders_doc`` (``--output PATH`` to write elsewhere, ``--feeders
ieee123`` for one, ``--workers 2`` for two processes, ``--folder DIR`` for the day cache). For
each feeder it sites its hubs with ``auto:N`` (:mod:`v2gctl.siting`; IEEE 34 keeps the paper's
five hubs), runs every controller of :data:`STUDIES` and the shared SAC policy with and without
EV constraints on both shipped days (scaled where the feeder's nominal load asks for it), taps
held as in the paper, and writes the day's figures over all nodes and over the primary nodes
alone; on the feeders of :data:`SITING_SCALES` it also runs ``auto:N`` against random
placements (:mod:`v2gctl.siting_vs_random`) and states a verdict per day. Every day goes
through :mod:`v2gctl.day_rows`: kept in ``v2gctl-runs/feeders-doc/``, rerun only when its
inputs or the code that computes it change. From nothing, about an hour of CPU (the oracle's
IEEE 8500 days dominate); with every day kept, a few minutes (siting, the random placements).
The output holds no timings, so it changes only with a number.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from v2gctl.comparison import ComparisonRow, ev_label
from v2gctl.day_rows import DayTask, check_workers, run_rows
from v2gctl.metrics import day_summary, metric_node_indices
from v2gctl.simulation import Scenario, day_profile, site_scenario_hubs

DEFAULT_OUTPUT = Path("docs/feeders.md")
#: Where finished days are kept between runs (:mod:`v2gctl.day_rows`).
DEFAULT_FOLDER = Path("v2gctl-runs/feeders-doc")
COMMAND = "python -m v2gctl.feeders_doc"
PROFILES = ("mild", "aggressive")


#: A row run with controller options, beside the comparison's: (label, controller, options).
OptionRow = tuple[str, str, tuple[tuple[str, str], ...]]
#: The shared-weights SAC policy (trained on IEEE 123, auto:8, no EV): zero-shot elsewhere.
SHARED_POLICY: OptionRow = ("sac policy=shared", "sac", (("policy", "shared"),))


@dataclass(frozen=True)
class FeederStudy:
    """One feeder's rows: hubs (N of ``auto:N``, or the buses), load scale, controllers, rows
    run with options, rows not run, and why any is left out."""

    feeder: str
    hubs: int | tuple[str, ...]
    load_scale: float
    controllers: tuple[str, ...]
    left_out: str = ""
    #: (controller, EV-constrained) rows not run (the reason is in ``left_out``).
    skipped: tuple[tuple[str, bool], ...] = ()
    option_rows: tuple[OptionRow, ...] = (SHARED_POLICY,)
    title: str = ""


#: Feeders whose ``auto:N`` is also compared with random placements, at these load scales.
SITING_SCALES = {"ieee123": (1.0, 1.4)}

STUDIES = {
    "ieee123": FeederStudy("ieee123", 8, 1.0, ("none", "droop", "droop-coord", "oracle", "mpc")),
    "ieee8500": FeederStudy("ieee8500", 20, 0.4, ("none", "droop", "droop-coord", "oracle", "mpc")),
    "ieee34": FeederStudy(
        "ieee34",
        ("890", "844", "832", "830", "860"),
        1.0,
        ("none", "droop", "droop-coord", "oracle", "sac"),
        title="ieee34 (zero-shot: the shared policy on the paper's five hubs)",
    ),
}


def _figures(figures: dict) -> str:
    return (
        f"{figures['mean']:.3f} · {figures['min']:.3f} · {figures['max']:.3f} · "
        f"{figures['violation_hours']} h"
    )


def _plain(value: Any) -> Any:
    """A numpy scalar as the Python number JSON writes."""
    return value.item() if isinstance(value, np.generic) else value


def day_figures(result: Any, base_kv: np.ndarray) -> dict[str, Any]:
    """What a row shows of a finished day: the paper's four figures over all nodes and over the
    primary nodes, the primary node minimum and its bus, the V2G energy (run in the workers of
    :func:`v2gctl.day_rows.run_rows`, kept in its cache)."""
    primary = metric_node_indices("primary", base_kv)
    v, names = result.voltage_matrix, result.node_names
    on_primary = day_summary(v[:, primary], [names[i] for i in primary])
    s = result.summary
    return {
        "all": {k: _plain(s[k]) for k in FOUR},
        "primary": {k: _plain(on_primary[k]) for k in (*FOUR, "node_min_pu", "worst_bus")},
        "energy_discharged_kwh": _plain(s["energy_discharged_kwh"]),
    }


#: Under a table with a failed row.
FAILED_NOTE = (
    "A failed row is a day stopped by its first solve error (the hour and λ above; the hub "
    f"setpoints are in the error of its record in `{DEFAULT_FOLDER}/rows.jsonl`)."
)
#: The paper's four figures of a day.
FOUR = ("mean", "min", "max", "violation_hours")


def _row(label: str, record: dict[str, Any]) -> str:
    if record["error"]:
        # A solve error names every hub's setpoint: the hour and λ say enough here.
        return f"| {label} | failed: {record['error'].split(' with hub setpoints')[0]} | | | |"
    f = record["figures"]
    p = f["primary"]
    return (
        f"| {label} | {_figures(f['all'])} | {_figures(p)} | "
        f"{p['node_min_pu']:.3f} ({p['worst_bus']}) | {f['energy_discharged_kwh']:.0f} |"
    )


@dataclass(frozen=True)
class StudyDay:
    """One day of a feeder's study: its sited scenario and its rows as (label, task)."""

    study: FeederStudy
    scenario: Scenario
    siting: Any
    rows: tuple[tuple[str, DayTask], ...]


def study_days(study: FeederStudy) -> list[StudyDay]:
    """The study's days with their hubs sited and their rows, no-EV rows first (each EV setting:
    the controllers, then the rows with options)."""
    days = []
    for profile in PROFILES:
        base = Scenario(
            feeder=study.feeder,
            profile=profile,
            hubs=(f"auto:{study.hubs}",) if isinstance(study.hubs, int) else study.hubs,
            load_scale=study.load_scale,
        )
        scenario, siting = site_scenario_hubs(base)
        rows = []
        for ev in (False, True):
            case = replace(scenario, ev_constraints=ev)
            for name in (c for c in study.controllers if (c, ev) not in study.skipped):
                rows.append((ComparisonRow(name, ev, None).label, DayTask(case, name)))
            for label, controller, options in study.option_rows:
                rows.append((f"{label} ({ev_label(ev)})", DayTask(case, controller, options)))
        days.append(StudyDay(study, scenario, siting, tuple(rows)))
    return days


def study_section(days: list[StudyDay], records: dict[DayTask, dict[str, Any]]) -> list[str]:
    """Markdown for one feeder: per day, the siting line and a table of its rows."""
    from v2gctl.engine import FeederEngine
    from v2gctl.resources import resolve_feeder

    study = days[0].study
    kv = FeederEngine(resolve_feeder(study.feeder)).node_base_kv_ll()
    primary = metric_node_indices("primary", kv)
    lines = [f"## {study.title or study.feeder}", ""]
    for day in days:
        peak = max(day_profile(day.scenario).load_multiplier)
        if day.siting is not None:
            hubs = (
                f"Hubs `auto:{study.hubs}`: {', '.join(day.siting.buses)} (of "
                f"{day.siting.candidates} three-phase primary buses; minimum electrical distance "
                f"{day.siting.min_distance:g})."
            )
        else:
            hubs = f"Hubs {', '.join(day.scenario.hubs)}."
        lines += [
            f"### {day.scenario.profile} day × {study.load_scale:g} (peak λ {peak:g})",
            "",
            hubs,
            "",
            f"| run | all {len(kv)} nodes: mean · min · max · h | primary {len(primary)} nodes: "
            "mean · min · max · h | primary node min (bus) | V2G discharged kWh |",
            "|---|---|---|---|---|",
            *(_row(label, records[task]) for label, task in day.rows),
            "",
        ]
    if any(records[task]["error"] for day in days for _, task in day.rows):
        lines += [FAILED_NOTE, ""]
    if study.left_out:
        lines += [f"Left out: {study.left_out}.", ""]
    return lines


def verdict_cell(day: Any, swap: Any = None) -> str:
    """The day's verdict against the random median, with the evidence for a tie: the best any
    random placement reached and, where hours are left, the best placement one swap away."""
    hours, median = day.sited["violation_hours"], day.median("violation_hours")
    word = day.verdict()
    if word != "ties":
        return f"{word} ({hours:.0f} vs {median:g} h)"
    if hours == 0:
        return "ties (0 h: none can do better)"
    text = f"ties ({hours:.0f} h; best random {min(day.random['violation_hours']):.0f} h"
    if swap is not None:
        text += f"; best of {swap.tried} one-swap placements {swap.violation_hours:.0f} h"
    return text + ")"


def siting_section(feeder: str, load_scales: tuple[float, ...], workers: int = 1) -> list[str]:
    """Markdown: ``auto:N`` against random placements with droop, no EV limits (issue 16), with
    a verdict per day against the random median."""
    import tempfile

    from v2gctl.siting_vs_random import SitingSetup, compare_with_random, one_swap_search

    study = STUDIES[feeder]
    setup = SitingSetup(feeder, study.hubs, profiles=PROFILES)
    days, cells = [], []
    for scale in load_scales:
        with tempfile.TemporaryDirectory(prefix="siting-vs-random-") as folder:
            found = compare_with_random(replace(setup, load_scale=scale), Path(folder), workers)
            for day in found:
                swap = None
                if day.verdict() == "ties" and day.sited["violation_hours"] > 0:
                    swap = one_swap_search(
                        setup, day, Path(folder) / f"one-swap-{day.profile}", workers
                    )
                cells.append(verdict_cell(day, swap))
            days += found
    lines = [
        f"### `auto:{setup.count}` against {setup.draws} random placements",
        "",
        f"{setup.draws} placements of {setup.count} hubs drawn uniformly from the same "
        f"candidates (`siting.random_placements`, seed 0), each day with {setup.controller} "
        "and no EV limits; `python benchmarks/siting_vs_random.py [--load-scale X]` prints "
        "the same sweep. Figures: auto · random median (random range). Verdict: auto's "
        "violation hours against the random median (the criterion of issue 16); for a tie with "
        "hours left, the best random placement and the best of every placement that swaps one "
        "of auto's buses for another candidate (`siting_vs_random.one_swap_search`).",
        "",
        "| day | auto buses | violation h | random with more h / equal | verdict | mean | min "
        "| node min |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for day, verdict in zip(days, cells, strict=True):
        figures = [
            f"{day.sited[k]:{fmt}} · {day.median(k):{fmt}} "
            f"({min(day.random[k]):{fmt}}-{max(day.random[k]):{fmt}})"
            for k, fmt in (("violation_hours", ".0f"), ("mean", ".4f"), ("min", ".4f"),
                           ("node_min_pu", ".3f"))
        ]  # fmt: skip
        lines.append(
            f"| {day.profile} × {day.load_scale:g} | {', '.join(day.buses)} | {figures[0]} | "
            f"{day.fewer_hours_than()} / {day.equal_hours()} | {verdict} | "
            f"{' | '.join(figures[1:])} |"
        )
    return [*lines, ""]


def render(feeders: list[str], folder: Path = DEFAULT_FOLDER, workers: int = 1) -> str:
    """The document; every day through the row cache in ``folder`` (see :mod:`v2gctl.day_rows`)."""
    days = {name: study_days(STUDIES[name]) for name in feeders}
    tasks = [task for name in feeders for day in days[name] for _, task in day.rows]
    done = dict(zip(tasks, run_rows(tasks, folder, day_figures, workers=workers), strict=True))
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
        lines += study_section(days[name], done)
        if name in SITING_SCALES:
            lines += siting_section(name, SITING_SCALES[name], workers)
    return "\n".join(lines).rstrip() + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=DEFAULT_OUTPUT)
    parser.add_argument("--feeders", default=",".join(STUDIES))
    parser.add_argument(
        "--folder", type=Path, default=DEFAULT_FOLDER, help="the cache of finished days"
    )
    parser.add_argument("--workers", default="1", help="processes (an IEEE 8500 day: ~1 GB)")
    args = parser.parse_args(argv)
    try:
        workers = check_workers(args.workers)
    except ValueError as exc:
        print(f"v2gctl: error: {exc}", file=sys.stderr)
        return 2
    names = [n.strip() for n in args.feeders.split(",")]
    unknown = [n for n in names if n not in STUDIES]
    if unknown:
        print(
            f"v2gctl: error: unknown feeder(s) {', '.join(unknown)}; valid: {', '.join(STUDIES)}",
            file=sys.stderr,
        )
        return 2
    text = render(names, args.folder, workers)
    args.output.write_text(text, encoding="utf-8")
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
