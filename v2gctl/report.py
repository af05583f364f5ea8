"""The report of a comparison (or one simulated day): figures, one HTML file, ``metrics.json``.

Reads what ``v2gctl compare --output DIR`` wrote (``compare.json`` and the per-run CSVs) or a
``v2gctl simulate`` folder, and writes into ``figures/`` the day profile (Fig. 2), the feeder
mean voltage per controller against the baseline and the improvement (Figs. 3a-b, 4), the
fleet-average SOC and the plugged-in EV count (Figs. 3c-d) for EV-constrained runs, per-hub P
and Q for multi-hub runs, a node x hour voltage map per run and, given a training run folder
with a Stable-Baselines3 monitor CSV, the training curve. ``report.html`` embeds every figure
(base64) and the tables, so it is one self-contained file; nothing in it depends on the date.
"""

from __future__ import annotations

import base64
import contextlib
import html
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from v2gctl.comparison import BATTERY_KEYS, SavedRun, read_comparison
from v2gctl.errors import ConfigError
from v2gctl.paper import FIGURES
from v2gctl.run_files import read_day_tables, read_summary

REPORT_FILE = "report.html"
METRICS_FILE = "metrics.json"
FIGURE_DIR = "figures"


@dataclass
class Report:
    """What :func:`build_report` wrote."""

    folder: Path
    html: Path
    metrics: Path
    figures: list[Path] = field(default_factory=list)


def load_runs(run_dir: Path) -> tuple[dict[str, Any], list[SavedRun]]:
    """A comparison folder, or a ``simulate`` folder read as a one-row comparison."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ConfigError(f"run folder {run_dir} does not exist")
    if (run_dir / "compare.json").is_file():
        data, runs = read_comparison(run_dir)
    elif (run_dir / "summary.json").is_file():
        record = read_summary(run_dir)
        ev = bool(record.get("ev_constraints"))
        row = {
            "controller": record["controller"],
            "ev_constraints": ev,
            "label": f"{record['controller']} ({'EV-constr.' if ev else 'no EV'})",
            "summary": record["summary"],
            "error": "",
            "paper": None,
            "difference": None,
            "prefix": "",
        }
        data = {"scenario": record.get("scenario", {}), "rows": [row], "notes": []}
        n_hubs = len(record.get("scenario", {}).get("hubs", [])) or None
        runs = [SavedRun(row, *read_day_tables(run_dir, "", n_hubs))]
    else:
        raise ConfigError(
            f"{run_dir} holds neither compare.json (v2gctl compare --output) nor "
            "summary.json and hourly.csv (v2gctl simulate --output)"
        )
    if not runs:
        raise ConfigError(f"{run_dir}: no run of the comparison succeeded, nothing to report")
    return data, runs


def _per_hour(run: SavedRun, column: str, how: str = "first") -> np.ndarray:
    return run.hourly.groupby("hour", sort=True)[column].agg(how).to_numpy(dtype=float)


def _has_fleet(run: SavedRun) -> bool:
    return "fleet_mean_soc" in run.hourly and run.hourly["fleet_mean_soc"].notna().any()


def _baseline(runs: list[SavedRun], ev: bool) -> SavedRun | None:
    same = [r for r in runs if r.row["controller"] == "none" and r.row["ev_constraints"] == ev]
    anyev = [r for r in runs if r.row["controller"] == "none"]
    return (same or anyev or [None])[0]


def improvement(run: SavedRun, baseline: SavedRun | None) -> dict[str, float] | None:
    """How much a run lifts the feeder over the baseline (voltages in pu)."""
    if baseline is None or run is baseline:
        return None
    ours, base = run.row["summary"], baseline.row["summary"]
    active = _per_hour(run, "v2g_active").astype(bool)
    gain = _per_hour(run, "feeder_mean_pu") - _per_hour(baseline, "feeder_mean_pu")
    return {
        "mean_pu": round(ours["mean"] - base["mean"], 6),
        "min_pu": round(ours["min"] - base["min"], 6),
        "node_min_pu": round(ours["node_min_pu"] - base["node_min_pu"], 6),
        "violation_hours_removed": int(base["violation_hours"] - ours["violation_hours"]),
        "mean_gain_in_window_pu": round(float(gain[active].mean()) if active.any() else 0.0, 6),
        "peak_gain_pu": round(float(gain.max()), 6),
    }


def find_monitor(training: Path) -> Path:
    """The Stable-Baselines3 monitor CSV of a training run folder."""
    training = Path(training)
    if training.is_file():
        return training
    found = sorted(training.rglob("*monitor.csv")) if training.is_dir() else []
    if not found:
        raise ConfigError(f"training run {training} holds no monitor CSV (*monitor.csv)")
    return found[0]


def read_monitor(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Cumulative environment steps and episode rewards from a monitor CSV (``#`` header)."""
    import pandas as pd

    try:
        frame = pd.read_csv(path, comment="#")
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path} is not a monitor CSV ({exc})") from None
    if not {"r", "l"} <= set(frame.columns) or frame.empty:
        raise ConfigError(f"{path} has no episodes (columns r, l expected)")
    return frame["l"].cumsum().to_numpy(float), frame["r"].to_numpy(float)


def _read_days(path: Path, last_day: int | None) -> Any:
    """``days.csv`` of a multi-day simulate folder whose ``summary.json`` is day ``last_day``;
    a damaged one, or one that an earlier run left, is a ConfigError."""
    import pandas as pd

    try:
        frame = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path} is not a days table ({exc})") from None
    if not {"day", "violation_hours"} <= set(frame.columns) or frame.empty:
        raise ConfigError(f"{path} is not a days table (columns day, violation_hours expected)")
    if last_day is None or frame["day"].iloc[-1] != last_day:
        raise ConfigError(
            f"{path} does not belong to this run: it ends at day {frame['day'].iloc[-1]}, "
            f"summary.json is {'a one-day run' if last_day is None else f'day {last_day}'}"
        )
    return frame


@dataclass
class _Figure:
    """One figure of the report, built only when its turn comes (so progress can be shown)."""

    name: str
    title: str
    build: Callable[[], Any]
    caption: str


def figure_plan(
    data: dict[str, Any], runs: list[SavedRun], run_dir: Path, monitor: Path | None
) -> tuple[list[_Figure], dict[str, Any] | None, dict[str, Any] | None]:
    """Every figure of the report, in page order, and the days / training facts for metrics."""
    from v2gctl import figures as fg

    scenario = data.get("scenario", {})
    colours = {r.row["label"]: r.row["controller"] for r in runs}
    plan: list[_Figure] = []
    first = runs[0]
    active = _per_hour(first, "v2g_active").astype(bool)
    plan.append(_Figure(
        "profile", "Day profile",
        lambda: fg.profile_figure(
            _per_hour(first, "load_multiplier"), _per_hour(first, "participation"), active,
            str(scenario.get("profile", "")),
        ),
        "Load multiplier λ and EV participation rate per hour; the V2G window is shaded.",
    ))  # fmt: skip
    for ev in (False, True):
        group = [r for r in runs if r.row["ev_constraints"] == ev and r.row["controller"] != "none"]
        base = _baseline(runs, ev)
        if not group:
            continue
        series = {r.row["label"]: _per_hour(r, "feeder_mean_pu") for r in group}
        base_series = _per_hour(base, "feeder_mean_pu") if base else None
        plan.append(_Figure(
            f"mean_voltage_{'ev' if ev else 'noev'}",
            f"Feeder mean voltage, EV constraints {'on' if ev else 'off'}",
            lambda s=series, b=base_series: fg.mean_voltage_figure(s, b, active, "", colours),
            "Hourly mean of every node's voltage per controller against the baseline (black,"
            " dashed) and the gain over it; dotted: 0.95 pu; shaded: the V2G window.",
        ))  # fmt: skip
    fleet_runs = [r for r in runs if _has_fleet(r)]
    if fleet_runs:
        soc = {r.row["label"]: _per_hour(r, "fleet_mean_soc", "mean") for r in fleet_runs}
        plan.append(_Figure(
            "fleet_soc", "Fleet-average SOC",
            lambda: fg.fleet_figure(soc, "Fleet mean SOC", active, colours),
            "Mean state of charge of every EV of the fleet, per controller.",
        ))  # fmt: skip
        plugged = {r.row["label"]: _per_hour(r, "ev_plugged", "sum") for r in fleet_runs}
        counts = list(plugged.values())
        if all(np.array_equal(counts[0], c) for c in counts):  # availability, not control
            plugged = {"every controller": counts[0]}
        plan.append(_Figure(
            "ev_plugged", "Plugged-in EVs",
            lambda: fg.fleet_figure(plugged, "EVs plugged in", active, colours),
            "EVs plugged in and available for V2G, all hubs together.",
        ))  # fmt: skip
    ratings = None
    if "p_max_kw" in scenario and "q_max_kvar" in scenario:
        ratings = (float(scenario["p_max_kw"]), float(scenario["q_max_kvar"]))
    for run in runs:
        buses = list(dict.fromkeys(run.hourly["bus"].astype(str)))
        label, prefix, name = run.row["label"], run.row["prefix"], run.row["controller"]
        if len(buses) > 1 and name != "none":
            p = run.hourly.pivot(index="hour", columns="hub", values="p_grid_kw").to_numpy()
            q = run.hourly.pivot(index="hour", columns="hub", values="q_grid_kvar").to_numpy()
            plan.append(_Figure(
                f"{prefix}hub_power", f"Per-hub power: {label}",
                lambda b=buses, p=p, q=q, t=label, c=name: fg.hub_power_figure(
                    b, p, q, t, c, ratings),
                "Active (solid) and reactive (dotted) power each hub delivered to the grid;"
                " P > 0 is discharge into the grid; dashed: the hub's ratings.",
            ))  # fmt: skip
        plan.append(_Figure(
            f"{prefix}voltage_map", f"Node voltages: {label}",
            lambda r=run, b=buses: fg.heatmap_figure(
                r.voltages.to_numpy(), list(r.voltages.columns), r.row["label"], b),
            "Voltage of every node by hour in fixed bands; 0.95 and 1.05 pu marked on the bar,"
            " black cells below 0.5 pu (a collapsed feeder); hub buses in bold.",
        ))  # fmt: skip
    days_info = None
    if (Path(run_dir) / "days.csv").is_file():  # simulate --days N
        last_day = read_summary(Path(run_dir)).get("meta", {}).get("day")
        days = _read_days(Path(run_dir) / "days.csv", last_day)
        soh = days.get("end_mean_soh")
        plan.append(_Figure(
            "days", f"{len(days)} days on one fleet",
            lambda: fg.days_figure(days["day"], days["violation_hours"], soh,
                                   first.row["controller"]),
            "Violation hours per day and the fleet's mean SOH at the end of each day "
            "(days.csv).",
        ))  # fmt: skip
        days_info = {"days": len(days), "violation_hours": int(days["violation_hours"].sum())}
        if soh is not None:
            days_info |= {"first_end_mean_soh": float(soh.iloc[0]),
                          "last_end_mean_soh": float(soh.iloc[-1])}  # fmt: skip
    training_info = None
    if monitor is not None:
        steps, rewards = read_monitor(monitor)
        plan.append(_Figure(
            "training", "Training curve", lambda: fg.training_figure(steps, rewards),
            f"Each episode's summed reward over training ({monitor.name}); a step's reward, as"
            " the training progress bar shows it, is this divided by the episode's length.",
        ))  # fmt: skip
        training_info = {
            "monitor": str(monitor),
            "episodes": len(rewards),
            "timesteps": int(steps[-1]),
            "last_mean_reward": round(float(rewards[-10:].mean()), 6),
        }
    return plan, days_info, training_info


def collapse_notices(runs: list[SavedRun]) -> list[str]:
    """The CLI's collapse warnings (a node below 0.5 pu), from the saved runs."""
    from v2gctl.metrics import collapse_notices as notices
    from v2gctl.metrics import collapse_warning

    labelled = []
    for run in runs:
        if run.row["summary"] and run.row["summary"].get("collapse_hours"):
            lam = _per_hour(run, "load_multiplier")
            message = collapse_warning(run.voltages.to_numpy(), list(run.voltages.columns), lam)
            labelled.append((run.row["label"], message))
    return notices(labelled)


def build_report(
    run_dir: Path,
    output: Path | None = None,
    fig_format: str = "png",
    training: Path | None = None,
    show_progress: bool = False,
) -> Report:
    """Write the figures, ``report.html`` and ``metrics.json`` for ``run_dir``.

    ``show_progress``: a progress bar on stderr while the figures render (on a terminal only).
    """
    from v2gctl import figures as fg
    from v2gctl.outputs import atomic_write_bytes, atomic_write_text, write_json
    from v2gctl.progress import progress_bar

    if fig_format not in fg.FORMATS:
        raise ConfigError(f"figure format {fig_format!r} is not one of {', '.join(fg.FORMATS)}")
    data, runs = load_runs(run_dir)
    monitor = find_monitor(training) if training is not None else None
    folder = Path(output) if output is not None else Path(run_dir)
    report = Report(folder, folder / REPORT_FILE, folder / METRICS_FILE)
    plan, days_info, training_info = figure_plan(data, runs, Path(run_dir), monitor)
    sections: list[tuple[str, str, bytes, str]] = []
    with contextlib.ExitStack() as stack:
        advance = stack.enter_context(progress_bar(len(plan), "report")) if show_progress else None
        for item in plan:
            fig = item.build()
            blob = fg.to_bytes(fig, fig_format)
            path = folder / FIGURE_DIR / f"{item.name}.{fig_format}"
            atomic_write_bytes(path, blob)
            report.figures.append(path)
            embed = fig_format if fig_format != "pdf" else "png"
            shown = blob if embed == fig_format else fg.to_bytes(fig, embed)
            sections.append((item.title, item.caption, shown, embed))
            if advance is not None:
                advance(item.name)
    metrics = _metrics(data, runs, report, training_info)
    if days_info is not None:
        metrics["days"] = days_info
    write_json(report.metrics, metrics)
    atomic_write_text(report.html, _html(data, metrics, sections))
    return report


def _metrics(
    data: dict[str, Any], runs: list[SavedRun], report: Report, training: dict[str, Any] | None
) -> dict[str, Any]:
    rows = []
    by_prefix = {r.row["prefix"]: r for r in runs}
    for row in data["rows"]:
        run = by_prefix.get(row["prefix"]) if row.get("summary") else None
        gain = improvement(run, _baseline(runs, row["ev_constraints"])) if run else None
        rows.append({**{k: row.get(k) for k in ("controller", "ev_constraints", "label",
                    "summary", "error", "paper", "difference")}, "improvement": gain})  # fmt: skip
    return {
        "scenario": data.get("scenario", {}),
        "paper_scenario": bool(data.get("paper_scenario", False)),
        "notes": data.get("notes", []),
        "warnings": collapse_notices(runs),
        "runs": rows,
        "figures": [p.relative_to(report.folder).as_posix() for p in report.figures],
        "training": training,
    }


def _fmt(value: Any, spec: str) -> str:
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return "—"
    return format(value, spec)


def _tables(metrics: dict[str, Any]) -> str:
    head = ["Scenario", "Mean", "Min", "Max", "Viol.", "paper Mean", "paper Min", "paper Max",
            "paper Viol.", "Δ Mean", "Δ Viol.", "E out kWh", "SOC end", "SOH loss",
            "node min", "node max", "node-h out", "worst bus"]  # fmt: skip
    spec = {"mean": ".3f", "min": ".3f", "max": ".3f", "violation_hours": "d"}
    lines = ["<table><thead><tr>", *[f"<th>{html.escape(h)}</th>" for h in head], "</tr></thead>"]
    for row in metrics["runs"]:
        s, p, d = row["summary"] or {}, row["paper"] or {}, row["difference"] or {}
        cells = [row["label"]]
        cells += [_fmt(s.get(k), spec[k]) for k in FIGURES]
        cells += [_fmt(p.get(k), spec[k]) for k in FIGURES]
        cells += [_fmt(d.get("mean"), "+.3f"), _fmt(d.get("violation_hours"), "+d")]
        cells += [
            _fmt(s.get(k), f) for k, f in zip(BATTERY_KEYS, (".0f", ".3f", ".2g"), strict=True)
        ]
        cells += [_fmt(s.get("node_min_pu"), ".3f"), _fmt(s.get("node_max_pu"), ".3f"),
                  _fmt(s.get("node_hours_outside"), "d"), str(s.get("worst_bus", "—"))]  # fmt: skip
        if row["error"]:
            label, error = html.escape(row["label"]), html.escape(f"error: {row['error']}")
            span = len(head) - 1
            lines.append(
                f"<tr class='error'><td>{label}</td><td colspan='{span}'>{error}</td></tr>"
            )
            continue
        lines.append("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in cells) + "</tr>")
    lines.append("</table>")
    return "\n".join(lines)


_CSS = """body{font-family:sans-serif;max-width:110em;margin:2em auto;padding:0 1.5em;color:#222}
table{border-collapse:collapse;font-size:0.85em;margin:1em 0}
th,td{border-bottom:1px solid #ccc;padding:0.2em 0.5em;text-align:right}
th:first-child,td:first-child{text-align:left}tr.error td{color:#b00}
table.scenario th{text-align:left;font-weight:normal;color:#555}table.scenario td{text-align:left}
p.warning{border-left:4px solid #b00;background:#fdf0ef;padding:0.5em 0.8em;max-width:60em}
.figures{display:grid;grid-template-columns:repeat(auto-fill,minmax(min(100%,34em),1fr));gap:1.5em}
figure{margin:0}figure h3{margin:0 0 0.3em}figure img{width:100%;height:auto}
figcaption{font-size:0.9em;color:#555}"""
#: The scenario's fields as a reader names them, with units; other fields show as they are.
_SCENARIO_ROWS = {
    "feeder": ("Feeder", "{}"),
    "profile": ("Day profile", "{}"),
    "load_scale": ("Load scale", "×{:g}"),
    "hubs": ("Hub buses", "{}"),
    "p_max_kw": ("Hub rating P", "{:g} kW"),
    "q_max_kvar": ("Hub rating Q", "{:g} kvar"),
    "hub_vminpu": ("Hub constant-P floor", "{:g} pu"),
    "regulators": ("Voltage regulators", "{}"),
    "fleet": ("Fleet", "{}"),
    "seed": ("Seed", "{}"),
}


def _scenario_value(key: str, value: Any) -> str:
    if key == "hubs" and isinstance(value, list):
        return ", ".join(str(v) for v in value)
    if key == "regulators" and isinstance(value, bool):
        return "active" if value else "taps held at neutral (the paper's setup)"
    if isinstance(value, bool):
        return "on" if value else "off"
    try:
        return _SCENARIO_ROWS[key][1].format(value)
    except (KeyError, ValueError, TypeError):
        return str(value)


def scenario_table(scenario: dict[str, Any]) -> str:
    """The scenario as a two-column table, known fields first in a reader's order."""
    keys = [k for k in _SCENARIO_ROWS if k in scenario]
    keys += sorted(k for k in scenario if k not in _SCENARIO_ROWS)
    rows = [
        f"<tr><th>{html.escape(_SCENARIO_ROWS.get(k, (k, ''))[0])}</th>"
        f"<td>{html.escape(_scenario_value(k, scenario[k]))}</td></tr>"
        for k in keys
    ]
    return "<table class='scenario'>" + "".join(rows) + "</table>"


def _html(
    data: dict[str, Any], metrics: dict[str, Any], sections: list[tuple[str, str, bytes, str]]
) -> str:
    paper = (
        "The scenario is the paper's: published rows are shown beside ours."
        if metrics["paper_scenario"]
        else "Not the paper's scenario: no published rows."
    )
    mime = {"png": "image/png", "svg": "image/svg+xml"}
    parts = [
        "<!DOCTYPE html>",
        "<html lang='en'><head><meta charset='utf-8'>",
        "<meta name='viewport' content='width=device-width, initial-scale=1'>",
        f"<title>v2gctl report</title><style>{_CSS}</style></head><body>",
        "<h1>v2gctl report</h1>",
        "<h2>Scenario</h2>",
        scenario_table(data.get("scenario", {})),
        f"<p>{html.escape(paper)}</p>",
        *[f"<p class='warning'>warning: {html.escape(w)}</p>" for w in metrics["warnings"]],
        "<h2>Summary</h2>",
        "<p>Mean, Min, Max: of the hourly mean of every node's voltage (pu); Viol.: hours whose"
        " mean is below 0.95 pu; Δ: ours minus the paper's.</p>",
        _tables(metrics),
        *[f"<p class='note'>note: {html.escape(n)}</p>" for n in metrics["notes"]],
        "<h2>Figures</h2>",
        "<div class='figures'>",
    ]
    for title, caption, blob, fmt in sections:
        src = f"data:{mime[fmt]};base64,{base64.b64encode(blob).decode('ascii')}"
        parts.append(
            f"<figure><h3>{html.escape(title)}</h3><img alt='{html.escape(title)}' src='{src}'>"
            f"<figcaption>{html.escape(caption)}</figcaption></figure>"
        )
    parts.append("</div></body></html>")
    return "\n".join(parts) + "\n"
