"""Executors: the same numbers serially, in local worker processes and on Ray."""

from __future__ import annotations

import sys
import textwrap

import pandas as pd
import pytest

from v2gctl.errors import ConfigError
from v2gctl.sweep import executors as ex
from v2gctl.sweep.grid import SweepGrid
from v2gctl.sweep.runner import run_sweep

GRID = SweepGrid(
    controllers=("none", "droop", "droop-coord"),
    ev_constraints=(True, False),
    seeds=(0, 1),
    options={"droop-coord": {"no_such_option": "1"}},  # these tasks fail, the rest go on
)


def _frame(tmp_path, name, executor):
    outcome = run_sweep(GRID.tasks(), tmp_path / name, executor)
    assert outcome.ran == len(GRID.tasks()) == 12 and outcome.failed == 4
    return outcome.frame.drop(columns=["seconds"])


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    return _frame(tmp_path_factory.mktemp("serial"), "serial", ex.SerialExecutor())


@pytest.mark.slow
def test_two_local_workers_give_the_serial_numbers(serial, tmp_path):
    local = _frame(tmp_path, "local", ex.LocalExecutor(2))
    pd.testing.assert_frame_equal(serial, local)
    ok = serial[serial["status"] == "ok"]
    assert len(ok) == 8 and ok["mean"].between(0.9, 1.0).all()
    assert set(serial.loc[serial["status"] == "failed", "controller"]) == {"droop-coord"}


@pytest.mark.slow
def test_ray_gives_the_serial_numbers(serial, tmp_path):
    pytest.importorskip("ray", reason="Ray is an optional extra: pip install 'v2gctl[ray]'")
    # Ray 2.x has no local mode any more: a private local instance with 2 CPUs stands in.
    ray_frame = _frame(tmp_path, "ray", ex.RayExecutor(2))
    pd.testing.assert_frame_equal(serial, ray_frame)


@pytest.mark.slow
def test_a_dead_worker_fails_its_tasks_not_the_sweep(tmp_path, monkeypatch):
    plugin = tmp_path / "plugin"
    plugin.mkdir()
    (plugin / "crashing_ctl.py").write_text(
        textwrap.dedent(
            """
            import os

            class Crash:
                def __init__(self, context, **options):
                    os._exit(3)

                def act(self, obs):
                    raise AssertionError
            """
        )
    )
    monkeypatch.setenv("PYTHONPATH", str(plugin))  # the spawned workers import it
    monkeypatch.syspath_prepend(str(plugin))  # the parent checks the name
    grid = SweepGrid(controllers=("crashing_ctl:Crash",), ev_constraints=(False,), seeds=(0, 1))
    outcome = run_sweep(grid.tasks(), tmp_path / "sweep", ex.LocalExecutor(2))
    assert outcome.ran == 2 and outcome.failed == 2
    assert outcome.frame["error"].str.startswith("worker failed").all()


def test_make_executor():
    assert isinstance(ex.make_executor("local", 1), ex.SerialExecutor)
    local = ex.make_executor("local", 3)
    assert isinstance(local, ex.LocalExecutor) and local.workers == 3
    ray = ex.make_executor("ray", 2, "ray://head:10001")
    assert isinstance(ray, ex.RayExecutor) and ray.address == "ray://head:10001"
    with pytest.raises(ConfigError, match="--address is for --executor ray"):
        ex.make_executor("local", 2, "ray://head:10001")
    with pytest.raises(ConfigError, match="executor 'dask' is not known; valid: local, ray"):
        ex.make_executor("dask", 2)
    with pytest.raises(ConfigError, match="--workers 0 must be at least 1"):
        ex.LocalExecutor(0)


def test_ray_missing_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray now fails
    with pytest.raises(ConfigError, match=r"pip install 'v2gctl\[ray\]'"):
        ex.RayExecutor(2).run([], lambda record: None)


def test_serial_executor_gives_torch_its_thread_count_back():
    torch = pytest.importorskip("torch")
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        grid = SweepGrid(ev_constraints=(False,))
        records = []
        ex.SerialExecutor().run(grid.tasks(), records.append)
        assert records[0]["status"] == "ok"
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)


@pytest.mark.slow
def test_local_workers_end_when_their_parent_is_killed(tmp_path):
    """A killed sweep (or feeders_doc) must not leave its workers computing for nobody."""
    import os
    import signal
    import subprocess
    import time

    (tmp_path / "sleeper.py").write_text(
        textwrap.dedent(
            """
            import os, time

            def sleep_here(path):
                with open(path, "w") as out:
                    out.write(str(os.getpid()))
                time.sleep(120)
            """
        )
    )
    pid_file = tmp_path / "worker.pid"
    parent = textwrap.dedent(
        f"""
        from sleeper import sleep_here
        from v2gctl.sweep.executors import LocalExecutor

        LocalExecutor(1).run_each(sleep_here, [{str(pid_file)!r}], print, print)
        """
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), *sys.path])}
    proc = subprocess.Popen([sys.executable, "-c", parent], env=env, cwd=tmp_path)
    try:
        deadline = time.monotonic() + 60
        while not pid_file.exists() or not pid_file.read_text():
            assert time.monotonic() < deadline and proc.poll() is None, "no worker started"
            time.sleep(0.1)
        worker = int(pid_file.read_text())
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    deadline = time.monotonic() + 10 * ex.PARENT_CHECK_S
    while time.monotonic() < deadline:
        try:
            os.kill(worker, 0)
        except ProcessLookupError:
            return  # the worker ended with its parent
        time.sleep(0.1)
    os.kill(worker, signal.SIGKILL)
    pytest.fail("the worker outlived its killed parent")
