"""Hub siting (``--hubs auto:N``): where N hubs raise the feeder's low voltages the most.

The method, deterministic (no random draw; ties go to the bus listed first by OpenDSS):

1. Candidates are the feeder's three-phase buses on the distribution primary (base 1 to 35 kV
   line-to-line: no secondary, no sub-transmission or source bus).
2. At the day's peak load multiplier, hubs idle and regulator taps held, the engine solves
   once, then once per candidate with a hub there at its full rating (P and Q into the grid):
   the change of every node's voltage is that candidate's *sensitivity* column.
3. Greedy: the sensitivities of the chosen hubs are superposed (a linear estimate), and each
   round adds the candidate that most reduces the *shortfall* of the figures' nodes, the sum of
   ``max(0, 1 - v)`` over the nodes the summary is taken over. Where that is equal (a light
   day with no node below 1.0 pu), the candidate whose own bus voltage moves most goes first:
   the electrically weakest point, where a hub has the most effect.
4. A candidate is skipped when it lies within :data:`MIN_ELECTRICAL_DISTANCE` of a chosen hub.
   The distance of buses a and b is ``1 - sqrt(dv_a[b] * dv_b[a] / (dv_a[a] * dv_b[b]))``
   (``dv_x[y]``: voltage change at y for a hub at x): 0 where the two share all their path to
   the source, 1 where they share none, so hubs do not crowd one lateral. If the rule leaves
   fewer than N candidates it is halved until N fit.

Costs one solve per candidate (IEEE 123: 71 candidates; IEEE 8500: several hundred).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from v2gctl.errors import ConfigError, SolveError

if TYPE_CHECKING:
    from v2gctl.engine import FeederEngine

AUTO_PREFIX = "auto:"
_AUTO = re.compile(r"^auto:(\d+)$")
#: Electrical distance (0..1) a new hub keeps from every chosen one, where the feeder allows.
MIN_ELECTRICAL_DISTANCE = 0.2
#: Voltage (pu) below which a node's shortfall counts: raising a node past nominal earns nothing.
SHORTFALL_REFERENCE_PU = 1.0
#: Highest bus base (kV, line-to-line) of a candidate: above it is sub-transmission.
MAX_CANDIDATE_KV = 35.0


def auto_hub_count(hubs: str | Sequence[str]) -> int | None:
    """N of an ``auto:N`` hub specification (a string or a one-entry tuple), else ``None``."""
    text = hubs if isinstance(hubs, str) else (hubs[0] if len(hubs) == 1 else "")
    match = _AUTO.match(text.strip().lower())
    if not match:
        if text.strip().lower().startswith(AUTO_PREFIX):
            raise ConfigError(f"hub siting {text!r} is not auto:N with N a whole number >= 1")
        return None
    count = int(match.group(1))
    if count < 1:
        raise ConfigError(f"hub siting {text!r}: auto:N needs N >= 1")
    return count


@dataclass(frozen=True)
class Siting:
    """The outcome of :func:`site_hubs`: the buses, in the order chosen, and how they were found."""

    buses: tuple[str, ...]
    candidates: int
    min_distance: float
    peak_load_multiplier: float

    def describe(self) -> str:
        """One line for the user: the buses, and what they were chosen from."""
        return (
            f"hubs auto:{len(self.buses)} sited at {','.join(self.buses)} (of {self.candidates} "
            f"three-phase primary buses, at the peak load multiplier "
            f"{self.peak_load_multiplier:g}, min. electrical distance {self.min_distance:g})"
        )


def site_hubs(
    feeder: str | Path,
    count: int,
    *,
    peak_load_multiplier: float,
    p_max_kw: float,
    q_max_kvar: float,
    vminpu: float,
    metric_nodes: str = "all",
) -> Siting:
    """Choose ``count`` hub buses on ``feeder`` by the greedy method of this module."""
    from v2gctl.engine import FeederEngine, HubModel
    from v2gctl.metrics import metric_node_indices

    engine = FeederEngine(feeder, regulators=False)
    nodes = metric_node_indices(metric_nodes, engine.node_base_kv_ll())
    candidates = _checked_candidates(engine, count)
    engine.add_hubs(candidates, HubModel(vminpu=vminpu))
    engine.set_load_multiplier(peak_load_multiplier)
    base, sens = _sensitivities(engine, p_max_kw, q_max_kvar)
    bus_rows = np.array([_bus_mean_row(engine, b) for b in candidates])  # candidates x nodes
    own = np.einsum("ij,ij->i", bus_rows, sens)  # dv_a[a]: each hub's effect on its own bus
    mutual = bus_rows @ sens.T  # [b, a] = dv_a[b]
    closeness = mutual * mutual.T / np.maximum(np.outer(own, own), 1e-12)
    distance = 1.0 - np.sqrt(np.clip(closeness, 0.0, 1.0))
    min_distance = MIN_ELECTRICAL_DISTANCE
    while True:
        chosen = _greedy(base[nodes], sens[:, nodes], own, distance, count, min_distance)
        if len(chosen) == count:
            break
        min_distance /= 2
    return Siting(
        tuple(candidates[i] for i in chosen), len(candidates), min_distance, peak_load_multiplier
    )


def candidate_buses(engine: FeederEngine) -> list[str]:
    """Where a hub may be sited: the three-phase buses on the distribution primary."""
    from v2gctl.metrics import PRIMARY_KV

    return [
        b
        for b in engine.three_phase_buses()
        if PRIMARY_KV <= engine.bus_kv_ll(b) <= MAX_CANDIDATE_KV
    ]


def _checked_candidates(engine: FeederEngine, count: int) -> list[str]:
    candidates = candidate_buses(engine)
    if count > len(candidates):
        raise ConfigError(
            f"hubs auto:{count} asks for more hubs than the {len(candidates)} three-phase "
            f"primary buses (1 to {MAX_CANDIDATE_KV:g} kV) of {engine.master.name}; use "
            f"auto:1 to auto:{len(candidates)}"
        )
    return candidates


def random_placements(
    feeder: str | Path, count: int, draws: int, seed: int = 0
) -> list[tuple[str, ...]]:
    """``draws`` placements of ``count`` hubs drawn uniformly from the same candidates, the
    yardstick :func:`site_hubs` is measured against (``numpy.random.default_rng(seed)``)."""
    from v2gctl.engine import FeederEngine

    candidates = _checked_candidates(FeederEngine(feeder, regulators=False), count)
    rng = np.random.default_rng(seed)
    return [
        tuple(candidates[i] for i in rng.choice(len(candidates), count, replace=False))
        for _ in range(draws)
    ]


def _sensitivities(engine: FeederEngine, p_kw: float, q_kvar: float) -> tuple[np.ndarray, ...]:
    """The idle voltages, and each node's change for a full-rating hub at each candidate (rows)."""
    n = len(engine.hub_buses)
    zeros = np.zeros(n)
    engine.set_hub_setpoints(zeros, zeros)
    base = _solved(engine, "with the hubs idle")
    sens = np.empty((n, base.size))
    for i in range(n):
        p, q = zeros.copy(), zeros.copy()
        p[i], q[i] = p_kw, q_kvar
        engine.set_hub_setpoints(p, q)
        sens[i] = _solved(engine, f"with a hub at {engine.hub_buses[i]}") - base
    return base, sens


def _solved(engine: FeederEngine, what: str) -> np.ndarray:
    """A solve, or a short SolveError (the engine's would list every candidate's setpoint)."""
    try:
        return engine.solve()
    except SolveError:
        raise SolveError(
            f"hub siting: the power flow did not converge at the day's peak load multiplier "
            f"{engine.load_multiplier:g} {what}; try a smaller --load-scale"
        ) from None


def _bus_mean_row(engine: FeederEngine, bus: str) -> np.ndarray:
    row = np.zeros(len(engine.node_names))
    idx = engine.node_indices(bus)
    row[idx] = 1.0 / len(idx)
    return row


def _greedy(
    base: np.ndarray,
    sens: np.ndarray,
    own: np.ndarray,
    distance: np.ndarray,
    count: int,
    min_distance: float,
) -> list[int]:
    """Indices of up to ``count`` candidates, each the best shortfall reduction left (ties:
    the largest own-bus sensitivity ``own``, then the first listed)."""
    chosen: list[int] = []
    allowed = np.ones(len(sens), dtype=bool)
    v = base.copy()
    while len(chosen) < count and allowed.any():
        shortfall = np.maximum(SHORTFALL_REFERENCE_PU - (v + sens), 0.0).sum(axis=1)
        shortfall[~allowed] = np.inf
        # lexsort: the last key sorts first and the sort is stable, so the order is total.
        best = int(np.lexsort((-own, shortfall))[0])
        chosen.append(best)
        v = v + sens[best]
        allowed &= distance[best] >= min_distance
        allowed[best] = False
    return chosen
