"""Scenario sweeps: a grid of scenarios x controllers x seeds, run in parallel and resumable.

Modules: :mod:`~v2gctl.sweep.grid` (the grid from command-line options or a TOML file,
validated once), :mod:`~v2gctl.sweep.tasks` (one task = one scenario + controller, with a
content-hash id; the worker-side runner and its simulator cache),
:mod:`~v2gctl.sweep.executors` (serial, local worker processes, Ray),
:mod:`~v2gctl.sweep.results` (the sweep folder: the task log, the tidy table, the summary over
seeds) and :mod:`~v2gctl.sweep.runner` (skip finished tasks, run the rest, record each).

Nothing heavy is imported here, so the CLI can import the package at start-up.
"""

from __future__ import annotations

#: The ``--executor`` choices (:func:`v2gctl.sweep.executors.make_executor`).
EXECUTORS = ("local", "ray")
