"""Voltage metrics: the paper's four figures first, then what a grid engineer asks for.

The paper's statistics are computed from the *hourly mean* of every node's per-unit voltage
(``Circuit.AllBusMagPu()``, the 69 kV source bus included): over the day, their Mean, Min and
Max, and the number of violation hours, whose hourly mean is below 0.95 pu. On mixed-voltage
feeders every figure can instead be taken over the primary nodes alone
(:func:`metric_node_indices`).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np

from v2gctl.errors import ConfigError

V_MIN = 0.95
V_MAX = 1.05
#: Below this node voltage (pu) OpenDSS models every load as a constant impedance (its
#: ``vlowpu``): the power flow still converges, at λ=20 too, but on a point a real feeder
#: would never reach (it would have tripped). Such hours are counted and warned about.
COLLAPSE_PU = 0.5
#: Which nodes the figures are taken over: ``all`` (the paper's) or ``primary``.
METRIC_NODES = ("all", "primary")
#: A node whose bus base is at least this line-to-line voltage (kV) is on the primary: on the
#: IEEE 8500-node feeder the 120/240 V triplex secondaries (most of its 8531 nodes) otherwise
#: dominate the feeder mean and hold the worst node.
PRIMARY_KV = 1.0


def metric_node_indices(which: str, base_kv_ll: Sequence[float]) -> np.ndarray:
    """Positions of the nodes the figures are taken over, from each node's base kV (L-L)."""
    if which not in METRIC_NODES:
        raise ConfigError(f"metric nodes {which!r} is not one of {', '.join(METRIC_NODES)}")
    kv = np.asarray(base_kv_ll, dtype=float)
    if which == "all":
        return np.arange(kv.size)
    chosen = np.flatnonzero(kv >= PRIMARY_KV)
    if not chosen.size:
        raise ConfigError(
            f"metric nodes 'primary': no node of this feeder has a base of {PRIMARY_KV:g} kV "
            "or more; use 'all'"
        )
    return chosen


def hourly_metrics(voltages: np.ndarray, node_names: Sequence[str]) -> dict[str, np.ndarray]:
    """Per-hour figures from a (hours x nodes) matrix of per-unit voltages."""
    return day_metrics(voltages, node_names)[0]


def day_summary(voltages: np.ndarray, node_names: Sequence[str]) -> dict[str, object]:
    """The day's summary: the paper's Mean/Min/Max/violation hours, then node-level figures."""
    return day_metrics(voltages, node_names)[1]


def day_metrics(
    voltages: np.ndarray, node_names: Sequence[str]
) -> tuple[dict[str, np.ndarray], dict[str, object]]:
    """:func:`hourly_metrics` and :func:`day_summary` from one pass over the matrix.

    The simulator asks for both every day, and the day's figures follow from the hours'
    (the least of the hourly minima is the minimum; the worst node-hour, the first in
    row-major order as ``np.argmax`` of the whole matrix finds it, is the first hour whose
    worst node deviates most), so the matrix is reduced once.
    """
    # The reductions are called as the ufuncs' reduce: ``x.sum()``, ``x.mean()``, ``x.min()``
    # and ``x.max()`` are these (the mean divided by the count) behind a Python layer that
    # costs as much as the work on a day's matrix.
    v = np.asarray(voltages, dtype=float)
    deviation = np.maximum(V_MIN - v, v - V_MAX)
    worst = np.argmax(deviation, axis=1)
    below, above = _add(v < V_MIN, axis=1), _add(v > V_MAX, axis=1)
    hourly_mean = _add(v, axis=1) / v.shape[1]
    hourly_min, hourly_max = _min(v, axis=1), _max(v, axis=1)
    hourly = {
        "feeder_mean_pu": hourly_mean,
        "node_min_pu": hourly_min,
        "node_max_pu": hourly_max,
        "nodes_below": below,
        "nodes_above": above,
        "worst_node": _object_array(tuple(node_names))[worst],
    }
    # The deviation at each hour's worst node is the hour's largest deviation.
    hour = int(np.argmax(_max(deviation, axis=1)))
    node = int(worst[hour])
    outside = below + above  # a node cannot be both below V_MIN and above V_MAX
    summary = {
        "mean": round(float(_add(hourly_mean) / hourly_mean.size), 6),  # hourly_mean.mean()
        "min": round(float(_min(hourly_mean)), 6),
        "max": round(float(_max(hourly_mean)), 6),
        "violation_hours": int(np.count_nonzero(hourly_mean < V_MIN)),
        "node_min_pu": round(float(_min(hourly_min)), 6),
        "node_max_pu": round(float(_max(hourly_max)), 6),
        "node_hours_outside": int(_add(outside)),
        "hours_with_node_outside": int(np.count_nonzero(outside)),
        "worst_node": str(node_names[node]),
        "worst_bus": str(node_names[node]).split(".")[0],
        "worst_hour": hour,
        "worst_node_pu": round(float(v[hour, node]), 6),
        "collapse_hours": int(np.count_nonzero(hourly_min < COLLAPSE_PU)),
    }
    return hourly, summary


_add, _min, _max = np.add.reduce, np.minimum.reduce, np.maximum.reduce


@functools.lru_cache(maxsize=16)
def _object_array(names: tuple[str, ...]) -> np.ndarray:
    """The node names as an object array (read-only: the days of a feeder share it)."""
    array = np.asarray(names, dtype=object)
    array.flags.writeable = False
    return array


def collapse_warning(
    voltages: np.ndarray, node_names: Sequence[str], load_multiplier: Sequence[float]
) -> str | None:
    """A one-line warning naming the hours (and their λ) with a node below :data:`COLLAPSE_PU`."""
    v = np.asarray(voltages, dtype=float)
    hours = np.flatnonzero((v < COLLAPSE_PU).any(axis=1))
    if not hours.size:
        return None
    hour, node = np.unravel_index(np.argmin(v), v.shape)
    lam = np.asarray(load_multiplier, dtype=float)[hours]
    return (
        f"a node is below {COLLAPSE_PU} pu in hour(s) {', '.join(str(h) for h in hours)} "
        f"(λ {lam.min():g} to {lam.max():g}; lowest {v.min():.3f} pu at {node_names[node]}, "
        f"hour {hour}): there OpenDSS models every load as a constant impedance, so treat "
        "these hours as a collapsed feeder, not an operating point"
    )


def collapse_notices(labelled: Sequence[tuple[str, str | None]], noun: str = "runs") -> list[str]:
    """Each distinct :func:`collapse_warning` once, prefixed by the runs that share it.

    ``labelled`` holds ``(label, message)`` pairs (``None``: that run did not collapse); a
    comparison or a multi-day run so warns once per distinct collapse, not once per run. The
    CLI prints these lines and the report shows them, so both say the same.
    """
    labels: dict[str, list[str]] = {}
    for label, message in labelled:
        if message is not None:
            labels.setdefault(message, []).append(label)
    notices = []
    for message, names in labels.items():
        runs = [n for n in names if n]
        shown = runs if len(runs) <= 6 else [*runs[:3], "…", *runs[-2:]]
        if len(runs) > 1:
            who = f"{len(runs)} {noun} ({', '.join(shown)}): "
        else:
            who = "".join(f"{n}: " for n in runs)
        notices.append(f"{who}{message}")
    return notices
