"""The files of a simulated day in its output folder, and reading them back.

``hourly.csv``
    one row per hour and hub (setpoints, delivered power, fleet state, feeder metrics).
``voltages.csv``
    hours x nodes, per-unit voltage magnitudes after the control action.
``summary.json``
    the scenario, the controller, the day's summary and the versions used.
"""

from __future__ import annotations

import functools
import io
import json
from pathlib import Path
from typing import Any

from v2gctl.errors import ConfigError
from v2gctl.outputs import atomic_write_text, write_csv, write_json
from v2gctl.profiles import HOURS
from v2gctl.simulation import DayResult


@functools.cache
def _installed_versions() -> tuple[tuple[str, str], ...]:
    """Read once per process: each lookup scans sys.path and parses a METADATA file, and a
    ``compare`` writes a dozen days."""
    from importlib.metadata import PackageNotFoundError, version

    out = []
    for dist in ("v2gctl", "opendssdirect.py", "dss-python", "numpy", "pandas"):
        try:
            out.append((dist, version(dist)))
        except PackageNotFoundError:
            out.append((dist, "not installed"))
    return tuple(out)


def versions() -> dict[str, str]:
    """Versions of v2gctl and the libraries that shape its numbers."""
    return dict(_installed_versions())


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
    """Write ``hourly.csv``, ``voltages.csv`` and ``summary.json`` (atomically) into ``folder``.

    The tables' text comes from the day's arrays (:func:`~v2gctl.csv_text.columns_to_csv`,
    the bytes of ``result.hourly`` and ``result.voltages`` written by :func:`write_csv`):
    no DataFrame is built unless a column needs pandas."""
    from v2gctl.csv_text import columns_to_csv, matrix_to_csv

    hourly = columns_to_csv(result.columns)
    if hourly is None:
        write_csv(folder / f"{prefix}hourly.csv", result.hourly)
    else:
        atomic_write_text(folder / f"{prefix}hourly.csv", hourly)
    voltages = matrix_to_csv(result.voltage_matrix, result.node_names, "hour")
    if voltages is None:
        write_csv(folder / f"{prefix}voltages.csv", result.voltages, index=True)
    else:
        atomic_write_text(folder / f"{prefix}voltages.csv", voltages)
    write_json(folder / f"{prefix}summary.json", {**day_record(result), "versions": versions()})


#: Columns of ``hourly.csv`` that the report reads (numbers in every row).
HOURLY_COLUMNS = ("hour", "load_multiplier", "participation", "v2g_active", "feeder_mean_pu")


def read_day_tables(folder: Path, prefix: str = "", n_hubs: int | None = None) -> tuple[Any, Any]:
    """``hourly.csv`` and ``voltages.csv`` of a saved day, checked against each other.

    A missing, truncated or damaged file is a ConfigError naming it: every complete file ends
    with a newline, each hour has one row per hub (``n_hubs`` where known) and the voltage
    table one row per hour of the day.
    """
    hourly_path = folder / f"{prefix}hourly.csv"
    volts_path = folder / f"{prefix}voltages.csv"
    hourly = _read_table(hourly_path)
    voltages = _read_table(volts_path, index_col=0)
    if not set(HOURLY_COLUMNS) <= set(hourly.columns):
        missing = sorted(set(HOURLY_COLUMNS) - set(hourly.columns))
        raise ConfigError(f"{hourly_path} is not an hourly table (no column {missing[0]})")
    numbers = hourly[list(HOURLY_COLUMNS)].apply(_numeric)
    if numbers.isna().to_numpy().any() or hourly.empty:
        raise ConfigError(f"{hourly_path} is damaged (empty or non-numeric values)")
    counts = numbers["hour"].value_counts().sort_index()
    per_hour = {int(n_hubs)} if n_hubs else {int(counts.iloc[0])}
    if list(counts.index) != list(range(HOURS)) or set(counts) != per_hour:
        raise ConfigError(f"{hourly_path} is truncated or damaged (hours or hubs missing)")
    if len(voltages) != HOURS or voltages.apply(_numeric).isna().to_numpy().any():
        raise ConfigError(
            f"{volts_path} is truncated or damaged ({len(voltages)} hours, expected {HOURS})"
        )
    return hourly, voltages


def _numeric(column: Any) -> Any:
    import pandas as pd

    return pd.to_numeric(column, errors="coerce")


def _read_table(path: Path, **kw: Any) -> Any:
    """A CSV that v2gctl wrote, read whole; missing, cut off or unreadable: a ConfigError."""
    import pandas as pd

    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"{path} is missing: the run folder is incomplete") from None
    except OSError as exc:
        raise ConfigError(f"{path} cannot be read ({exc.strerror or exc})") from None
    if not data.endswith(b"\n"):
        raise ConfigError(f"{path} is truncated (its last line is cut off)")
    try:
        return pd.read_csv(io.BytesIO(data), **kw)
    except (ValueError, UnicodeDecodeError) as exc:  # pandas' parser errors are ValueErrors
        raise ConfigError(f"{path} cannot be read as a table ({one_line(exc)})") from None


def one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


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
