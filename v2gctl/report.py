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
import html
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


def build_report(
    run_dir: Path,
    output: Path | None = None,
    fig_format: str = "png",
    training: Path | None = None,
) -> Report:
    """Write the figures, ``report.html`` and ``metrics.json`` for ``run_dir``."""
    from v2gctl import figures as fg
    from v2gctl.outputs import atomic_write_bytes, atomic_write_text, write_json

    if fig_format not in fg.FORMATS:
        raise ConfigError(f"figure format {fig_format!r} is not one of {', '.join(fg.FORMATS)}")
    data, runs = load_runs(run_dir)
    monitor = find_monitor(training) if training is not None else None
    folder = Path(output) if output is not None else Path(run_dir)
    fig_dir = folder / FIGURE_DIR
    report = Report(folder, folder / REPORT_FILE, folder / METRICS_FILE)
    sections: list[tuple[str, str, bytes, str]] = []

    def add(name: str, title: str, fig: Any, caption: str) -> None:
        blob = fg.to_bytes(fig, fig_format)
        path = fig_dir / f"{name}.{fig_format}"
        atomic_write_bytes(path, blob)
        report.figures.append(path)
        embed = fig_format if fig_format != "pdf" else "png"
        sections.append(
            (title, caption, blob if embed == fig_format else fg.to_bytes(fig, embed), embed)
        )

    first = runs[0]
    active = _per_hour(first, "v2g_active").astype(bool)
    add(
        "profile",
        "Day profile",
        fg.profile_figure(
            _per_hour(first, "load_multiplier"), _per_hour(first, "participation"), active,
            str(data.get("scenario", {}).get("profile", "")),
        ),
        "Load multiplier λ (left) and EV participation rate (right); the V2G window is shaded.",
    )  # fmt: skip
    for ev in (False, True):
        group = [r for r in runs if r.row["ev_constraints"] == ev and r.row["controller"] != "none"]
        base = _baseline(runs, ev)
        if not group:
            continue
        tag = "ev" if ev else "noev"
        series = {r.row["label"]: _per_hour(r, "feeder_mean_pu") for r in group}
        add(
            f"mean_voltage_{tag}",
            f"Feeder mean voltage, EV constraints {'on' if ev else 'off'}",
            fg.mean_voltage_figure(
                series, _per_hour(base, "feeder_mean_pu") if base else None, active
            ),
            "Hourly mean of every node's voltage per controller against the baseline (dashed)"
            " and the improvement over it; dotted: 0.95 pu.",
        )
    fleet_runs = [r for r in runs if _has_fleet(r)]
    if fleet_runs:
        soc = {r.row["label"]: _per_hour(r, "fleet_mean_soc", "mean") for r in fleet_runs}
        add("fleet_soc", "Fleet-average SOC", fg.fleet_figure(soc, "Fleet mean SOC", active),
            "Mean state of charge of every EV of the fleet, per controller.")  # fmt: skip
        plugged = {r.row["label"]: _per_hour(r, "ev_plugged", "sum") for r in fleet_runs}
        counts = list(plugged.values())
        if all(np.array_equal(counts[0], c) for c in counts):  # availability, not control
            plugged = {"every controller": counts[0]}
        add("ev_plugged", "Plugged-in EVs", fg.fleet_figure(plugged, "EVs plugged in", active),
            "EVs plugged in and available for V2G, all hubs together.")  # fmt: skip
    for run in runs:
        buses = list(dict.fromkeys(run.hourly["bus"].astype(str)))
        label, prefix = run.row["label"], run.row["prefix"]
        if len(buses) > 1 and run.row["controller"] != "none":
            p = run.hourly.pivot(index="hour", columns="hub", values="p_grid_kw").to_numpy()
            q = run.hourly.pivot(index="hour", columns="hub", values="q_grid_kvar").to_numpy()
            add(f"{prefix}hub_power", f"Per-hub power: {label}",
                fg.hub_power_figure(buses, p, q, label),
                "Active and reactive power each hub delivered to the grid.")  # fmt: skip
        add(f"{prefix}voltage_map", f"Node voltages: {label}",
            fg.heatmap_figure(run.voltages.to_numpy(), list(run.voltages.columns), label),
            "Voltage of every node by hour; 0.95 and 1.05 pu marked on the bar.")  # fmt: skip
    days_info = None
    if (Path(run_dir) / "days.csv").is_file():  # simulate --days N
        last_day = read_summary(Path(run_dir)).get("meta", {}).get("day")
        days = _read_days(Path(run_dir) / "days.csv", last_day)
        soh = days.get("end_mean_soh")
        add("days", f"{len(days)} days on one fleet",
            fg.days_figure(days["day"], days["violation_hours"], soh),
            "Violation hours per day and the fleet's mean SOH at the end of each day "
            "(days.csv).")  # fmt: skip
        days_info = {"days": len(days), "violation_hours": int(days["violation_hours"].sum())}
        if soh is not None:
            days_info |= {"first_end_mean_soh": float(soh.iloc[0]),
                          "last_end_mean_soh": float(soh.iloc[-1])}  # fmt: skip
    training_info = None
    if monitor is not None:
        steps, rewards = read_monitor(monitor)
        add("training", "Training curve", fg.training_figure(steps, rewards),
            f"Episode reward over training ({monitor.name}).")  # fmt: skip
        training_info = {
            "monitor": str(monitor),
            "episodes": len(rewards),
            "timesteps": int(steps[-1]),
            "last_mean_reward": round(float(rewards[-10:].mean()), 6),
        }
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


_CSS = """body{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;font-size:0.85em;margin:1em 0}
th,td{border-bottom:1px solid #ccc;padding:0.2em 0.5em;text-align:right}
th:first-child,td:first-child{text-align:left}tr.error td{color:#b00}
figure{margin:1.5em 0}figure img{max-width:100%;width:32em}figcaption{font-size:0.9em;color:#555}"""


def _html(
    data: dict[str, Any], metrics: dict[str, Any], sections: list[tuple[str, str, bytes, str]]
) -> str:
    scenario = data.get("scenario", {})
    desc = ", ".join(f"{k} {v}" for k, v in sorted(scenario.items()))
    paper = (
        "The scenario is the paper's: published rows are shown beside ours."
        if metrics["paper_scenario"]
        else "Not the paper's scenario: no published rows."
    )
    mime = {"png": "image/png", "svg": "image/svg+xml"}
    parts = [
        "<!DOCTYPE html>",
        "<html lang='en'><head><meta charset='utf-8'><title>v2gctl report</title>",
        f"<style>{_CSS}</style></head><body>",
        "<h1>v2gctl report</h1>",
        f"<p>{html.escape(desc)}</p><p>{html.escape(paper)}</p>",
        "<h2>Summary</h2>",
        "<p>Mean, Min, Max: of the hourly mean of every node's voltage (pu); Viol.: hours whose"
        " mean is below 0.95 pu; Δ: ours minus the paper's.</p>",
        _tables(metrics),
        *[f"<p class='note'>note: {html.escape(n)}</p>" for n in metrics["notes"]],
        "<h2>Figures</h2>",
    ]
    for title, caption, blob, fmt in sections:
        src = f"data:{mime[fmt]};base64,{base64.b64encode(blob).decode('ascii')}"
        parts.append(
            f"<figure><h3>{html.escape(title)}</h3><img alt='{html.escape(title)}' src='{src}'>"
            f"<figcaption>{html.escape(caption)}</figcaption></figure>"
        )
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
