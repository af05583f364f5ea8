"""Results a user can trust (issue 15): nothing a controller, a fault or a rerun does may
change a result silently."""

from __future__ import annotations

import errno
import io
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from click.testing import CliRunner

from v2gctl import outputs
from v2gctl.cli import main
from v2gctl.comparison import run_comparison
from v2gctl.controllers.base import FleetView, Observation
from v2gctl.errors import ConfigError, PluginError
from v2gctl.simulation import DaySimulator, Scenario

NORMALISER = """
import numpy as np
from v2gctl.controllers.base import Controller

class Normaliser(Controller):
    '''A plugin written from the docs that normalises the day's shape in place.'''

    def act(self, observation):
        shape = self.context.profile.load_multiplier
        shape /= shape.max()
        return np.zeros((self.context.n_hubs, 2))
"""

ROWS = """
import numpy as np
from v2gctl.controllers.base import Controller

class PRowQRow(Controller):
    '''P in row 0 and Q in row 1: shape (2, n_hubs), the transpose of the contract.'''

    def act(self, observation):
        n = self.context.n_hubs
        return np.vstack([np.full(n, 0.8), np.zeros(n)])
"""


def invoke(args):
    return CliRunner().invoke(main, [str(a) for a in args], prog_name="v2gctl")


@pytest.fixture
def plugin_modules(tmp_path, monkeypatch):
    """Plugin modules importable as ``module:Class``."""
    root = tmp_path / "mods"
    root.mkdir()
    monkeypatch.syspath_prepend(str(root))
    for name, source in {"normaliser": NORMALISER, "prowqrow": ROWS}.items():
        (root / f"{name}.py").write_text(source)
        monkeypatch.delitem(sys.modules, name, raising=False)
    return root


# -- 1. shared arrays are read-only -----------------------------------------------------------
def test_a_plugin_cannot_change_the_profile_and_compare_does_not_depend_on_order(plugin_modules):
    scenario = Scenario(ev_constraints=False)
    rows = {}
    for order in (["droop", "normaliser:Normaliser"], ["normaliser:Normaliser", "droop"]):
        comparison = run_comparison(scenario, order, ev_settings=(False,))
        rows[tuple(order)] = {r.controller: r for r in comparison.rows}
    first, second = rows.values()
    assert first["droop"].summary == second["droop"].summary
    assert first["droop"].summary["violation_hours"] == 5  # the published droop row
    for row in (first["normaliser:Normaliser"], second["normaliser:Normaliser"]):
        assert not row.ok
        assert "controller 'normaliser:Normaliser'" in row.error
        assert "hour 6" in row.error and "read-only" in row.error
    lam = first["droop"].result.hourly["load_multiplier"].to_numpy()
    assert lam.max() == pytest.approx(1.5)  # the mild day, not the normalised one


def test_observation_fleet_and_context_arrays_are_read_only_views():
    sim = DaySimulator(Scenario(hubs=("890", "844")))
    ctx = sim.context()
    owner = np.array([1.0, 0.9])
    obs = Observation(0, 1.0, np.ones(3), owner)
    view = FleetView(owner, owner, owner, owner)
    arrays = [
        ctx.profile.load_multiplier,
        ctx.profile.participation,
        ctx.profile.v2g_active,
        *ctx.hub_node_indices,
        obs.node_voltages_pu,
        obs.hub_voltages_pu,
        view.plugged_in,
        view.mean_soc,
        view.p_discharge_avail_kw,
        view.p_charge_avail_kw,
    ]
    for values in arrays:
        with pytest.raises(ValueError, match="read-only"):
            values[0] = 0
    owner[0] = 0.5  # the simulator's own arrays stay writable
    assert obs.hub_voltages_pu[0] == 0.5
    sim.supply.reset(0)
    sim.supply.start_hour(8, 0.5, 1.0)
    fleet = sim.supply.view()
    with pytest.raises(ValueError, match="read-only"):
        fleet.mean_soc[:] = 1.0


# -- 2. only the documented action shapes -----------------------------------------------------
def test_a_p_row_q_row_action_is_refused_not_reshaped(plugin_modules):
    sim = DaySimulator(Scenario(hubs=("890", "844", "832"), ev_constraints=False))
    ctrl = sim.make_controller("prowqrow:PRowQRow")
    with pytest.raises(PluginError) as info:
        sim.run(ctrl, name="prowqrow:PRowQRow")
    message = str(info.value)
    assert "controller 'prowqrow:PRowQRow'" in message and "hour 6" in message
    assert "shape (2, 3); expected a real array of shape (3, 2)" in message


@pytest.mark.parametrize(
    ("n_hubs", "shape", "ok"),
    [(1, (1, 2), True), (1, (2,), True), (2, (2, 2), True), (2, (4,), False), (3, (6,), False),
     (1, (2, 1), False), (1, (1, 1, 2), False), (2, (1, 4), False)],
)  # fmt: skip
def test_accepted_action_shapes(n_hubs, shape, ok):
    from v2gctl.actions import checked_action as _checked_action

    action = np.linspace(-2, 2, int(np.prod(shape))).reshape(shape)
    if ok:
        checked = _checked_action(action, n_hubs)
        assert checked.shape == (n_hubs, 2)
        assert np.array_equal(checked, np.clip(action.reshape(n_hubs, 2), -1, 1))
    else:
        with pytest.raises(PluginError, match=rf"shape \({shape[0]},"):
            _checked_action(action, n_hubs)


# -- 3. a rerun replaces the folder whole -----------------------------------------------------
SIM = ["simulate", "--no-ev-constraints", "--format", "json"]


def test_force_rerun_clears_what_it_does_not_write_and_report_takes_no_stale_days(tmp_path):
    out = tmp_path / "run"
    assert invoke([*SIM, "--days", "2", "--output", out]).exit_code == 0
    days = (out / "days.csv").read_bytes()
    assert invoke([*SIM, "--output", out, "--force"]).exit_code == 0
    assert not (out / "days.csv").exists()
    assert sorted(p.name for p in out.iterdir()) == ["hourly.csv", "summary.json", "voltages.csv"]
    assert [p.name for p in tmp_path.iterdir()] == ["run"]  # no staging or lock left
    # A days.csv that is not this run's (copied in by hand) is refused by report.
    (out / "days.csv").write_bytes(days)
    result = invoke(["report", out])
    assert result.exit_code == 2
    assert "days.csv does not belong to this run" in result.stderr
    assert "Traceback" not in result.output


class _DiskFull(io.FileIO):
    """A file whose writes fail once ``budget`` files have been written (ENOSPC)."""

    budget = 1

    def write(self, data):
        if _DiskFull.budget <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        _DiskFull.budget -= 1
        return super().write(data)


def test_disk_full_mid_write_is_one_line_and_the_old_run_stays_whole(tmp_path, monkeypatch):
    out = tmp_path / "run"
    assert invoke([*SIM, "--output", out]).exit_code == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    real = os.fdopen
    full = lambda fd, mode: _DiskFull(fd, "wb") if mode == "wb" else real(fd, mode)  # noqa: E731
    monkeypatch.setattr("v2gctl.outputs.os.fdopen", full)
    result = invoke([*SIM, "--seed", "3", "--output", out, "--force"])
    assert result.exit_code == 2, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("v2gctl: error: cannot write "), lines
    assert "No space left on device" in lines[0] and "Traceback" not in result.output
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_failed_runs_leave_no_folders_behind(tmp_path, monkeypatch):
    (tmp_path / "boom.py").write_text(
        "from v2gctl.controllers.base import Controller\n"
        "class Boom(Controller):\n    def act(self, obs):\n        raise RuntimeError('boom')\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "boom", raising=False)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    for extra in ([], ["--output", work / "new" / "deeper"]):
        result = invoke([*SIM, "--controller", "boom:Boom", *extra])
        assert result.exit_code == 4, result.output
        assert list(work.iterdir()) == []


def test_a_named_force_folder_that_is_no_run_is_not_replaced(tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    result = invoke([*SIM, "--output", mine, "--force"])
    assert result.exit_code == 2
    assert "holds 'notes.txt' and no v2gctl run" in result.stderr
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]


# -- 4. default folder names and locks --------------------------------------------------------
def test_default_folders_tell_every_scenario_apart(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    outputs = {}
    for extra in (["--seed", "1"], ["--seed", "2"], ["--feeder", "ieee34mod2"], []):
        result = invoke(["simulate", "--format", "json", *extra])
        assert result.exit_code == 0, result.output
        record = json.loads(result.stdout)
        outputs[tuple(extra)] = record["output"]
        summary = json.loads((tmp_path / record["output"] / "summary.json").read_text())
        assert summary["scenario"] == record["scenario"]  # "results in" names this run
    assert len(set(outputs.values())) == 4
    again = json.loads(invoke(["simulate", "--format", "json", "--seed", "1"]).stdout)
    assert again["output"] == outputs[("--seed", "1")]  # the same run reuses its folder
    assert os.path.basename(again["output"]).startswith("none-mild-890-ev-")


def test_default_folder_hashes_the_whole_scenario_dict():
    base = Scenario().as_dict()
    names = {
        outputs.default_folder("simulate", ("none",), {"scenario": {**base, key: value}})
        for key, value in [("seed", 0), ("seed", 1), ("p_max_kw", 400.0), ("new_field", 1)]
    }
    assert len(names) == 4


def test_a_folder_another_live_run_writes_is_refused(tmp_path):
    target = tmp_path / "run"
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (tmp_path / ".run.lock").write_text(f"{live.pid}\n")
        result = invoke([*SIM, "--output", target])
        assert result.exit_code == 2
        assert f"being written by another v2gctl run (pid {live.pid})" in result.stderr
        assert not target.exists()
    finally:
        live.kill()
        live.wait()
    # The same lock once its run is dead (its pid gone) is stale: the run goes ahead.
    assert invoke([*SIM, "--output", target]).exit_code == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_leftovers_of_a_killed_run_are_cleared(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()  # fmt: skip
    (tmp_path / f".run.partial-{dead}").mkdir()
    (tmp_path / f".run.partial-{dead}" / "hourly.csv").write_text("half")
    with outputs.staged_output(tmp_path / "run", tmp_path / "unused", force=False) as out:
        outputs.write_json(out.staging / "summary.json", {"controller": "x", "summary": {}})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_result_files_and_folders_follow_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        with outputs.staged_output(tmp_path / "run", tmp_path / "unused", force=False) as out:
            outputs.write_json(out.staging / "summary.json", {"controller": "x", "summary": {}})
    finally:
        os.umask(old)
    assert (tmp_path / "run" / "summary.json").stat().st_mode & 0o777 == 0o640
    assert (tmp_path / "run").stat().st_mode & 0o777 == 0o750


def test_an_output_under_a_file_is_refused_before_simulating(tmp_path, monkeypatch):
    (tmp_path / "afile.txt").write_text("x")

    def never(*args, **kwargs):
        raise AssertionError("simulated before checking the output folder")

    monkeypatch.setattr(DaySimulator, "iter_days", never)
    result = invoke([*SIM, "--days", "365", "--output", tmp_path / "afile.txt" / "sub"])
    assert result.exit_code == 2, result.output
    assert result.stderr.startswith("v2gctl: error: output ")
    assert "afile.txt is a file, not a folder" in result.stderr
    refused = pytest.raises(ConfigError, match="is a file, not a folder")
    with refused, outputs.staged_output(None, tmp_path / "afile.txt" / "a" / "b", force=False):
        pass


# -- 5. a sweep folder holds one grid ---------------------------------------------------------
def test_a_sweep_into_a_folder_of_another_grid_needs_force(tmp_path):
    out = tmp_path / "sweep"
    args = ["sweep", "--workers", "1", "--format", "json", "--ev-constraints", "off"]
    args += ["--output", out]
    first = invoke([*args, "--seeds", "0"])
    assert first.exit_code == 0, first.output
    log = (out / "tasks.jsonl").read_bytes()
    refused = invoke([*args, "--seeds", "1"])
    assert refused.exit_code == 2
    assert "holds another grid (1 tasks, 0 of them in this grid of 1)" in refused.stderr
    assert (out / "tasks.jsonl").read_bytes() == log
    assert invoke([*args, "--seeds", "0"]).exit_code == 0  # the same grid resumes
    forced = invoke([*args, "--seeds", "0,1", "--force"])
    assert forced.exit_code == 0, forced.output
    assert json.loads(forced.stdout)["skipped"] == 1  # the shared task is reused
    import pandas as pd

    table = pd.read_csv(out / "results.csv")
    assert sorted(table["seed"]) == [0, 1]  # this grid's tasks only
    again = invoke([*args, "--seeds", "1", "--force"])
    assert sorted(pd.read_csv(out / "results.csv")["seed"]) == [1], again.output


def test_a_folder_that_cannot_be_written_is_refused_before_simulating(tmp_path, monkeypatch):
    """As in a read-only folder (which root, running the tests, could still write)."""
    real = type(tmp_path).mkdir

    def mkdir(self, *args, **kwargs):
        if ".partial-" in self.name:
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES))
        return real(self, *args, **kwargs)

    def never(*args, **kwargs):
        raise AssertionError("simulated before checking the output folder")

    monkeypatch.setattr(type(tmp_path), "mkdir", mkdir)
    monkeypatch.setattr(DaySimulator, "iter_days", never)
    result = invoke([*SIM, "--days", "365", "--output", tmp_path / "out" / "run"])
    assert result.exit_code == 2, result.output
    assert result.stderr.splitlines() == [
        f"v2gctl: error: output {tmp_path / 'out' / 'run'} cannot be written: Permission denied"
    ]
    assert list(tmp_path.iterdir()) == []


def test_a_sweep_folder_another_live_sweep_writes_is_refused(tmp_path):
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (tmp_path / ".sweep.lock").write_text(f"{live.pid}\n")
        args = [
            "sweep",
            "--workers",
            "1",
            "--ev-constraints",
            "off",
            "--output",
            tmp_path / "sweep",
        ]
        result = invoke(args)
        assert result.exit_code == 2, result.output
        assert f"being written by another v2gctl run (pid {live.pid})" in result.stderr
    finally:
        live.kill()
        live.wait()
