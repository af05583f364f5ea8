"""The same command with the same seed: byte-identical result files and stdout.

Wall-clock times are the documented exception (README "Reproducibility"): the sweep's
``seconds`` column, ``train_wall_s`` in policy.json, monitor.csv and the SB3 zip files.
"""

from __future__ import annotations

import csv
import io
import json

import pytest
from click.testing import CliRunner

from v2gctl.cli import main


def twice(tmp_path, args: list[str]) -> list[tuple[str, dict[str, bytes]]]:
    """Run ``args`` into two fresh folders; (stdout with the folder masked, files) of each."""
    out = []
    for name in ("a", "b"):
        folder = tmp_path / name
        result = CliRunner().invoke(main, [*args, "--output", str(folder)])
        assert result.exit_code == 0, result.output
        files = {
            str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()
        }
        out.append((result.stdout.replace(str(folder), "OUT"), files))
    return out


def assert_same(runs, *, skip=()) -> None:
    (out_a, files_a), (out_b, files_b) = runs
    assert out_a == out_b
    assert files_a.keys() == files_b.keys() and files_a
    for name in files_a:
        if name not in skip:
            assert files_a[name] == files_b[name], name


def test_simulate_with_ev_fleet_same_seed_same_bytes(tmp_path):
    args = ["simulate", "--controller", "droop", "--seed", "7", "--format", "json"]
    assert_same(twice(tmp_path, args))


def test_simulate_seed_changes_the_fleet(tmp_path):
    """The seed matters (so the test above is not trivially true)."""
    runs = [
        CliRunner().invoke(
            main, ["simulate", "--seed", s, "--format", "json", "--output", str(tmp_path / s)]
        )
        for s in ("1", "2")
    ]
    assert runs[0].exit_code == runs[1].exit_code == 0
    a, b = (json.loads(r.stdout)["summary"] for r in runs)
    assert a["end_mean_soc"] != b["end_mean_soc"]


def test_compare_same_seed_same_bytes(tmp_path):
    args = ["compare", "--controllers", "none,droop", "--seed", "3", "--format", "json"]
    runs = twice(tmp_path, args)
    assert_same(runs)
    assert "compare.json" in runs[0][1]


def _without_seconds(blob: bytes) -> list[dict[str, str]]:
    rows = list(csv.DictReader(io.StringIO(blob.decode())))
    for row in rows:
        assert float(row.pop("seconds")) >= 0
    return rows


def test_sweep_same_seeds_same_results(tmp_path):
    """results.csv is identical but for its seconds column; the rest byte for byte."""
    args = ["sweep", "--controllers", "none,droop", "--seeds", "0-1", "--workers", "2",
            "--format", "json"]  # fmt: skip
    runs = twice(tmp_path, args)
    assert_same(runs, skip=("results.csv", "tasks.jsonl"))
    (_, a), (_, b) = runs
    assert _without_seconds(a["results.csv"]) == _without_seconds(b["results.csv"])
    assert len(_without_seconds(a["results.csv"])) == 4


@pytest.mark.slow
def test_train_same_seed_same_weights_and_stdout(tmp_path):
    args = ["train", "--phase1", "--steps", "120", "--seed", "5", "--net-arch", "16,16",
            "--batch-size", "16", "--learning-starts", "40", "--checkpoint-every", "1000",
            "--no-progress", "--format", "json"]  # fmt: skip
    runs = twice(tmp_path, args)
    timed = ("policy.json", "monitor.csv", "model.zip", "command.txt")
    assert_same(runs, skip=timed)
    (_, a), (_, b) = runs
    assert a["policy.pt"] == b["policy.pt"] and a["training_curve.png"] == b["training_curve.png"]
    meta_a, meta_b = (json.loads(f["policy.json"]) for f in (a, b))
    meta_a.pop("train_wall_s"), meta_b.pop("train_wall_s")
    assert meta_a == meta_b


def test_multi_day_simulate_same_seed_same_bytes(tmp_path):
    args = ["simulate", "--controller", "droop", "--days", "3", "--seed", "2", "--format", "json"]
    assert_same(twice(tmp_path, args))
