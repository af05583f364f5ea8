"""One sweep task (a scenario, a controller and its options, a fleet size) and how a worker
runs it.

A task's id is a hash of its content, so the same task gets the same id in every run and a
re-run skips what is finished. :func:`run_task` is what every executor calls, in this process
or a worker: it never raises, a failure comes back as a record with its error. Each worker
process keeps a few :class:`~v2gctl.simulation.DaySimulator` objects (one OpenDSS engine each)
keyed by the scenario up to its seed; every day starts from OpenDSS's flat state
(``DaySimulator.run`` calls ``FeederEngine.flat_start``), so the numbers do not depend on which
tasks a worker happened to run before, and executors agree to the last digit.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import sys
import time
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

from v2gctl.simulation import DaySimulator, Scenario

#: Bumped when the meaning of a task's content changes, so old results are not reused.
TASK_SCHEMA = 1
#: Simulators a worker keeps (one per scenario up to the seed).
CACHE_SIZE = 8
#: Thread pools of the numeric libraries, pinned to one thread in every worker.
THREAD_ENV = {
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "NUMEXPR_NUM_THREADS": "1",
}


@dataclass(frozen=True)
class SweepTask:
    """One simulated day of a sweep."""

    scenario: Scenario
    controller: str
    #: Controller options as sorted (key, value) pairs.
    options: tuple[tuple[str, str], ...] = ()
    #: EVs per hub, overriding the fleet file's ``evs_per_hub`` (``None``: the file's value).
    fleet_size: int | None = None

    def content(self) -> dict[str, Any]:
        """What defines the task's result (and its id)."""
        return {
            "scenario": self.scenario.as_dict(),
            "controller": self.controller,
            "options": dict(self.options),
            "fleet_size": self.fleet_size,
        }

    @property
    def task_id(self) -> str:
        text = json.dumps({"v": TASK_SCHEMA, **self.content()}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def task_record(task: SweepTask, **fields: Any) -> dict[str, Any]:
    """The JSON record of a finished task (``status`` ok or failed)."""
    record: dict[str, Any] = {"task_id": task.task_id, **task.content()}
    record.update({"status": "ok", "error": "", "summary": {}, "seconds": 0.0, **fields})
    return record


def describe_error(exc: BaseException) -> str:
    """One line: v2gctl's own errors as they are, anything else with its type."""
    first = str(exc).splitlines()[0] if str(exc) else ""
    if hasattr(exc, "exit_code"):
        return first or type(exc).__name__
    return f"{type(exc).__name__}: {first}" if first else type(exc).__name__


# -- in the worker ------------------------------------------------------------------------------
_SIMULATORS: OrderedDict[tuple[Scenario, int | None], DaySimulator] = OrderedDict()


def configure_worker() -> None:
    """A worker's set-up: one thread for numpy's BLAS and for torch.

    The environment variables take effect for libraries loaded after this call (a fresh
    worker process); torch, when already loaded, is told directly.
    """
    os.environ.update(THREAD_ENV)
    one_torch_thread()


def one_torch_thread() -> None:
    """Pin torch, if loaded, to one thread: torch-based controllers then give the same
    numbers under every executor (and workers do not oversubscribe the cores)."""
    torch = sys.modules.get("torch")
    if torch is not None and torch.get_num_threads() != 1:
        torch.set_num_threads(1)


def clear_cache() -> None:
    """Drop the cached simulators (tests; a worker never needs to)."""
    _SIMULATORS.clear()


def _simulator(task: SweepTask) -> DaySimulator:
    key = (dataclasses.replace(task.scenario, seed=0), task.fleet_size)
    sim = _SIMULATORS.pop(key, None)
    if sim is None:
        sim = DaySimulator(task.scenario)
        if task.fleet_size is not None and task.scenario.ev_constraints:
            sim.supply = _resized_fleet(sim, task.fleet_size)
    else:
        # Only the seed differs: run() resets the supply, the controller and the engine state.
        sim.scenario = task.scenario
    _SIMULATORS[key] = sim
    while len(_SIMULATORS) > CACHE_SIZE:
        _SIMULATORS.popitem(last=False)
    return sim


def _resized_fleet(sim: DaySimulator, evs_per_hub: int) -> Any:
    """The scenario's fleet with ``evs_per_hub`` EVs behind each hub."""
    from v2gctl.fleet import FleetSupply, load_fleet

    cfg = dataclasses.replace(load_fleet(sim.scenario.fleet), evs_per_hub=evs_per_hub)
    return FleetSupply(cfg, sim.hubs, sim.scenario.seed)


def run_task(task: SweepTask) -> dict[str, Any]:
    """Simulate the task's day; a record with its summary, or with the error that stopped it."""
    one_torch_thread()
    start = time.perf_counter()
    try:
        sim = _simulator(task)
        controller = sim.make_controller(task.controller, dict(task.options))
        one_torch_thread()  # the controller may have loaded torch
        result = sim.run(controller, name=task.controller)
    except Exception as exc:
        # The engine may be unusable after a failure: the next task builds a fresh one.
        _SIMULATORS.pop((dataclasses.replace(task.scenario, seed=0), task.fleet_size), None)
        seconds = round(time.perf_counter() - start, 4)
        return task_record(task, status="failed", error=describe_error(exc), seconds=seconds)
    seconds = round(time.perf_counter() - start, 4)
    return task_record(task, summary=result.summary, seconds=seconds)
