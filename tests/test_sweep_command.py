"""`v2gctl sweep` end to end: options and grid files, formats, resume, failures, exit codes."""

from __future__ import annotations

import io
import json

import pandas as pd
import pytest
from click.testing import CliRunner

from v2gctl.cli import main
from v2gctl.sweep import results


def run(args):
    """``args``: a list, or one string of space-separated words (no paths with spaces)."""
    words = args.split() if isinstance(args, str) else args
    return CliRunner().invoke(main, ["sweep", *words], catch_exceptions=False)


def test_sweep_json_summary_over_seeds_and_resume(tmp_path):
    out = tmp_path / "sweep"
    args = (
        "--profiles mild,aggressive --controllers none --ev-constraints on,off --seeds 0-2 "
        f"--fleet-size 40 --workers 1 --output {out} --format json"
    )
    first = run(args)
    assert first.exit_code == 0, first.output
    data = json.loads(first.stdout)
    assert (data["tasks"], data["ran"], data["skipped"], data["failed"]) == (12, 12, 0, 0)
    rows = {(r["profile"], r["ev_constraints"]): r for r in data["summary"]}
    assert set(rows) == {(p, e) for p in ("mild", "aggressive") for e in (True, False)}
    assert all(r["seeds"] == 3 for r in rows.values())
    # The paper's no-control baseline, and no spread over seeds without EVs.
    assert rows["mild", False]["violation_hours"] == 13
    assert rows["aggressive", False]["violation_hours"] == 17
    assert rows["mild", False]["mean_ci95"] == 0
    assert rows["mild", True]["fleet_size"] == 40 and rows["mild", False]["fleet_size"] is None
    assert "sweep" in first.stderr  # the progress bar goes to stderr
    frame = results.load_sweep(out)
    assert len(frame) == 12 and (frame["status"] == "ok").all()
    assert frame.loc[frame["ev_constraints"], "evs"].eq(40).all()
    again = run(args)
    assert json.loads(again.stdout)["skipped"] == 12 and json.loads(again.stdout)["ran"] == 0


def test_sweep_from_a_grid_file_as_csv_and_table(tmp_path):
    grid = tmp_path / "sweep.toml"
    grid.write_text(
        '[grid]\ncontrollers = ["none", "droop"]\nev_constraints = "off"\nseeds = [0, 1]\n'
        "load_scale = [1.0, 1.2]\n[scenario]\nhub_vminpu = 0.5\n"
    )
    out = tmp_path / "sweep"
    result = run(["--grid", str(grid), "--workers", "1", "--output", str(out), "--format", "csv"])
    assert result.exit_code == 0, result.output
    summary = pd.read_csv(io.StringIO(result.stdout))
    assert len(summary) == 4 and (summary["hub_vminpu"] == 0.5).all()
    assert (summary["seeds"] == 2).all()
    by = summary.set_index(["controller", "load_scale"])
    # More load, lower voltage; droop lifts the day's mean over no control.
    assert by.loc[("none", 1.2), "mean"] < by.loc[("none", 1.0), "mean"]
    assert by.loc[("droop", 1.0), "mean"] > by.loc[("none", 1.0), "mean"]
    # A sub-grid is another grid: refused without --force, its tasks reused with it.
    sub = ["--grid", str(grid), "--seeds", "0", "--workers", "1", "--output", str(out)]
    assert run(sub).exit_code == 2
    table = run([*sub, "--force"])
    assert table.exit_code == 0, table.output
    assert "mean±95 % CI over seeds" in table.stdout and "finished earlier" in table.stdout


def test_sweep_records_failures_and_goes_on(tmp_path):
    out = tmp_path / "sweep"
    result = run(
        "--controllers none,sac --hubs 844 --ev-constraints off "
        f"--workers 1 --output {out} --format json"
    )  # no SAC policy is shipped for hub 844: that task fails (a bad option fails up front)
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["failed"] == 1
    assert "no shipped SAC policy" in result.stderr and "1 task(s) failed" in result.stderr
    frame = results.load_sweep(out).set_index("controller")
    assert frame.loc["sac", "status"] == "failed" and frame.loc["none", "status"] == "ok"


def test_sweep_exit_codes(tmp_path):
    every_failed = run(
        f"--controllers sac --hubs 844 --ev-constraints off --workers 1 --output {tmp_path / 'a'}"
    )
    assert every_failed.exit_code == 4 and "every task of the sweep failed" in every_failed.stderr
    bad = run(["--seeds", "9-1", "--output", str(tmp_path / "b")])
    assert bad.exit_code == 2 and "--seeds = '9-1' is not valid" in bad.stderr
    grid = tmp_path / "bad.toml"
    grid.write_text("[grid]\nprofile = ['mild']\n")
    bad_file = run(["--grid", str(grid)])
    assert bad_file.exit_code == 2
    assert f"grid {grid}: unknown field grid.profile; valid: profiles" in bad_file.stderr
    other = tmp_path / "other"
    other.mkdir()
    (other / "x.txt").write_text("mine")
    refused = run(["--ev-constraints", "off", "--output", str(other)])
    assert refused.exit_code == 2 and "pass --force" in refused.stderr


@pytest.mark.parametrize("command", ["sweep", "compare", "simulate", "train"])
def test_help_keeps_the_default_folder_on_one_line(command: str) -> None:
    for width in range(50, 131, 3):
        result = CliRunner().invoke(main, [command, "--help"], terminal_width=width)
        assert result.exit_code == 0, result.output
        assert "v2gctl-runs/" in result.output
        assert not any(line.endswith("v2gctl-") for line in result.output.splitlines()), width
