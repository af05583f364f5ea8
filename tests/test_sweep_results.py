"""The sweep folder: task log, tidy table, confidence intervals, summary, load_sweep."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from v2gctl.errors import ConfigError
from v2gctl.simulation import Scenario
from v2gctl.sweep import results as r
from v2gctl.sweep.tasks import SweepTask, task_record


def _record(seed=0, controller="none", status="ok", mean=0.96, **kw):
    task = SweepTask(Scenario(seed=seed, **kw), controller)
    summary = {"mean": mean, "violation_hours": 13, "worst_bus": "890"} if status == "ok" else {}
    error = "" if status == "ok" else "boom"
    return task_record(task, status=status, summary=summary, error=error, seconds=0.1)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=2, max_size=30))
def test_confidence_half_width_is_students_t(values):
    x = np.asarray(values)
    half = r.confidence_half_width(values)
    sem = x.std(ddof=1) / math.sqrt(len(x))
    if sem == 0:
        assert half == 0
        return
    lo, hi = stats.t.interval(0.95, len(x) - 1, loc=x.mean(), scale=sem)
    assert half >= 0
    assert math.isclose(half, (hi - lo) / 2, rel_tol=1e-9, abs_tol=1e-12)


def test_confidence_half_width_needs_two_values():
    assert math.isnan(r.confidence_half_width([1.0]))
    assert math.isnan(r.confidence_half_width([]))


def test_task_log_keeps_the_latest_record_and_skips_a_torn_line(tmp_path):
    failed = _record(seed=1, status="failed")
    r.append_record(tmp_path, _record(seed=0))
    r.append_record(tmp_path, failed)
    with open(tmp_path / r.TASKS_FILE, "a") as fh:
        fh.write('{"task_id": "abc", "stat')  # an interrupted write
    assert r.finished_ids(tmp_path) == {_record(seed=0)["task_id"]}
    r.append_record(tmp_path, _record(seed=1))  # the failed task, run again
    records = r.read_records(tmp_path)
    assert [x["scenario"]["seed"] for x in records] == [0, 1]
    assert all(x["status"] == "ok" for x in records)
    assert r.finished_ids(tmp_path) == {x["task_id"] for x in records}


def test_records_frame_is_tidy_and_ordered():
    records = [_record(seed=s, controller=c) for s in (2, 0, 1) for c in ("none", "droop")]
    records.append(_record(seed=3, controller="droop", status="failed"))
    frame = r.records_frame(records)
    assert len(frame) == 7 and frame["task_id"].is_unique
    assert list(frame.columns[:3]) == ["task_id", "status", "controller"]
    assert list(frame.columns[-2:]) == ["error", "seconds"]
    assert frame["controller"].tolist() == ["droop"] * 4 + ["none"] * 3
    assert frame["seed"].tolist() == [0, 1, 2, 3, 0, 1, 2]
    assert frame.loc[frame["status"] == "failed", "error"].tolist() == ["boom"]
    assert frame["hubs"].eq("890").all() and frame["fleet_size"].isna().all()
    shuffled = r.records_frame(records[::-1])
    pd.testing.assert_frame_equal(frame, shuffled)


def test_summarize_over_seeds():
    records = [
        _record(seed=s, controller="droop", mean=m) for s, m in enumerate((0.95, 0.97, 0.99))
    ]
    records += [_record(seed=0, controller="none"), _record(seed=1, status="failed")]
    summary = r.summarize(r.records_frame(records)).set_index("controller")
    droop, none = summary.loc["droop"], summary.loc["none"]
    assert droop["seeds"] == 3 and droop["failed"] == 0
    assert droop["mean"] == pytest.approx(0.97)
    assert droop["mean_ci95"] == pytest.approx(r.confidence_half_width([0.95, 0.97, 0.99]))
    assert droop["violation_hours_ci95"] == 0
    assert none["seeds"] == 1 and none["failed"] == 1 and math.isnan(none["mean_ci95"])
    assert "worst_bus" not in summary.columns  # not a number: not averaged


def test_write_table_and_load_sweep(tmp_path):
    records = [_record(seed=s) for s in range(3)]
    for rec in records:
        r.append_record(tmp_path, rec)
    frame = r.load_sweep(tmp_path)
    path = r.write_table(tmp_path, frame)
    assert path.name == (r.RESULTS_PARQUET if r.table_format() == "parquet" else r.RESULTS_CSV)
    back = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    assert back["task_id"].tolist() == frame["task_id"].tolist()
    assert back["mean"].tolist() == frame["mean"].tolist()
    with pytest.raises(ConfigError, match=r"holds no tasks\.jsonl"):
        r.load_sweep(tmp_path / "nothing")


def test_records_survive_json(tmp_path):
    rec = _record()
    rec["summary"]["numpy"] = np.float64(0.5)
    r.append_record(tmp_path, rec)
    assert json.loads((tmp_path / r.TASKS_FILE).read_text())["summary"]["numpy"] == 0.5


def test_open_sweep_folder(tmp_path):
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match="not empty; pass --force"):
        r.open_sweep_folder(other, tmp_path / "default", force=False)
    assert r.open_sweep_folder(other, tmp_path / "default", force=True) == other
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    r.append_record(sweep, _record())
    assert r.open_sweep_folder(sweep, tmp_path / "default", force=False) == sweep
    assert r.open_sweep_folder(None, tmp_path / "default", force=False).is_dir()
