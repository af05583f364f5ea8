import json
import subprocess
import sys

import pytest
from click.testing import CliRunner

from v2gctl.cli import main


def run(args, **kw):
    return CliRunner().invoke(main, args, catch_exceptions=False, **kw)


def test_simulate_json_has_paper_keys(tmp_path):
    out = tmp_path / "run"
    result = run(
        [
            "simulate",
            "--controller",
            "none",
            "--profile",
            "mild",
            "--hubs",
            "890",
            "--no-ev-constraints",
            "--format",
            "json",
            "--output",
            str(out),
        ]
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert {"mean", "min", "max", "violation_hours"} <= set(data["summary"])
    assert data["summary"]["violation_hours"] == 13
    assert (out / "hourly.csv").is_file() and (out / "voltages.csv").is_file()
    saved = json.loads((out / "summary.json").read_text())
    assert saved["summary"] == data["summary"]


def test_existing_output_needs_force(tmp_path):
    out = tmp_path / "run"
    args = ["simulate", "--no-ev-constraints", "--format", "json", "--output", str(out)]
    assert run(args).exit_code == 0
    before = (out / "hourly.csv").read_bytes()
    refused = run(args)
    assert refused.exit_code == 2
    assert "--force" in refused.stderr
    assert (out / "hourly.csv").read_bytes() == before
    assert run([*args, "--force"]).exit_code == 0


def test_same_seed_byte_identical_files(tmp_path):
    for name in ("a", "b"):
        args = [
            "simulate",
            "--no-ev-constraints",
            "--format",
            "csv",
            "--hubs",
            "890,844",
            "--output",
            str(tmp_path / name),
        ]
        assert run(args).exit_code == 0
    for f in ("hourly.csv", "voltages.csv"):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes()


@pytest.mark.parametrize(
    "args, message",
    [
        (["--hubs", "999"], "valid buses: 800"),
        (["--hubs", "890,890"], "listed twice"),
        (["--profile", "nope"], "shipped name (aggressive, mild)"),
        (["--controller", "dropo"], "unknown controller 'dropo'"),
        (["--feeder", "/no/such.dss"], "neither a shipped feeder"),
        (["--option", "novalue"], "not KEY=VALUE"),
        (["--p-max", "-5"], "p_max_kw -5.0 must be in"),
    ],
)
def test_bad_input_one_line_exit_2(args, message, tmp_path):
    result = run(["simulate", "--no-ev-constraints", "--output", str(tmp_path / "x"), *args])
    assert result.exit_code == 2
    assert message in result.stderr
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr


def test_help_does_not_import_heavy_modules():
    code = (
        "import sys; from click.testing import CliRunner; from v2gctl.cli import main;"
        "r = CliRunner().invoke(main, ['--help']); assert r.exit_code == 0;"
        "r = CliRunner().invoke(main, ['simulate', '--help']); assert r.exit_code == 0;"
        "heavy = [m for m in ('torch', 'stable_baselines3', 'opendssdirect', 'pandas',"
        " 'matplotlib', 'gymnasium') if m in sys.modules]; print(heavy)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
