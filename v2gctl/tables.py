"""Rich tables and JSON shapes for what the commands print."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from v2gctl.run_files import day_record
from v2gctl.simulation import DayResult


def day_json(result: DayResult, folder: Path) -> dict[str, Any]:
    """``simulate --format json``: one object; ``summary`` holds mean/min/max/violation_hours."""
    return {**day_record(result), "output": str(folder)}


def print_day(result: DayResult, folder: Path) -> None:
    """The hour-by-hour table of a day and its summary, for people."""
    from rich.console import Console
    from rich.table import Table

    console = Console()
    hourly = result.hourly
    per_hour = hourly.groupby("hour", sort=True).agg(
        lam=("load_multiplier", "first"),
        part=("participation", "first"),
        active=("v2g_active", "first"),
        p=("p_grid_kw", "sum"),
        q=("q_grid_kvar", "sum"),
        mean=("feeder_mean_pu", "first"),
        vmin=("node_min_pu", "first"),
        vmax=("node_max_pu", "first"),
    )
    s = result.scenario
    title = (
        f"{result.controller} | profile {s.profile} | hubs {','.join(s.hubs)} | "
        f"EV constraints {'on' if s.ev_constraints else 'off'}"
    )
    table = Table(title=title)
    for col in ("hour", "λ", "part.", "V2G", "P kW", "Q kvar", "mean pu", "min pu", "max pu"):
        table.add_column(col, justify="right")
    for hour, row in per_hour.iterrows():
        style = "red" if row["mean"] < 0.95 else None
        table.add_row(
            str(hour),
            f"{row['lam']:.3f}",
            f"{row['part']:.2f}",
            "on" if row["active"] else "-",
            f"{row['p']:.0f}",
            f"{row['q']:.0f}",
            f"{row['mean']:.4f}",
            f"{row['vmin']:.3f}",
            f"{row['vmax']:.3f}",
            style=style,
        )
    console.print(table)
    sm = result.summary
    console.print(
        f"Mean {sm['mean']:.3f}  Min {sm['min']:.3f}  Max {sm['max']:.3f}  "
        f"violation hours {sm['violation_hours']}  |  node min {sm['node_min_pu']:.3f} "
        f"(bus {sm['worst_bus']}, hour {sm['worst_hour']}), node-hours outside "
        f"[0.95, 1.05]: {sm['node_hours_outside']}"
    )
    console.print(f"results in {folder}", style="dim")
