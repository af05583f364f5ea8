"""`v2gctl controllers`, and a third-party controller run by `v2gctl simulate` in a subprocess."""

from __future__ import annotations

import csv
import io
import json
import os
import subprocess
import sys

import pytest
from click.testing import CliRunner

from v2gctl.cli import main

PLUGIN = """
import numpy as np
from v2gctl.controllers.base import Controller

class FullQ(Controller):
    description = "every hub injects its full reactive rating"

    def act(self, observation):
        return np.column_stack([np.zeros(self.context.n_hubs), np.ones(self.context.n_hubs)])
"""
BROKEN = "raise ImportError('this plugin needs libquantum')\n"


@pytest.fixture
def plugins(plugin_dist):
    return plugin_dist(
        "acme-ctl",
        "2.0.1",
        {"acme_fullq": PLUGIN, "acme_broken": BROKEN},
        {"fullq": "acme_fullq:FullQ", "busted": "acme_broken:Busted"},
    )


def test_json_lists_every_controller_with_source_and_load_state(plugins):
    result = CliRunner().invoke(main, ["controllers", "--format", "json"])
    assert result.exit_code == 0, result.output
    rows = {r["name"]: r for r in json.loads(result.output)}
    assert rows["droop"]["loads"] and rows["none"]["loads"]
    assert rows["fullq"] == {
        "name": "fullq",
        "target": "acme_fullq:FullQ",
        "distribution": "acme-ctl",
        "version": "2.0.1",
        "loads": True,
        "error": "",
        "description": "every hub injects its full reactive rating",
    }
    busted = rows["busted"]
    assert not busted["loads"]
    assert "acme-ctl 2.0.1" in busted["error"] and "libquantum" in busted["error"]


def test_csv_and_table(plugins):
    out = CliRunner().invoke(main, ["controllers", "--format", "csv"]).output
    rows = {r["name"]: r for r in csv.DictReader(io.StringIO(out))}
    assert rows["busted"]["loads"] == "False" and rows["droop"]["loads"] == "True"
    table = CliRunner().invoke(main, ["controllers"], terminal_width=200)
    assert table.exit_code == 0
    assert "busted" in table.output and "acme-ctl 2.0.1" in table.output
    assert "libquantum" in table.output


def _cli(args: list[str], pythonpath: str, cwd) -> subprocess.CompletedProcess:
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([pythonpath, os.environ.get("PYTHONPATH", "")]),
    }
    return subprocess.run(
        [sys.executable, "-m", "v2gctl", *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd,
        timeout=120,
    )


@pytest.mark.slow
def test_simulate_runs_a_third_party_controller_while_a_broken_one_is_installed(plugins, tmp_path):
    common = ["--no-ev-constraints", "--format", "json", "--force"]
    runs = {}
    for name in ("none", "fullq", "droop"):
        out = tmp_path / name
        proc = _cli(
            ["simulate", "--controller", name, "--output", str(out), *common],
            str(plugins),
            tmp_path,
        )
        assert proc.returncode == 0, proc.stderr
        runs[name] = json.loads(proc.stdout)["summary"]
    # Full reactive support at 890 lifts the feeder above the no-control day.
    assert runs["fullq"]["mean"] > runs["none"]["mean"] + 0.005
    assert runs["droop"]["violation_hours"] < runs["none"]["violation_hours"]
    broken = _cli(["simulate", "--controller", "busted", *common], str(plugins), tmp_path)
    assert broken.returncode == 4
    assert "acme-ctl 2.0.1" in broken.stderr and "libquantum" in broken.stderr
    assert "Traceback" not in broken.stderr
