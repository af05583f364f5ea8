"""The rich tables of ``v2gctl compare``: the paper's form first, then battery and node figures."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from v2gctl.comparison import Comparison, ComparisonRow, battery_figure, signed

_PAPER_COLS = ("mean", "min", "max", "violation_hours")


def _num(value: Any, spec: str) -> str:
    return "—" if value is None else format(value, spec)


def _percent(value: float | None) -> float | None:
    return None if value is None else value * 100


def _figures(values: dict[str, Any] | None) -> list[str]:
    values = values or {}
    return [
        _num(values.get("mean"), ".3f"),
        _num(values.get("min"), ".3f"),
        _num(values.get("max"), ".3f"),
        _num(values.get("violation_hours"), "d"),
    ]


def _diff(row: ComparisonRow) -> list[str]:
    d = row.difference
    if not d:
        return ["—"] * 2
    return [signed(d["mean"], 3), f"{d['violation_hours']:+d}"]


def title(comparison: Comparison) -> str:
    s = comparison.scenario
    which = "I" if len(s.hubs) == 1 else "II"
    paper = f" | paper's Table {which}" if comparison.paper_scenario else ""
    return f"{s.profile} | hubs {','.join(s.hubs)} | seed {s.seed}{paper}"


def voltage_table(comparison: Comparison) -> Any:
    """Scenario | Mean Min Max Viol. | difference; the paper's row in dim beneath ours."""
    from rich import box
    from rich.table import Table

    paper = comparison.paper_scenario
    table = Table(
        title=title(comparison), title_justify="left", box=box.SIMPLE_HEAD, pad_edge=False
    )
    table.add_column("Scenario", no_wrap=True)
    for name in ("Mean", "Min", "Max", "Viol."):
        table.add_column(name, justify="right")
    if paper:
        for name in ("ΔMean", "ΔViol"):
            table.add_column(name, justify="right")
    for row in comparison.rows:
        cells = [row.label, *_figures(row.summary if row.ok else None)]
        table.add_row(*(cells + _diff(row) if paper else cells), style=None if row.ok else "red")
        if paper and row.paper is not None:
            where = f"  paper, Table {row.paper.table}"
            table.add_row(where, *_figures(row.paper.figures()), style="dim")
    return table


def detail_table(comparison: Comparison) -> Any:
    """Battery columns and node-level voltage figures, one line per successful run."""
    from rich import box
    from rich.table import Table

    table = Table(
        title="Battery (fleet) and node-level figures",
        title_justify="left",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        padding=(0, 0, 0, 1),
    )
    table.add_column("Scenario", no_wrap=True)
    for name, justify in (
        ("E out\nkWh", "right"),
        ("SOC\nend", "right"),
        ("SOH\nloss %", "right"),
        ("node\nmin", "right"),
        ("node\nmax", "right"),
        ("node-h\nout", "right"),
        ("worst\nbus@h", "right"),
    ):
        table.add_column(name, justify=justify, no_wrap=True)
    for row in comparison.rows:
        if not row.ok:
            continue
        s = row.summary
        table.add_row(
            row.label,
            _num(battery_figure(s, "energy_discharged_kwh"), ".0f"),
            _num(battery_figure(s, "end_mean_soc"), ".3f"),
            _num(_percent(battery_figure(s, "soh_loss")), ".4f"),
            f"{s['node_min_pu']:.3f}",
            f"{s['node_max_pu']:.3f}",
            str(s["node_hours_outside"]),
            f"{s['worst_bus']}@{s['worst_hour']}",
        )
    return table


def print_comparison(comparison: Comparison, folder: Path) -> None:
    """Both tables, the failures and notes, and where the files are."""
    from rich.console import Console

    console = Console()
    # Piped or redirected, a line is a line: rich would otherwise wrap notes at 80 columns,
    # mid-phrase, for grep and for the reader of a log.
    wrap = {"soft_wrap": not console.is_terminal}
    console.print(voltage_table(comparison))
    console.print(detail_table(comparison))
    for row in comparison.rows:
        if not row.ok and row.error not in comparison.notes:
            console.print(f"{row.label}: {row.error}", style="red", **wrap)
    for note in comparison.notes:
        console.print(f"note: {note}", style="yellow", **wrap)
    if not comparison.paper_scenario:
        console.print("not the paper's scenario: no published rows to compare", style="dim")
    console.print(f"results in {folder} (v2gctl report {folder})", style="dim", **wrap)
