"""Sweep tasks: content-hash ids, the worker's runner, its simulator cache and fleet sizes."""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from v2gctl.simulation import DaySimulator, Scenario
from v2gctl.sweep import tasks as t


def _task(**kw):
    controller = kw.pop("controller", "none")
    options = kw.pop("options", ())
    fleet_size = kw.pop("fleet_size", None)
    return t.SweepTask(Scenario(**kw), controller, options, fleet_size)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 10**6),
    scale=st.floats(0.1, 10, allow_nan=False),
    size=st.none() | st.integers(1, 1000),
    ev=st.booleans(),
)
def test_task_id_depends_on_the_content_only(seed, scale, size, ev):
    base = {"seed": seed, "load_scale": scale, "ev_constraints": ev, "fleet_size": size}
    a, b = _task(**base), _task(**base)
    assert a.task_id == b.task_id
    assert len(a.task_id) == 16 and int(a.task_id, 16) >= 0
    changes = [
        {"seed": seed + 1},
        {"ev_constraints": not ev},
        {"fleet_size": (size or 0) + 1},
        {"controller": "droop"},
        {"options": (("k", "1"),)},
    ]
    others = [_task(**{**base, **change}) for change in changes]
    assert len({a.task_id, *(o.task_id for o in others)}) == 1 + len(others)


def test_run_task_matches_a_plain_simulation():
    t.clear_cache()
    task = _task(profile="mild", ev_constraints=False, controller="droop")
    record = t.run_task(task)
    sim = DaySimulator(task.scenario)
    direct = sim.run(sim.make_controller("droop"), name="droop")
    assert record["status"] == "ok" and record["error"] == ""
    assert record["summary"] == direct.summary
    assert record["task_id"] == task.task_id
    assert record["scenario"]["hubs"] == ["890"] and record["controller"] == "droop"


def test_a_cached_simulator_gives_the_numbers_of_a_fresh_one():
    """Whatever a worker ran before, a task's numbers are those of a fresh engine."""
    t.clear_cache()
    tasks = [
        _task(profile="aggressive", hubs=("890", "844"), seed=s, controller=c)
        for s in (0, 1)
        for c in ("droop", "none")
    ]
    warm = [t.run_task(task)["summary"] for task in tasks + tasks[::-1]]
    fresh = []
    for task in tasks:
        t.clear_cache()
        fresh.append(t.run_task(task)["summary"])
    assert warm[: len(tasks)] == fresh
    assert warm[len(tasks) :] == fresh[::-1]
    # The fleet's draws follow the seed: the two seeds differ.
    assert fresh[0] != fresh[2]


def test_fleet_size_sets_the_evs_behind_each_hub():
    t.clear_cache()
    hubs = ("890", "844")
    small = t.run_task(_task(hubs=hubs, controller="droop", fleet_size=5))
    large = t.run_task(_task(hubs=hubs, controller="droop", fleet_size=200))
    assert small["summary"]["evs"] == 5 * len(hubs)
    assert large["summary"]["evs"] == 200 * len(hubs)
    # Fewer EVs cannot deliver more energy under the same controller and day.
    assert small["summary"]["energy_discharged_kwh"] < large["summary"]["energy_discharged_kwh"]


def test_a_failing_task_comes_back_as_a_record():
    t.clear_cache()
    record = t.run_task(_task(controller="droop", options=(("no_such_option", "1"),)))
    assert record["status"] == "failed"
    assert "no_such_option" in record["error"] and record["summary"] == {}
    # The worker goes on: the next task of the same scenario runs.
    assert t.run_task(_task(controller="droop"))["status"] == "ok"


def test_describe_error():
    from v2gctl.errors import SolveError

    assert t.describe_error(SolveError("did not converge\nmore")) == "did not converge"
    assert t.describe_error(ValueError("bad")) == "ValueError: bad"
    assert t.describe_error(MemoryError()) == "MemoryError"


def test_configure_worker_pins_torch_to_one_thread(monkeypatch):
    torch = pytest.importorskip("torch")
    before = torch.get_num_threads()
    for key in t.THREAD_ENV:
        monkeypatch.delenv(key, raising=False)
    try:
        torch.set_num_threads(2)
        t.configure_worker()
        assert torch.get_num_threads() == 1
        assert all(__import__("os").environ[k] == "1" for k in t.THREAD_ENV)
    finally:
        torch.set_num_threads(before)


def test_scenario_is_frozen_so_tasks_are_hashable():
    task = _task()
    assert hash(task) == hash(dataclasses.replace(task))
