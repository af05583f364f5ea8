"""What ``v2gctl sweep`` shows people: a progress bar on stderr and the summary table."""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterator
from typing import Any

from v2gctl.sweep.results import varying_factors

#: Metrics shown as ``mean±half-width`` in the table (summary.csv has them all).
SHOWN = {"mean": "Mean", "min": "Min", "max": "Max", "violation_hours": "Viol. h"}
#: Short headers of the factor columns.
_HEADERS = {
    "controller": "ctrl",
    "ev_constraints": "EV",
    "load_scale": "load",
    "fleet_size": "EVs/hub",
}


@contextlib.contextmanager
def progress_bar() -> Iterator[tuple[Callable[[int, int], None], Callable[[dict], None]]]:
    """``(on_start, on_record)`` callbacks that drive a rich progress bar on stderr.

    Each failed task is printed above the bar with its error as it happens.
    """
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    progress = Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        TextColumn("{task.fields[failed]} failed"),
        console=Console(stderr=True),
    )
    state: dict[str, Any] = {"bar": None, "failed": 0}

    def on_start(to_run: int, skipped: int) -> None:
        note = f" ({skipped} finished earlier)" if skipped else ""
        state["bar"] = progress.add_task(f"sweep{note}", total=to_run, failed=0)

    def on_record(record: dict) -> None:
        if record["status"] != "ok":
            state["failed"] += 1
            progress.console.print(f"[red]failed[/red] {task_label(record)}: {record['error']}")
        progress.update(state["bar"], advance=1, failed=state["failed"])

    with progress:
        yield on_start, on_record


def task_label(record: dict) -> str:
    """A task in a few words: ``droop mild 890 EV seed 3``."""
    s = record["scenario"]
    parts = [record["controller"], str(s["profile"]).split("/")[-1], ",".join(s["hubs"])]
    parts.append("EV" if s["ev_constraints"] else "no EV")
    if record.get("fleet_size") is not None:
        parts.append(f"{record['fleet_size']} EVs/hub")
    if s["load_scale"] != 1.0:
        parts.append(f"load x{s['load_scale']:g}")
    parts.append(f"seed {s['seed']}")
    return " ".join(parts)


def print_summary(summary: Any, outcome: Any) -> None:
    """The summary over seeds as a rich table: the factors that vary, then mean±95 % CI."""
    from rich import box
    from rich.console import Console
    from rich.table import Table

    factors = varying_factors(summary) or ["controller"]
    metrics = [m for m in SHOWN if m in summary.columns]
    failures = bool(summary["failed"].any())
    table = Table(
        title="mean±95 % CI over seeds", box=box.SIMPLE_HEAD, show_edge=False, pad_edge=False
    )
    for name in factors:
        table.add_column(_HEADERS.get(name, name.replace("_", " ")))
    table.add_column("n", justify="right")
    if failures:
        table.add_column("failed", justify="right")
    for name in metrics:
        width = 8 if name == "violation_hours" else 10
        table.add_column(SHOWN[name], justify="right", no_wrap=True, min_width=width)
    for _, row in summary.iterrows():
        cells = [_factor(row[f]) for f in factors] + [str(row["seeds"])]
        cells += [str(row["failed"])] if failures else []
        cells += [_with_ci(row[m], row[f"{m}_ci95"], m) for m in metrics]
        table.add_row(*cells, style="red" if row["seeds"] == 0 else None)
    console = Console()
    console.print(table)
    console.print(
        f"{outcome.total} tasks: {outcome.ran} run, {outcome.skipped} finished earlier, "
        f"{outcome.failed} failed | results in {outcome.folder}",
        style="dim",
    )


def _factor(value: Any) -> str:
    import pandas as pd

    if isinstance(value, bool):
        return "on" if value else "off"
    return "-" if pd.isna(value) else str(value)


def _with_ci(mean: float, half: float, metric: str) -> str:
    if math.isnan(mean):
        return "-"
    digits = 1 if metric == "violation_hours" else 3
    text = f"{mean:.{digits}f}"
    if math.isnan(half):
        return text
    return f"{text}±{half:.{digits}f}".replace("±0.", "±.")  # fits 80 columns
