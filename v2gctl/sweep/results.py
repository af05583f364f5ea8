"""The sweep folder: the task log, the tidy results table and the summary over seeds.

A sweep folder holds

``tasks.jsonl``
    one JSON record per finished task, appended as each finishes (the source of truth, and
    what a re-run reads to skip finished tasks; a later record of a task replaces an earlier
    one, a torn last line from an interrupted run is ignored).
``results.csv`` (or ``results.parquet`` when pyarrow is installed)
    the tidy table, one row per task: its factors, seed, status, error and the day's summary;
    rewritten atomically while the sweep runs and at its end.
``summary.csv``
    per combination of factors, the number of seeds and the mean and 95 % confidence
    half-width (Student's t) over seeds of each metric.
``sweep.json``
    the last grid run in the folder, its task ids and the library versions.

:func:`load_sweep` reads a folder back as a DataFrame (for ``report`` and notebooks).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from v2gctl.errors import ConfigError
from v2gctl.resources import user_path

SWEEP_FILE = "sweep.json"
TASKS_FILE = "tasks.jsonl"
RESULTS_CSV = "results.csv"
RESULTS_PARQUET = "results.parquet"
SUMMARY_FILE = "summary.csv"
#: Columns that tell tasks apart, besides the seed (the summary's groups).
FACTORS = (
    "controller",
    "options",
    "feeder",
    "profile",
    "hubs",
    "hub_siting",
    "p_max_kw",
    "q_max_kvar",
    "hub_vminpu",
    "regulators",
    "ev_constraints",
    "fleet",
    "fleet_size",
    "load_scale",
    "load_noise",
    "participation_noise",
    "metric_nodes",
)
#: Summary keys averaged over seeds (those a run has: battery figures need EV constraints).
METRICS = (
    "mean",
    "min",
    "max",
    "violation_hours",
    "node_min_pu",
    "node_max_pu",
    "node_hours_outside",
    "energy_discharged_kwh",
    "end_mean_soc",
    "soh_loss",
)
CONFIDENCE = 0.95


def open_sweep_folder(
    requested: str | Path | None,
    default: Path,
    *,
    force: bool,
    task_ids: Sequence[str] | None = None,
) -> Path:
    """The folder to run in: a sweep of the same grid (``task_ids``) is resumed; a sweep of
    another grid needs ``force`` (then the tasks both grids share are reused, and the tables
    hold this grid's tasks only); any other folder must be new or empty."""
    from v2gctl.outputs import prepare_output_dir

    path = default if requested is None else user_path(requested)
    if (path / TASKS_FILE).is_file() or (path / SWEEP_FILE).is_file():
        if task_ids is not None and not force:
            _check_same_grid(path, set(task_ids))
        return path
    return prepare_output_dir(requested, default, force=force)


def _check_same_grid(path: Path, task_ids: set[str]) -> None:
    """Refuse to mix this grid into a folder that holds another grid's sweep."""
    try:
        earlier = set(json.loads((path / SWEEP_FILE).read_text(encoding="utf-8"))["task_ids"])
    except (OSError, ValueError, KeyError, TypeError):
        earlier = {r["task_id"] for r in read_records(path)}
    if earlier != task_ids:
        shared = len(earlier & task_ids)
        raise ConfigError(
            f"sweep folder {path} holds another grid ({len(earlier)} tasks, {shared} of them in "
            f"this grid of {len(task_ids)}); pass --force to run this grid there (the shared "
            "tasks are reused) or give another --output"
        )


# -- the task log -------------------------------------------------------------------------------
def append_record(folder: Path, record: dict[str, Any]) -> None:
    """Add one finished task to ``tasks.jsonl`` (one line, flushed at once)."""
    line = json.dumps(record, sort_keys=True, default=_jsonable) + "\n"
    path = folder / TASKS_FILE
    with open(path, "ab") as fh:
        if fh.tell() and not _ends_with_newline(path):
            line = "\n" + line  # close a line torn by an interrupted run
        fh.write(line.encode())
        fh.flush()


def _ends_with_newline(path: Path) -> bool:
    with open(path, "rb") as fh:
        fh.seek(-1, 2)
        return fh.read(1) == b"\n"


def _jsonable(value: Any) -> Any:
    if hasattr(value, "item"):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def read_records(folder: str | Path) -> list[dict[str, Any]]:
    """Every task's latest record in ``tasks.jsonl`` (empty when the folder has none)."""
    path = Path(folder) / TASKS_FILE
    if not path.is_file():
        return []
    latest: dict[str, dict[str, Any]] = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            continue  # a line torn by an interrupted run: that task runs again
        if isinstance(record, dict) and "task_id" in record:
            latest.pop(record["task_id"], None)
            latest[record["task_id"]] = record
    return list(latest.values())


def finished_ids(folder: Path) -> set[str]:
    """Ids of the tasks that succeeded (failed ones are tried again on a re-run)."""
    return {r["task_id"] for r in read_records(folder) if r.get("status") == "ok"}


# -- the tidy table -----------------------------------------------------------------------------
def _row(record: dict[str, Any], defaults: dict[str, Any]) -> dict[str, Any]:
    scenario = dict(record.get("scenario", {}))
    options = record.get("options") or {}
    row: dict[str, Any] = {
        "task_id": record["task_id"],
        "status": record.get("status", "failed"),
        "controller": record.get("controller", ""),
        "options": json.dumps(options, sort_keys=True) if options else "",
    }
    for key in FACTORS[2:]:
        row[key] = scenario.get(key, defaults.get(key))
    row["hubs"] = ",".join(scenario.get("hubs", []))
    row["fleet_size"] = record.get("fleet_size")
    row["seed"] = scenario.get("seed")
    summary = record.get("summary") or {}
    row.update({k: v for k, v in summary.items() if not isinstance(v, dict | list)})
    row["error"] = record.get("error", "")
    row["seconds"] = record.get("seconds")
    return row


def records_frame(records: Iterable[dict[str, Any]]) -> Any:
    """One row per task, sorted by factors and seed (the same order whatever the executor)."""
    import dataclasses

    import pandas as pd

    from v2gctl.simulation import Scenario

    # A field a record leaves out is at its default (``Scenario.as_dict`` omits the fields added
    # after v0.1 there, so that old task ids hold): metric nodes ``all``, hubs listed (``""``).
    defaults = {f.name: f.default for f in dataclasses.fields(Scenario)}
    frame = pd.DataFrame([_row(r, defaults) for r in records])
    if frame.empty:
        return pd.DataFrame(columns=["task_id", "status", *FACTORS, "seed", "error", "seconds"])
    frame["fleet_size"] = frame["fleet_size"].astype("Int64")
    first = ["task_id", "status", *FACTORS, "seed"]
    last = ["error", "seconds"]
    rest = [c for c in frame.columns if c not in first and c not in last]
    middle = [m for m in METRICS if m in rest] + [c for c in rest if c not in METRICS]
    frame = frame[first + middle + last]
    return frame.sort_values([*FACTORS, "seed"], kind="stable").reset_index(drop=True)


def load_sweep(folder: str | Path) -> Any:
    """A sweep folder's tidy table as a pandas DataFrame, one row per task."""
    folder = Path(folder)
    if not (folder / TASKS_FILE).is_file():
        raise ConfigError(f"{folder} holds no {TASKS_FILE}: run `v2gctl sweep --output DIR`")
    return records_frame(read_records(folder))


def table_format() -> str:
    """``parquet`` when pyarrow is installed, else ``csv``."""
    import importlib.util

    return "parquet" if importlib.util.find_spec("pyarrow") else "csv"


def write_table(folder: Path, frame: Any) -> Path:
    """Write the tidy table atomically (Parquet when possible, CSV otherwise)."""
    import io

    from v2gctl.outputs import atomic_write_bytes, write_csv

    if table_format() == "parquet":
        buffer = io.BytesIO()
        frame.to_parquet(buffer, index=False)
        path = folder / RESULTS_PARQUET
        atomic_write_bytes(path, buffer.getvalue())
    else:
        path = folder / RESULTS_CSV
        write_csv(path, frame)
    return path


# -- the summary over seeds ---------------------------------------------------------------------
def confidence_half_width(values: Sequence[float], confidence: float = CONFIDENCE) -> float:
    """Half-width of the ``confidence`` interval of the mean (Student's t; NaN for n < 2)."""
    import numpy as np
    from scipy import stats

    x = np.asarray(values, dtype=float)
    n = len(x)
    if n < 2:
        return math.nan
    sem = float(x.std(ddof=1)) / math.sqrt(n)
    return float(stats.t.ppf(0.5 + confidence / 2, n - 1)) * sem


def summarize(frame: Any, metrics: Sequence[str] = METRICS) -> Any:
    """Per combination of factors: seeds run, tasks failed, and each metric's mean and 95 %
    half-width over seeds (``<metric>`` and ``<metric>_ci95``)."""
    import pandas as pd

    present = [m for m in metrics if m in frame.columns]
    rows = []
    for key, group in frame.groupby(list(FACTORS), dropna=False, sort=True):
        ok = group[group["status"] == "ok"]
        row: dict[str, Any] = dict(zip(FACTORS, key, strict=True))
        row["seeds"] = len(ok)
        row["failed"] = len(group) - len(ok)
        for metric in present:
            values = ok[metric].dropna().astype(float)
            row[metric] = float(values.mean()) if len(values) else math.nan
            row[f"{metric}_ci95"] = confidence_half_width(values)
        rows.append(row)
    columns = [*FACTORS, "seeds", "failed"]
    columns += [c for m in present for c in (m, f"{m}_ci95")]
    return pd.DataFrame(rows, columns=columns)


def varying_factors(summary: Any) -> list[str]:
    """The factors that take more than one value (what a table for people needs to show)."""
    return [f for f in FACTORS if summary[f].nunique(dropna=False) > 1]
