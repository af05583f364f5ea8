"""Run a sweep in a folder: skip what is finished, run the rest, record each task as it ends."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from v2gctl.sweep import results
from v2gctl.sweep.executors import Executor
from v2gctl.sweep.tasks import SweepTask

#: The tidy table is rewritten at most this often while a sweep runs (and once at its end).
TABLE_INTERVAL_S = 2.0


@dataclass
class SweepOutcome:
    """What a run of a sweep did, and the grid's rows (this run's and earlier runs')."""

    folder: Path
    total: int
    skipped: int
    ran: int = 0
    failed: int = 0
    table: Path | None = None
    #: The tidy rows of this grid's tasks (see :func:`v2gctl.sweep.results.records_frame`).
    frame: Any = field(default=None, repr=False)
    #: Their summary over seeds (:func:`v2gctl.sweep.results.summarize`).
    summary: Any = field(default=None, repr=False)


def run_sweep(
    tasks: Sequence[SweepTask],
    folder: Path,
    executor: Executor,
    *,
    grid: dict[str, Any] | None = None,
    on_start: Callable[[int, int], None] | None = None,
    on_record: Callable[[dict[str, Any]], None] | None = None,
) -> SweepOutcome:
    """Run the tasks of ``tasks`` not yet finished in ``folder`` on ``executor``.

    ``on_start(to_run, skipped)`` is called once before the first task, ``on_record`` after
    each. A failed task is recorded with its error and the sweep goes on; an interrupted sweep
    keeps every record written so far, and the next run starts where it stopped.
    """
    from v2gctl.outputs import write_csv, write_json
    from v2gctl.run_files import versions

    folder.mkdir(parents=True, exist_ok=True)
    done = results.finished_ids(folder)
    todo = [t for t in tasks if t.task_id not in done]
    outcome = SweepOutcome(folder, total=len(tasks), skipped=len(tasks) - len(todo))
    write_json(
        folder / results.SWEEP_FILE,
        {
            **(grid or {}),
            "executor": executor.name,
            "workers": executor.workers,
            "task_ids": [t.task_id for t in tasks],
            "versions": versions(),
        },
    )
    if on_start:
        on_start(len(todo), outcome.skipped)
    last_write = time.monotonic()

    def record(rec: dict[str, Any]) -> None:
        nonlocal last_write
        results.append_record(folder, rec)
        outcome.ran += 1
        outcome.failed += rec["status"] != "ok"
        if on_record:
            on_record(rec)
        if time.monotonic() - last_write > TABLE_INTERVAL_S:
            _write_table(folder, ids)
            last_write = time.monotonic()

    ids = {t.task_id for t in tasks}
    try:
        executor.run(todo, record)
    finally:
        outcome.table = _write_table(folder, ids)
    records = [r for r in results.read_records(folder) if r["task_id"] in ids]
    outcome.frame = results.records_frame(records)
    outcome.summary = results.summarize(outcome.frame)
    write_csv(folder / results.SUMMARY_FILE, outcome.summary)
    return outcome


def _write_table(folder: Path, ids: set[str]) -> Path | None:
    """The tidy table of this grid's tasks (a folder's log may hold other grids' too)."""
    records = [r for r in results.read_records(folder) if r["task_id"] in ids]
    if not records:
        return None
    return results.write_table(folder, results.records_frame(records))
