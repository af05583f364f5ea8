"""A generated document's rows as resumable days: each (scenario, controller, options) run once,
its figures kept in a run folder, and reused until its inputs or the code that computes it change.

``docs/feeders.md`` (:mod:`v2gctl.feeders_doc`) holds days that take an hour of CPU each (the
oracle on IEEE 8500); a rerun after an unrelated change, or after one that was cut short, must
not pay them again. A row's key hashes its task (scenario, controller, options) with the
:func:`code_fingerprint` (the package's sources that shape a day's numbers, the shipped data,
the library versions) and the compiled code of the function that takes the row's figures: a change
there recomputes every row, and nothing else does. Finished rows are appended to
``FOLDER/rows.jsonl`` as each ends; :func:`run_rows` runs the missing ones in up to ``workers``
processes (spawned, one thread each), longest first, with a progress line per row on stderr.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import sys
import time
import types
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from v2gctl.simulation import DaySimulator, Scenario

ROWS_FILE = "rows.jsonl"
#: Package modules that present results but never change a day's figures: editing them keeps
#: the cache (paths relative to the package, ``/`` separated).
PRESENTATION = frozenset(
    {
        "cli.py",
        "cli_options.py",
        "cli_reference.py",
        "comparison_table.py",
        "feeders_doc.py",
        "figures.py",
        "palette.py",
        "progress.py",
        "report.py",
        "reproduction.py",
        "tables.py",
        "siting_vs_random.py",
    }
)
#: Suffixes of the shipped data hashed beside the sources (feeders, days, fleets, policies).
DATA_SUFFIXES = (".dss", ".csv", ".txt", ".toml", ".json", ".pt", ".zip")
#: Libraries whose version can move a figure.
LIBRARIES = ("opendssdirect.py", "dss-python", "numpy", "scipy", "highspy", "torch")


@dataclass(frozen=True)
class DayTask:
    """One day of a document's table: the (sited) scenario, the controller and its options."""

    scenario: Scenario
    controller: str
    options: tuple[tuple[str, str], ...] = ()

    def content(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario.as_dict(),
            "controller": self.controller,
            "options": dict(self.options),
        }

    def key(self, fingerprint: str) -> str:
        text = json.dumps({**self.content(), "code": fingerprint}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:20]

    def describe(self) -> str:
        s = self.scenario
        options = "".join(f" {k}={v}" for k, v in self.options)
        ev = "EV-constr." if s.ev_constraints else "no EV"
        return f"{s.feeder} {s.profile} x{s.load_scale:g} {self.controller}{options} ({ev})"


#: What a worker computes from a finished day and its nodes' base kV (line-to-line): a
#: JSON-ready dict of the figures a table needs.
Figures = Callable[[Any, Any], dict[str, Any]]


def code_fingerprint() -> str:
    """A hash of what decides a day's numbers: the package's sources (less
    :data:`PRESENTATION`), the shipped data files and the :data:`LIBRARIES`' versions."""
    from importlib.metadata import PackageNotFoundError, version

    package = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        relative = path.relative_to(package).as_posix()
        if relative in PRESENTATION or relative.startswith("commands/"):
            continue
        digest.update(relative.encode() + b"\0" + path.read_bytes())
    shipped = package / "_shipped"
    for path in sorted(p for p in shipped.rglob("*") if p.suffix in DATA_SUFFIXES):
        digest.update(path.relative_to(shipped).as_posix().encode() + b"\0" + path.read_bytes())
    for dist in LIBRARIES:
        try:
            digest.update(f"{dist}={version(dist)}".encode())
        except PackageNotFoundError:
            digest.update(f"{dist}=none".encode())
    return digest.hexdigest()[:20]


def code_digest(code: types.CodeType) -> bytes:
    """A hash of a function's compiled code, not of where it sits in its file (its source,
    read again while the file is edited, can be another function's lines)."""
    parts = [code.co_code, repr((code.co_names, code.co_varnames)).encode()]
    for const in code.co_consts:
        parts.append(
            code_digest(const) if isinstance(const, types.CodeType) else repr(const).encode()
        )
    return hashlib.sha256(b"\0".join(parts)).digest()


def read_rows(folder: Path) -> dict[str, dict[str, Any]]:
    """The finished rows in ``folder`` by key (a torn last line, from a kill, is skipped)."""
    path = folder / ROWS_FILE
    rows: dict[str, dict[str, Any]] = {}
    if not path.is_file():
        return rows
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            continue
        rows[record["key"]] = record
    return rows


def _append(folder: Path, record: dict[str, Any]) -> None:
    with (folder / ROWS_FILE).open("a", encoding="utf-8") as out:
        out.write(json.dumps(record, sort_keys=True) + "\n")


# -- in the worker ------------------------------------------------------------------------------
_SIMULATORS: dict[Scenario, DaySimulator] = {}
#: Simulators a worker keeps (an IEEE 8500 engine is ~250 MB): the rows of one day share one.
KEEP_SIMULATORS = 2


def run_day(task: DayTask, figures: Figures) -> dict[str, Any]:
    """Simulate ``task`` and return ``figures(result)``, or ``{"error": ...}``: never raises."""
    from v2gctl.sweep.tasks import describe_error, one_torch_thread

    start = time.process_time()
    try:
        sim = _SIMULATORS.pop(task.scenario, None) or DaySimulator(task.scenario)
        _SIMULATORS[task.scenario] = sim
        while len(_SIMULATORS) > KEEP_SIMULATORS:
            _SIMULATORS.pop(next(iter(_SIMULATORS)))
        controller = sim.make_controller(task.controller, dict(task.options))
        one_torch_thread()
        result = sim.run(controller, name=task.controller)
        out = {"figures": figures(result, sim.engine.node_base_kv_ll()), "error": ""}
    except Exception as exc:
        _SIMULATORS.pop(task.scenario, None)  # a failed solve may leave the engine unusable
        out = {"figures": None, "error": describe_error(exc)}
    out["cpu_seconds"] = round(time.process_time() - start, 1)
    return out


# -- in the parent ------------------------------------------------------------------------------
#: Rough relative cost of a day, to start the longest first (the order changes no figure):
#: planners on big feeders dominate; EV limits make planning slower.
PLANNERS = ("oracle", "mpc")


def cost(task: DayTask) -> float:
    s = task.scenario
    size = 100.0 if s.feeder == "ieee8500" else 1.0
    planner = 10.0 if task.controller in PLANNERS else 1.0
    return size * planner * (3.0 if s.ev_constraints else 1.0)


def check_workers(text: str) -> int:
    """``--workers``: an integer from 1 to the CPU count; a :class:`ValueError` names both."""
    most = os.cpu_count() or 1
    try:
        workers = int(text)
    except ValueError:
        workers = 0
    if not 1 <= workers <= most:
        raise ValueError(f"--workers {text!r} is not valid; valid: an integer from 1 to {most}")
    return workers


def run_rows(
    tasks: Sequence[DayTask],
    folder: Path,
    figures: Figures,
    *,
    workers: int = 1,
    log: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """One record per task (``figures`` and ``error``), in task order: cached where ``folder``
    holds the same key, the rest run (``workers`` processes, or this one for 1) and appended
    to the folder as each ends. ``figures`` must be a module-level function (it is pickled)."""
    log = log or (lambda line: print(line, file=sys.stderr, flush=True))
    folder.mkdir(parents=True, exist_ok=True)
    # What the rows keep is part of the key: the figures function's own code.
    fingerprint = code_fingerprint() + code_digest(figures.__code__).hex()
    keys = [t.key(fingerprint) for t in tasks]
    cached = read_rows(folder)
    first = {k: t for k, t in zip(keys, tasks, strict=True)}
    todo = sorted(dict.fromkeys(k for k in keys if k not in cached), key=lambda k: -cost(first[k]))
    log(f"{len(tasks)} rows: {len(tasks) - len(todo)} cached in {folder}, {len(todo)} to run")
    started = time.monotonic()

    def finished(key: str, out: dict[str, Any]) -> None:
        record = {"key": key, **first[key].content(), **out}
        if not out.get("retry"):
            _append(folder, record)
        cached[key] = record
        done = sum(k in cached for k in todo)
        status = f"failed: {out['error']}" if out["error"] else "ok"
        log(
            f"[{done}/{len(todo)}] {first[key].describe()}: {status}, {out['cpu_seconds']:.0f} s "
            f"CPU ({time.monotonic() - started:.0f} s since start)"
        )

    if workers == 1 or len(todo) <= 1:
        for key in todo:
            finished(key, run_day(first[key], figures))
    else:
        from v2gctl.sweep.executors import LocalExecutor

        LocalExecutor(workers).run_each(
            functools.partial(run_day, figures=figures),
            [first[k] for k in todo],
            lambda task, out: finished(task.key(fingerprint), out),
            _worker_died,
        )
    return [cached[k] for k in keys]


def _worker_died(task: DayTask, exc: Exception) -> dict[str, Any]:
    """The record of a day whose worker died (out of memory, a crash): not kept in the
    cache, so the next run tries it again."""
    from v2gctl.sweep.tasks import describe_error

    return {"figures": None, "error": f"worker failed: {describe_error(exc)}", "cpu_seconds": 0.0,
            "retry": True}  # fmt: skip
