"""Controllers side by side: every controller with and without EV constraints, one scenario.

All rows share the scenario and the seed; one :class:`~v2gctl.simulation.DaySimulator` (one
feeder engine) serves every controller of an EV setting. A controller or plugin that fails -
does not load, needs a policy that is not trained, breaks the solver - becomes an error row,
and the EV-constrained half becomes error rows when the fleet model cannot be built: the rest
of the comparison still runs. Where the scenario is the paper's, each row carries the
published row (:mod:`v2gctl.paper`) and the difference.

Saved to a folder as ``<controller>-<ev|noev>-hourly.csv`` / ``-voltages.csv`` /
``-summary.json`` per run (:func:`v2gctl.run_files.write_day`) and ``compare.json``.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from v2gctl.errors import ConfigError, SolveError
from v2gctl.paper import PaperRow, difference, is_paper_scenario, paper_row_for
from v2gctl.simulation import DayResult, DaySimulator, Scenario

COMPARE_FILE = "compare.json"
#: Order of the paper's tables: baseline, RL, droop; other controllers follow by name.
PAPER_ORDER = ("none", "sac", "droop")
#: Summary keys of the battery columns (written by the fleet's supply; absent without EVs).
BATTERY_KEYS = ("energy_discharged_kwh", "end_mean_soc", "soh_loss")
_LABELS = {"none": "Baseline", "sac": "RL", "droop": "Droop"}


@dataclass
class ComparisonRow:
    """One controller under one EV setting: its summary, or why it has none."""

    controller: str
    ev_constraints: bool
    summary: dict[str, Any] | None
    error: str = ""
    paper: PaperRow | None = None
    difference: dict[str, float] | None = None
    #: File-name prefix of the run's files in the output folder.
    prefix: str = ""
    seconds: float = 0.0
    result: DayResult | None = field(default=None, repr=False)

    @property
    def ok(self) -> bool:
        return self.summary is not None

    @property
    def label(self) -> str:
        """The row's name in the paper's style: ``Droop (no EV)``, ``RL (EV-constr.)``."""
        name = _LABELS.get(self.controller, self.controller)
        return f"{name} ({ev_label(self.ev_constraints)})"

    def as_dict(self) -> dict[str, Any]:
        return {
            "controller": self.controller,
            "ev_constraints": self.ev_constraints,
            "label": self.label,
            "summary": self.summary,
            "error": self.error,
            "paper": self.paper.as_dict() if self.paper else None,
            "difference": self.difference,
            "prefix": self.prefix,
        }  # no wall time: the same command gives byte-identical files (it goes to stderr)


@dataclass
class Comparison:
    """The rows of one comparison and the notes a reader needs (skipped controllers...)."""

    scenario: Scenario
    rows: list[ComparisonRow]
    notes: list[str] = field(default_factory=list)

    @property
    def paper_scenario(self) -> bool:
        return is_paper_scenario(dataclasses.replace(self.scenario, ev_constraints=False))

    def as_dict(self) -> dict[str, Any]:
        scenario = self.scenario.as_dict()
        scenario.pop("ev_constraints", None)
        return {
            "scenario": scenario,
            "paper_scenario": self.paper_scenario,
            "rows": [r.as_dict() for r in self.rows],
            "notes": list(self.notes),
        }


def ev_label(ev_constraints: bool) -> str:
    """The paper's suffix of a row's name: ``EV-constr.`` or ``no EV``."""
    return "EV-constr." if ev_constraints else "no EV"


def battery_figure(summary: Mapping[str, Any], key: str) -> float | None:
    """A battery column's value from a summary (``None`` when the run has no fleet)."""
    value = summary.get(key)
    return None if value is None else float(value)


def default_controllers() -> tuple[list[str], list[str]]:
    """Every registered controller that loads (paper order first), and notes on the others."""
    from v2gctl.controllers.registry import describe_all

    names, notes = [], []
    for info in describe_all():
        if info.loads:
            names.append(info.name)
        else:
            notes.append(f"controller {info.name!r} skipped: {info.error}")
    return order_controllers(names), notes


def order_controllers(names: Sequence[str]) -> list[str]:
    def key(name: str) -> tuple[int, str]:
        family = name.split("-")[0]
        rank = PAPER_ORDER.index(family) if family in PAPER_ORDER else len(PAPER_ORDER)
        return rank, name

    return sorted(dict.fromkeys(names), key=key)


def parse_controllers(text: str | None) -> list[str] | None:
    """``--controllers a,b`` as a list (``None``: every registered controller that loads)."""
    if text is None:
        return None
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise ConfigError(f"--controllers {text!r} names no controller; give e.g. none,droop")
    return list(dict.fromkeys(names))


def check_names(names: Sequence[str]) -> None:
    """Fail fast on a misspelt controller (a typo is not a plugin failure).

    A ``module:Class`` that is malformed or not installed is a typo too; one whose import
    breaks is the plugin's failure, shown on its own rows.
    """
    import contextlib

    from v2gctl.controllers.registry import available, load
    from v2gctl.errors import PluginError

    known = available()
    for name in names:
        if ":" in name:
            with contextlib.suppress(PluginError):
                load(name)
        elif name not in known:
            load(name)  # raises the registry's ConfigError with a did-you-mean


def run_comparison(
    scenario: Scenario,
    controllers: Sequence[str] | None = None,
    *,
    ev_settings: Sequence[bool] = (False, True),
    options: Mapping[str, Mapping[str, str]] | None = None,
    progress: Callable[[ComparisonRow], None] | None = None,
) -> Comparison:
    """Run ``controllers`` (default: all that load) under each EV setting on ``scenario``.

    ``options`` maps a controller name to its ``KEY=VALUE`` options. Errors that concern the
    whole scenario (a bad bus, feeder or profile) are raised; a failing controller or fleet
    model becomes an error row.
    """
    notes: list[str] = []
    if controllers is None:
        controllers, notes = default_controllers()
    check_names(controllers)
    from v2gctl.optimal.plan import sharing_planning

    with sharing_planning():  # the oracle and mpc rows of an EV setting: one engine
        rows = _run_rows(scenario, controllers, ev_settings, options, progress, notes)
    notes.extend(reference_gaps(rows))
    return Comparison(scenario, rows, notes)


def _run_rows(
    scenario: Scenario,
    controllers: Sequence[str],
    ev_settings: Sequence[bool],
    options: Mapping[str, Mapping[str, str]] | None,
    progress: Callable[[ComparisonRow], None] | None,
    notes: list[str],
) -> list[ComparisonRow]:
    """Every controller under each EV setting (:func:`run_comparison`)."""
    rows: list[ComparisonRow] = []
    for ev in ev_settings:
        case = dataclasses.replace(scenario, ev_constraints=bool(ev))
        sim: DaySimulator | None = None
        setup_error = ""
        try:
            sim = DaySimulator(case)
        except Exception as exc:
            if not ev:
                raise
            setup_error = f"EV-constrained runs need the fleet model: {_describe(exc)}"
            notes.append(setup_error)
        for name in controllers:
            row = ComparisonRow(name, bool(ev), None, prefix=run_prefix(name, bool(ev)))
            row.paper = paper_row_for(case, name)
            start = time.perf_counter()
            if sim is None:
                row.error = setup_error
            else:
                try:
                    ctrl = sim.make_controller(name, (options or {}).get(name))
                    row.result = sim.run(ctrl, name=name)
                    row.summary = row.result.summary
                except Exception as exc:
                    row.error = _describe(exc)
                    if isinstance(exc, SolveError):
                        sim = DaySimulator(case)  # a failed solve may leave the engine unusable
            row.seconds = time.perf_counter() - start
            if row.ok and row.paper is not None:
                row.difference = difference(row.summary, row.paper)
            rows.append(row)
            if progress:
                progress(row)
    return rows


# -- the oracle as the best possible row (v2gctl.controllers.oracle, docs/oracle.md) -------
#: The controller every other row is measured against, where it ran.
REFERENCE = "oracle"


def reference_gaps(rows: Sequence[ComparisonRow]) -> list[str]:
    """One note per row: its gap to the oracle's row of the same EV setting.

    The oracle is the best possible row: the fewest violation hours (a lower bound on them)
    and the highest Min, so "upper bound" would be wrong for half its figures.
    """
    notes = []
    for ev in (False, True):
        ref = next((r for r in rows if r.controller == REFERENCE and r.ev_constraints == ev), None)
        if ref is None or ref.summary is None:
            continue
        best = ref.summary
        for row in rows:
            if row.ev_constraints != ev or row.summary is None or row is ref:
                continue
            s = row.summary
            notes.append(
                f"{row.label}: {s['violation_hours'] - best['violation_hours']:+d} violation h, "
                f"Min {signed(s['min'] - best['min'], 4)} pu vs the oracle (best possible: "
                f"{best['violation_hours']} h, Min {best['min']:.4f})"
            )
    return notes


def signed(value: float, digits: int) -> str:
    """``value`` with its sign at ``digits`` decimals, never ``-0.0000`` (a rounded zero)."""
    return f"{round(float(value), digits) + 0.0:+.{digits}f}"


def run_prefix(controller: str, ev_constraints: bool) -> str:
    from v2gctl.outputs import slug

    return f"{slug(controller, 'ev' if ev_constraints else 'noev')}-"


def _describe(exc: BaseException) -> str:
    text = str(exc).splitlines()[0] if str(exc) else ""
    return f"{type(exc).__name__}: {text}" if not hasattr(exc, "exit_code") else text


def save_comparison(comparison: Comparison, folder: Path) -> Path:
    """Write every run's files and ``compare.json`` into ``folder``; the JSON file's path."""
    from v2gctl.outputs import write_json
    from v2gctl.run_files import versions, write_day

    for row in comparison.rows:
        if row.result is not None:
            write_day(row.result, folder, prefix=row.prefix)
    path = folder / COMPARE_FILE
    write_json(path, {**comparison.as_dict(), "versions": versions()})
    return path


@dataclass
class SavedRun:
    """A run read back from a comparison folder (for :mod:`v2gctl.report`)."""

    row: dict[str, Any]
    hourly: Any
    voltages: Any


def read_comparison(folder: Path) -> tuple[dict[str, Any], list[SavedRun]]:
    """``compare.json`` and the runs that succeeded, in the order of the comparison (a
    succeeded run's missing or damaged file is a ConfigError naming it)."""
    path = Path(folder) / COMPARE_FILE
    if not path.is_file():
        raise ConfigError(f"{folder} holds no {COMPARE_FILE}: run `v2gctl compare --output DIR`")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path} is not valid JSON ({exc})") from None
    from v2gctl.run_files import read_day_tables

    if not isinstance(data, dict) or not isinstance(data.get("rows", []), list):
        raise ConfigError(f"{path} is not a comparison (no list of rows)")
    n_hubs = len(data.get("scenario", {}).get("hubs", [])) or None
    runs = []
    for row in data.get("rows", []):
        if row.get("summary") is None:
            continue  # a failed run has no files
        hourly, voltages = read_day_tables(Path(folder), row["prefix"], n_hubs)
        runs.append(SavedRun(row, hourly, voltages))
    return data, runs


def comparison_frame(comparison: Comparison | Mapping[str, Any]) -> Any:
    """One flat table row per comparison row (``--format csv``, the report's tables)."""
    import pandas as pd

    rows = (
        comparison.as_dict()["rows"] if isinstance(comparison, Comparison) else comparison["rows"]
    )
    flat = []
    for row in rows:
        summary = row.get("summary") or {}
        record: dict[str, Any] = {
            "controller": row["controller"],
            "ev_constraints": row["ev_constraints"],
            "label": row["label"],
            "error": row["error"],
        }
        record.update({k: v for k, v in summary.items() if not isinstance(v, (dict, list))})
        for key in BATTERY_KEYS:
            record.setdefault(key, battery_figure(summary, key) if summary else None)
        paper = row.get("paper") or {}
        diff = row.get("difference") or {}
        for key in ("mean", "min", "max", "violation_hours"):
            record[f"paper_{key}"] = paper.get(key)
            record[f"diff_{key}"] = diff.get(key)
        record["paper_row"] = f"Table {paper['table']}: {paper['row']}" if paper else ""
        flat.append(record)
    return pd.DataFrame(flat)
