"""The files of a simulated day in its output folder, and reading them back.

``hourly.csv``
    one row per hour and hub (setpoints, delivered power, fleet state, feeder metrics).
``voltages.csv``
    hours x nodes, per-unit voltage magnitudes after the control action.
``summary.json``
    the scenario, the controller, the day's summary and the versions used.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from v2gctl.errors import ConfigError
from v2gctl.outputs import write_csv, write_json
from v2gctl.simulation import DayResult


def versions() -> dict[str, str]:
    """Versions of v2gctl and the libraries that shape its numbers."""
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for dist in ("v2gctl", "opendssdirect.py", "dss-python", "numpy", "pandas"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = "not installed"
    return out


def day_record(result: DayResult) -> dict[str, Any]:
    """The JSON-ready description of a day (scenario, controller, summary)."""
    return {
        "controller": result.controller,
        "ev_constraints": result.scenario.ev_constraints,
        "scenario": result.scenario.as_dict(),
        "summary": result.summary,
        "meta": result.meta,
    }


def write_day(result: DayResult, folder: Path, prefix: str = "") -> None:
    """Write ``hourly.csv``, ``voltages.csv`` and ``summary.json`` (atomically) into ``folder``."""
    write_csv(folder / f"{prefix}hourly.csv", result.hourly)
    write_csv(folder / f"{prefix}voltages.csv", result.voltages, index=True)
    write_json(folder / f"{prefix}summary.json", {**day_record(result), "versions": versions()})


def read_summary(folder: Path, prefix: str = "") -> dict[str, Any]:
    """A day's ``summary.json`` as :func:`write_day` wrote it; a damaged one is a ConfigError."""
    path = folder / f"{prefix}summary.json"
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError(f"{path} cannot be read as a run summary ({exc})") from None
    if not isinstance(record, dict) or not {"controller", "summary"} <= set(record):
        raise ConfigError(f"{path} is not a v2gctl run summary (no controller and summary)")
    return record
