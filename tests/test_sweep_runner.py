"""Running a sweep in a folder: failures recorded, finished tasks skipped, interruptions kept."""

from __future__ import annotations

import json

import pytest

from v2gctl.sweep import results
from v2gctl.sweep.executors import SerialExecutor
from v2gctl.sweep.grid import SweepGrid
from v2gctl.sweep.runner import run_sweep


def _grid(**kw):
    base = {
        "controllers": ("none", "droop"),
        "ev_constraints": (False,),
        "seeds": (0, 1),
        "options": {"droop": {"no_such_option": "1"}},
    }
    return SweepGrid(**{**base, **kw})


def test_failures_are_recorded_and_the_sweep_goes_on(tmp_path):
    grid = _grid()
    seen = []
    outcome = run_sweep(
        grid.tasks(), tmp_path, SerialExecutor(), grid=grid.as_dict(), on_record=seen.append
    )
    assert (outcome.total, outcome.ran, outcome.failed, outcome.skipped) == (4, 4, 2, 0)
    frame = outcome.frame.set_index("controller")
    assert (frame.loc["droop", "status"] == "failed").all()
    assert frame.loc["droop", "error"].str.contains("no_such_option").all()
    assert (frame.loc["none", "status"] == "ok").all()
    assert frame.loc["none", "violation_hours"].tolist() == [13, 13]
    assert len(seen) == 4
    summary = outcome.summary.set_index("controller")
    assert summary.loc["droop", "failed"] == 2 and summary.loc["droop", "seeds"] == 0
    for name in (results.SWEEP_FILE, results.TASKS_FILE, results.SUMMARY_FILE):
        assert (tmp_path / name).is_file()
    assert outcome.table is not None and outcome.table.is_file()
    saved = json.loads((tmp_path / results.SWEEP_FILE).read_text())
    assert saved["task_ids"] == [t.task_id for t in grid.tasks()]
    assert saved["grid"]["controllers"] == ["none", "droop"]


def test_a_rerun_skips_finished_tasks_and_retries_failed_ones(tmp_path):
    run_sweep(_grid().tasks(), tmp_path, SerialExecutor())
    fixed = _grid(options={})  # the droop options fixed: other tasks, run now
    again = run_sweep(fixed.tasks(), tmp_path, SerialExecutor())
    assert (again.skipped, again.ran, again.failed) == (2, 2, 0)
    assert (again.frame["status"] == "ok").all() and len(again.frame) == 4
    same = run_sweep(fixed.tasks(), tmp_path, SerialExecutor())
    assert (same.skipped, same.ran) == (4, 0)
    # The folder keeps the failed tasks of the first grid as well.
    assert len(results.load_sweep(tmp_path)) == 6


def test_an_interrupted_sweep_keeps_what_finished(tmp_path):
    grid = _grid(options={})
    count = 0

    def interrupt(record):
        nonlocal count
        count += 1
        if count == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(grid.tasks(), tmp_path, SerialExecutor(), on_record=interrupt)
    assert len(results.finished_ids(tmp_path)) == 3
    assert (tmp_path / results.RESULTS_CSV).is_file() or (
        tmp_path / results.RESULTS_PARQUET
    ).is_file()
    rest = run_sweep(grid.tasks(), tmp_path, SerialExecutor())
    assert (rest.skipped, rest.ran) == (3, 1)
