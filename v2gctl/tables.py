"""Rich tables and JSON shapes for what the commands print."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from v2gctl.run_files import day_record
from v2gctl.simulation import DayResult

if TYPE_CHECKING:
    import pandas as pd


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


def print_days(frame: pd.DataFrame, folder: Path, shown: int = 5) -> None:
    """The day-by-day table of a multi-day run (first and last ``shown`` days), for people."""
    from rich.console import Console
    from rich.table import Table

    console = Console()
    fleet = "end_mean_soh" in frame
    table = Table(title=f"{len(frame)} days" + (", one fleet" if fleet else ""))
    columns = ["day", "mean pu", "min pu", "viol. h", "kWh out"]
    columns += ["night kWh", "SOH loss %", "SOH"] if fleet else []
    for col in columns:
        table.add_column(col, justify="right", no_wrap=True)
    rows = list(frame.itertuples(index=False))
    for i, row in enumerate(rows):
        if shown <= i < len(rows) - shown:
            if i == shown:
                table.add_row("…", *[""] * (len(columns) - 1))
            continue
        cells = [str(row.day), f"{row.mean:.4f}", f"{row.min:.3f}", str(row.violation_hours)]
        cells.append(f"{row.energy_discharged_kwh:.0f}")
        if fleet:
            cells += [f"{row.overnight_charge_kwh:.0f}", f"{100 * row.soh_loss:.4f}"]
            cells.append(f"{row.end_mean_soh:.4f}")
        table.add_row(*cells)
    console.print(table)
    last = rows[-1]
    console.print(
        f"last day: Mean {last.mean:.3f}  Min {last.min:.3f}  Max {last.max:.3f}  violation "
        f"hours {last.violation_hours}; every day in days.csv, the last one's hours in hourly.csv"
    )
    console.print(f"results in {folder}", style="dim")
