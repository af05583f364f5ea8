"""The resumable row cache of generated documents (v2gctl.day_rows) and feeders_doc's use of it."""

from __future__ import annotations

import json

import pytest

from v2gctl import day_rows, feeders_doc
from v2gctl.day_rows import DayTask, check_workers, read_rows, run_rows
from v2gctl.simulation import DaySimulator, Scenario

MILD = Scenario(feeder="ieee34", profile="mild", hubs=("890",), ev_constraints=False)
TASKS = [DayTask(MILD, "none"), DayTask(MILD, "droop")]


def summary_figures(result, base_kv):
    return {"hours": int(result.summary["violation_hours"]), "nodes": len(base_kv)}


def dying_figures(result, base_kv):
    """Figures whose worker dies on the droop day (as an out-of-memory kill would end it)."""
    import os

    if result.controller == "droop":
        os._exit(1)
    return summary_figures(result, base_kv)


def run(folder, tasks=TASKS, **kw):
    lines = []
    records = run_rows(tasks, folder, summary_figures, log=lines.append, **kw)
    return records, lines


def test_a_second_run_reuses_every_row_and_gives_the_same_records(tmp_path):
    first, lines = run(tmp_path)
    assert lines[0].startswith("2 rows: 0 cached") and len(lines) == 3  # a line per row run
    sim = DaySimulator(MILD)  # the rows are the simulator's days
    direct = [sim.run(sim.make_controller(t.controller, {})).summary for t in TASKS]
    assert [r["figures"]["hours"] for r in first] == [s["violation_hours"] for s in direct]
    assert first[0]["figures"]["hours"] == 13  # the paper's baseline
    assert all(r["figures"]["nodes"] == 95 and r["error"] == "" for r in first)
    again, lines = run(tmp_path)
    assert lines == [f"2 rows: 2 cached in {tmp_path}, 0 to run"]
    assert again == first
    assert len((tmp_path / day_rows.ROWS_FILE).read_text().splitlines()) == 2


def test_rows_are_recomputed_when_the_code_or_the_figures_change(tmp_path, monkeypatch):
    run(tmp_path)
    monkeypatch.setattr(day_rows, "code_fingerprint", lambda: "other code")
    _, lines = run(tmp_path)
    assert lines[0].startswith("2 rows: 0 cached")
    other = run_rows(TASKS[:1], tmp_path, feeders_doc.day_figures, log=lambda line: None)
    assert set(other[0]["figures"]) == {"all", "primary", "energy_discharged_kwh"}
    assert len(read_rows(tmp_path)) == 5  # 2 + 2 + 1: nothing reused across keys


def test_only_the_missing_row_runs_and_a_torn_line_is_ignored(tmp_path):
    run(tmp_path, tasks=TASKS[:1])
    with (tmp_path / day_rows.ROWS_FILE).open("a") as out:
        out.write('{"key": "cut sh')  # a run killed mid-write
    records, lines = run(tmp_path)
    assert lines[0].startswith("2 rows: 1 cached") and "droop" in lines[1]
    assert [r["controller"] for r in records] == ["none", "droop"]


def test_a_failing_day_is_a_record_with_its_error(tmp_path):
    (record,), _ = run(tmp_path, tasks=[DayTask(MILD, "droop", (("curve", "nope"),))])
    assert record["figures"] is None and "curve" in record["error"]


def test_the_fingerprint_covers_the_sources_but_not_the_presentation():
    fingerprint = day_rows.code_fingerprint()
    assert fingerprint == day_rows.code_fingerprint() and len(fingerprint) == 20
    assert "feeders_doc.py" in day_rows.PRESENTATION and "engine.py" not in day_rows.PRESENTATION


@pytest.mark.parametrize("text", ["0", "3", "-1", "x", "1.5", ""])
def test_workers_outside_one_to_the_cpu_count_are_refused(text, monkeypatch):
    monkeypatch.setattr(day_rows.os, "cpu_count", lambda: 2)
    with pytest.raises(ValueError, match=rf"^--workers {text!r} is not valid; valid: an integer "
                       r"from 1 to 2$"):  # fmt: skip
        check_workers(text)


def test_workers_in_range_are_accepted(monkeypatch):
    monkeypatch.setattr(day_rows.os, "cpu_count", lambda: 2)
    assert [check_workers(t) for t in ("1", "2", " 2")] == [1, 2, 2]


def test_feeders_doc_refuses_bad_workers_in_one_line_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "feeders.md"
    code = feeders_doc.main(["--workers", "0", "--output", str(out), "--folder", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and not out.exists() and not (tmp_path / day_rows.ROWS_FILE).exists()
    assert err.count("\n") == 1 and err.startswith("v2gctl: error: --workers '0' is not valid")


@pytest.mark.slow
def test_two_workers_give_the_records_of_one(tmp_path):
    one, _ = run(tmp_path / "one")
    two, _ = run(tmp_path / "two", workers=2)
    assert [r["figures"] for r in two] == [r["figures"] for r in one]
    assert json.loads((tmp_path / "two" / day_rows.ROWS_FILE).read_text().splitlines()[0])["key"]


@pytest.mark.slow
def test_a_dead_worker_fails_its_rows_without_caching_them(tmp_path):
    records = run_rows(TASKS, tmp_path, dying_figures, workers=2, log=lambda line: None)
    dead = [r for r in records if r["error"]]
    assert dead and all(r["error"].startswith("worker failed:") for r in dead)
    assert "droop" in {r["controller"] for r in dead}
    kept = read_rows(tmp_path)  # only days that finished in a live worker are kept
    assert all(not r["error"] for r in kept.values()) and len(kept) == 2 - len(dead)


def test_the_figures_key_is_the_functions_code_not_its_place_in_the_file():
    namespace: dict = {}
    exec("def f(r, kv):\n    return {'n': len(kv)}\n", namespace)
    moved: dict = {}
    exec("\n\n\ndef f(r, kv):\n    return {'n': len(kv)}\n", moved)
    other: dict = {}
    exec("def f(r, kv):\n    return {'n': len(kv) + 1}\n", other)
    digest = day_rows.code_digest
    assert digest(namespace["f"].__code__) == digest(moved["f"].__code__)
    assert digest(namespace["f"].__code__) != digest(other["f"].__code__)
