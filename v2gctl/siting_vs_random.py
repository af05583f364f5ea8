"""``--hubs auto:N`` against random placements of N hubs on the same candidates, as one sweep.

The yardstick of :mod:`v2gctl.siting` (issue 16: ``auto:8`` on IEEE 123 against the median of
20 random placements, droop). It writes a sweep grid, ``FOLDER/siting-vs-random.toml``, whose
hub sets are ``auto:N`` and ``draws`` random placements (:func:`random_placements`, seed 0),
runs it as ``v2gctl sweep --grid FOLDER/siting-vs-random.toml --output FOLDER`` would (the
sweep sites ``auto:N`` once per profile), and returns each day's figures of the sited placement
beside the random ones' and a verdict (:func:`verdict`: beats, ties or loses against their
median). A tie with violation hours left is checked by :func:`one_swap_search`: every placement
that swaps one of auto's buses for another candidate, run the same way, shows whether a nearby
placement does better. ``benchmarks/siting_vs_random.py`` prints it, ``docs/feeders.md``
(:mod:`v2gctl.feeders_doc`) tabulates it.
"""

from __future__ import annotations

import json
import statistics
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

GRID_FILE = "siting-vs-random.toml"
#: The day figures compared (summary keys).
FIGURES = ("violation_hours", "mean", "min", "node_min_pu")


@dataclass(frozen=True)
class SitingDay:
    """One day's comparison: the sited placement's figures and the random placements'."""

    profile: str
    load_scale: float
    buses: tuple[str, ...]
    sited: dict[str, float]
    random: dict[str, tuple[float, ...]]

    def median(self, figure: str) -> float:
        return statistics.median(self.random[figure])

    def fewer_hours_than(self) -> int:
        """How many random placements leave more violation hours than ``auto:N``."""
        return sum(h > self.sited["violation_hours"] for h in self.random["violation_hours"])

    def equal_hours(self) -> int:
        return sum(h == self.sited["violation_hours"] for h in self.random["violation_hours"])

    def verdict(self) -> str:
        return verdict(self.sited["violation_hours"], self.median("violation_hours"))


#: What :func:`verdict` says of the sited placement against the random median.
VERDICTS = ("beats", "ties", "loses")


def verdict(sited_hours: float, random_median: float) -> str:
    """``beats`` (fewer violation hours than the random median), ``ties`` or ``loses``: the
    issue's criterion, on one day."""
    if sited_hours < random_median:
        return VERDICTS[0]
    return VERDICTS[1] if sited_hours == random_median else VERDICTS[2]


@dataclass(frozen=True)
class SwapResult:
    """The best of the placements one swap away from the sited one (fewest violation hours,
    then the highest Min; the sited placement itself when none does better)."""

    tried: int
    buses: tuple[str, ...]
    violation_hours: float
    #: ``(removed, added)``, or ``None`` when no swap beat the sited placement.
    swap: tuple[str, str] | None


@dataclass(frozen=True)
class SitingSetup:
    """What is compared: the feeder, N, the number of random draws and the day's settings."""

    feeder: str = "ieee123"
    count: int = 8
    draws: int = 20
    controller: str = "droop"
    profiles: tuple[str, ...] = ("mild", "aggressive")
    load_scale: float = 1.0
    ev_constraints: bool = False


def grid_text(setup: SitingSetup, placements: Sequence[Sequence[str]] | None = None) -> str:
    """The TOML grid: ``auto:N`` and the random placements as hub sets (JSON arrays are TOML);
    with ``placements``, those hub sets alone (on the setup's profiles)."""
    from v2gctl.resources import resolve_feeder
    from v2gctl.siting import random_placements

    if placements is None:
        drawn = random_placements(resolve_feeder(setup.feeder), setup.count, setup.draws)
        hubs = [f"auto:{setup.count}", *(",".join(p) for p in drawn)]
        what = f"auto:{setup.count} against {setup.draws} random placements (seed 0)"
    else:
        hubs = [",".join(p) for p in placements]
        what = f"{len(hubs)} placements of {setup.count} hubs"
    return "\n".join(
        [
            f"# {what}; written by v2gctl.siting_vs_random",
            "[grid]",
            f"profiles = {json.dumps(list(setup.profiles))}",
            "hubs = [",
            *(f"  {json.dumps(h)}," for h in hubs),
            "]",
            f"controllers = {json.dumps([setup.controller])}",
            f"ev_constraints = {json.dumps([setup.ev_constraints])}",
            f"load_scale = [{setup.load_scale!r}]",
            "[scenario]",
            f"feeder = {json.dumps(setup.feeder)}",
            "",
        ]
    )


def _run_grid(text: str, folder: Path, workers: int | None) -> tuple[Any, Any]:
    """Write the grid ``text`` into ``folder``, sweep it there; the grid and its tidy rows."""
    from v2gctl.errors import V2GError
    from v2gctl.sweep.executors import make_executor
    from v2gctl.sweep.grid import load_grid, validate_grid
    from v2gctl.sweep.runner import run_sweep

    folder.mkdir(parents=True, exist_ok=True)
    path = folder / GRID_FILE
    path.write_text(text, encoding="utf-8")
    grid = load_grid(path)
    validate_grid(grid)
    outcome = run_sweep(grid.tasks(), folder, make_executor("local", workers), grid=grid.as_dict())
    frame = outcome.frame
    failed = frame[frame["status"] != "ok"]
    if len(failed):
        raise V2GError(f"siting vs random: failed tasks: {failed['error'].tolist()}")
    return grid, frame


def compare_with_random(
    setup: SitingSetup, folder: Path, workers: int | None = None
) -> list[SitingDay]:
    """Run the grid of ``setup`` in ``folder`` and return one :class:`SitingDay` per profile."""
    grid, frame = _run_grid(grid_text(setup), folder, workers)
    days = []
    for profile in grid.profiles:
        rows = frame[frame["profile"] == profile]
        sited = rows[rows["hub_siting"] != ""].iloc[0]
        rand = rows[rows["hub_siting"] == ""]
        days.append(
            SitingDay(
                profile,
                setup.load_scale,
                tuple(str(sited["hubs"]).split(",")),
                {k: float(sited[k]) for k in FIGURES},
                {k: tuple(rand[k].astype(float)) for k in FIGURES},
            )
        )
    return days


def one_swap_search(
    setup: SitingSetup, day: SitingDay, folder: Path, workers: int | None = None
) -> SwapResult:
    """Run every placement that replaces one of ``day``'s sited buses by another candidate
    (N x (candidates - N) days, on the day's profile and load scale) and return the best."""
    from dataclasses import replace

    from v2gctl.engine import FeederEngine
    from v2gctl.resources import resolve_feeder
    from v2gctl.siting import candidate_buses

    others = [
        b
        for b in candidate_buses(FeederEngine(resolve_feeder(setup.feeder), regulators=False))
        if b not in day.buses
    ]
    swaps = [(old, new) for old in day.buses for new in others]
    placements = [tuple(new if b == old else b for b in day.buses) for old, new in swaps]
    case = replace(setup, profiles=(day.profile,), load_scale=day.load_scale)
    _, frame = _run_grid(grid_text(case, placements), folder, workers)
    by_hubs = {str(row["hubs"]): row for _, row in frame.iterrows()}
    best = (day.sited["violation_hours"], -day.sited["min"])
    found = SwapResult(len(swaps), day.buses, day.sited["violation_hours"], None)
    for swap, buses in zip(swaps, placements, strict=True):
        row = by_hubs[",".join(buses)]
        score = (float(row["violation_hours"]), -float(row["min"]))
        if score < best:
            best = score
            found = SwapResult(len(swaps), buses, score[0], swap)
    return found


def describe(setup: SitingSetup, day: SitingDay) -> Sequence[str]:
    """The comparison as printed lines (what ``benchmarks/siting_vs_random.py`` shows)."""
    lines = [
        f"{setup.feeder} {day.profile} x{day.load_scale:g}, {setup.controller}, "
        f"EV {'on' if setup.ev_constraints else 'off'}: auto:{setup.count} = {','.join(day.buses)}"
    ]
    for key in FIGURES:
        values = day.random[key]
        lines.append(
            f"  {key:16s} auto {day.sited[key]:<9g} random median {day.median(key):<9g} "
            f"range {min(values):g} to {max(values):g}"
        )
    lines.append(
        f"  violation hours: auto fewer than {day.fewer_hours_than()} of "
        f"{len(day.random['violation_hours'])} random, equal to {day.equal_hours()}; "
        f"auto {day.verdict()} the median"
    )
    return lines
