"""Voltage metrics: the paper's four figures first, then what a grid engineer asks for.

The paper's statistics are computed from the *hourly mean* of every node's per-unit voltage
(``Circuit.AllBusMagPu()``, the 69 kV source bus included): over the day, their Mean, Min and
Max, and the number of violation hours, whose hourly mean is below 0.95 pu.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

V_MIN = 0.95
V_MAX = 1.05
#: Keys of the paper's four figures in every summary (scripts rely on these names).
PAPER_KEYS = ("mean", "min", "max", "violation_hours")


def hourly_metrics(voltages: np.ndarray, node_names: Sequence[str]) -> dict[str, np.ndarray]:
    """Per-hour figures from a (hours x nodes) matrix of per-unit voltages."""
    v = np.asarray(voltages, dtype=float)
    worst = np.argmax(np.maximum(V_MIN - v, v - V_MAX), axis=1)
    names = np.asarray(node_names, dtype=object)
    return {
        "feeder_mean_pu": v.mean(axis=1),
        "node_min_pu": v.min(axis=1),
        "node_max_pu": v.max(axis=1),
        "nodes_below": (v < V_MIN).sum(axis=1),
        "nodes_above": (v > V_MAX).sum(axis=1),
        "worst_node": names[worst],
    }


def day_summary(voltages: np.ndarray, node_names: Sequence[str]) -> dict[str, object]:
    """The day's summary: the paper's Mean/Min/Max/violation hours, then node-level figures."""
    v = np.asarray(voltages, dtype=float)
    hourly_mean = v.mean(axis=1)
    deviation = np.maximum(V_MIN - v, v - V_MAX)
    hour, node = np.unravel_index(np.argmax(deviation), v.shape)
    outside = (v < V_MIN) | (v > V_MAX)
    bus_of = [n.split(".")[0] for n in node_names]
    return {
        "mean": round(float(hourly_mean.mean()), 6),
        "min": round(float(hourly_mean.min()), 6),
        "max": round(float(hourly_mean.max()), 6),
        "violation_hours": int((hourly_mean < V_MIN).sum()),
        "node_min_pu": round(float(v.min()), 6),
        "node_max_pu": round(float(v.max()), 6),
        "node_hours_outside": int(outside.sum()),
        "hours_with_node_outside": int(outside.any(axis=1).sum()),
        "worst_node": str(node_names[node]),
        "worst_bus": bus_of[node],
        "worst_hour": int(hour),
        "worst_node_pu": round(float(v[hour, node]), 6),
    }
