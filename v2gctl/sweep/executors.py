"""Where sweep tasks run: in this process, in local worker processes, or on a Ray cluster.

Every executor hands each task to :func:`v2gctl.sweep.tasks.run_task` and passes each record
to ``on_result`` as soon as it is finished, in completion order. Scheduling is the library's
(``concurrent.futures`` or Ray); nothing here decides which worker runs what. Results do not
depend on the executor: a task's numbers depend only on its content.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any, Protocol, TypeVar

from v2gctl.errors import ConfigError
from v2gctl.sweep import EXECUTORS
from v2gctl.sweep.tasks import (
    THREAD_ENV,
    SweepTask,
    configure_worker,
    describe_error,
    run_task,
    task_record,
)

OnResult = Callable[[dict[str, Any]], None]
Item, Result = TypeVar("Item"), TypeVar("Result")
RAY_HINT = "pip install 'v2gctl[ray]'"


class Executor(Protocol):
    """Runs tasks and reports each record as it finishes."""

    name: str
    workers: int

    def run(self, tasks: Sequence[SweepTask], on_result: OnResult) -> None: ...


class SerialExecutor:
    """Every task in this process, one after another (``--workers 1``; debugging)."""

    name = "serial"
    workers = 1

    def run(self, tasks: Sequence[SweepTask], on_result: OnResult) -> None:
        with _torch_threads_restored():
            for task in tasks:
                on_result(run_task(task))


@contextlib.contextmanager
def _torch_threads_restored() -> Iterator[None]:
    """Tasks pin torch to one thread; give this process its own setting back afterwards."""
    import sys

    torch = sys.modules.get("torch")
    before = torch.get_num_threads() if torch is not None else None
    try:
        yield
    finally:
        torch = sys.modules.get("torch")
        if torch is not None and before is not None:
            torch.set_num_threads(before)


class LocalExecutor:
    """``workers`` processes on this machine (``concurrent.futures``), one engine each.

    Workers are started with ``spawn`` (a fresh interpreter: no OpenDSS or torch state copied
    from this process) and with one thread each for BLAS and torch. Used as a context manager
    the pool stays up across :meth:`run` calls (the benchmark warms it up once).
    """

    name = "local"

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise ConfigError(f"--workers {workers} must be at least 1")
        self.workers = workers
        self._pool: ProcessPoolExecutor | None = None

    def __enter__(self) -> LocalExecutor:
        self._open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _open(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_start_local_worker,
            )
        return self._pool

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def run(self, tasks: Sequence[SweepTask], on_result: OnResult) -> None:
        self.run_each(run_task, tasks, lambda _task, record: on_result(record), _failed_record)

    def run_each(
        self,
        work: Callable[[Item], Result],
        items: Sequence[Item],
        on_result: Callable[[Item, Result], None],
        on_worker_death: Callable[[Item, Exception], Result],
    ) -> None:
        """``work(item)`` for every item in the pool (``work`` and the items picklable);
        ``on_result(item, result)`` in completion order. An item whose worker died (out of
        memory, a crash) gets ``on_worker_death(item, error)`` instead: a dead worker breaks
        the whole pool, so every item still pending gets it too."""
        owned = self._pool is None
        try:
            with _environment(THREAD_ENV):  # workers spawn lazily: inherit it at their start
                pool = self._open()
                futures = {pool.submit(work, item): item for item in items}
                pending = set(futures)
                while pending:
                    done, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for future in done:
                        item = futures[future]
                        try:
                            result = future.result()
                        except Exception as exc:
                            result = on_worker_death(item, exc)
                        on_result(item, result)
        finally:
            if owned:
                self.close()


#: How often a local worker checks that the process that started it is still there (s).
PARENT_CHECK_S = 1.0


def _start_local_worker() -> None:
    """A local worker's set-up: :func:`configure_worker`, and an end with its parent.

    A pool's worker otherwise outlives a parent that is killed (SIGTERM, SIGKILL, an
    out-of-memory kill): it finishes the day it is on, and an IEEE 8500 oracle day takes
    a quarter of an hour of CPU that nobody will read.
    """
    configure_worker()
    parent = os.getppid()

    def watch() -> None:
        while True:
            time.sleep(PARENT_CHECK_S)
            if os.getppid() != parent:  # re-parented: the parent is gone
                os._exit(1)

    threading.Thread(target=watch, name="v2gctl-parent-watch", daemon=True).start()


def _failed_record(task: SweepTask, exc: Exception) -> dict[str, Any]:
    """A task whose worker died is failed; a re-run of the sweep runs it again."""
    return task_record(task, status="failed", error=f"worker failed: {describe_error(exc)}")


@contextlib.contextmanager
def _environment(values: dict[str, str]) -> Iterator[None]:
    saved = {key: os.environ.get(key) for key in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


class RayExecutor:
    """Tasks as Ray remote functions (one CPU each) on a cluster, or on a local Ray instance.

    ``address`` connects to a running cluster (``ray start --head`` there; v2gctl must be
    installed on every node); without it a private local instance with ``workers`` CPUs is
    started and shut down afterwards. Ray is imported only here.
    """

    name = "ray"

    def __init__(self, workers: int, address: str | None = None) -> None:
        if workers < 1:
            raise ConfigError(f"--workers {workers} must be at least 1")
        self.workers = workers
        self.address = address

    def run(self, tasks: Sequence[SweepTask], on_result: OnResult) -> None:
        ray = import_ray()
        started = not ray.is_initialized()
        if started:
            options: dict[str, Any] = {
                "runtime_env": {"env_vars": dict(THREAD_ENV)},
                "log_to_driver": False,
            }
            if self.address:
                ray.init(address=self.address, **options)
            else:
                ray.init(num_cpus=self.workers, include_dashboard=False, **options)
        try:
            remote = ray.remote(num_cpus=1, max_retries=0)(_ray_task)
            refs = {remote.remote(task): task for task in tasks}
            pending = list(refs)
            while pending:
                # Everything finished within the timeout: one call per batch, not per task.
                done, pending = ray.wait(pending, num_returns=len(pending), timeout=0.2)
                for ref in done:
                    try:
                        record = ray.get(ref)
                    except Exception as exc:  # the worker died or the task was lost
                        record = task_record(
                            refs[ref], status="failed", error=f"Ray: {describe_error(exc)}"
                        )
                    on_result(record)
        finally:
            if started:
                ray.shutdown()


def _ray_task(task: SweepTask) -> dict[str, Any]:
    configure_worker()
    return run_task(task)


def import_ray() -> Any:
    """The ``ray`` module, or a :class:`ConfigError` that says how to install it."""
    try:
        import ray
    except ImportError:
        raise ConfigError(f"--executor ray needs Ray, which is not installed: {RAY_HINT}") from None
    return ray


def make_executor(name: str, workers: int | None = None, address: str | None = None) -> Executor:
    """The executor ``name`` (``local`` or ``ray``); ``local`` with one worker runs serially."""
    if workers is None:
        workers = os.cpu_count() or 1
    if name == "local":
        if address:
            raise ConfigError("--address is for --executor ray; the local executor needs none")
        return SerialExecutor() if workers == 1 else LocalExecutor(workers)
    if name == "ray":
        return RayExecutor(workers, address)
    raise ConfigError(f"executor {name!r} is not known; valid: {', '.join(EXECUTORS)}")
