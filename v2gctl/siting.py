"""Hub siting (``--hubs auto:N``): where N hubs take the most hours out of violation.

The figure to improve is the paper's: the hours whose feeder *mean* voltage is below 0.95 pu.
Those hours are won or lost at the shoulders of the day, not at its peak (with 8 droop hubs on
IEEE 123's aggressive day the best placement found leaves even its hour at λ 2.1 at 0.949 pu),
and a hub helps only as much as it injects, which under a local droop depends on its own bus
voltage. So the method scores a
placement on the whole day, with the hubs answering the paper's droop. Deterministic (no
random draw; ties go to the bus listed first by OpenDSS):

1. Candidates are the feeder's three-phase buses on the distribution primary (base 1 to 35 kV
   line-to-line: no secondary, no sub-transmission or source bus).
2. At the day's peak load multiplier, hubs idle and regulator taps held, the engine solves
   once, then once per candidate with a hub there at its full rating (P and Q into the grid):
   the change of every node's voltage is that candidate's *sensitivity* column. It then solves
   each hour of the day with the hubs idle.
3. A placement's day is estimated by superposition: in every V2G-active hour, each hub's output
   is the paper's Volt-Var / Volt-Watt value of its own bus voltage (0 at 0.98 pu, full at
   0.90, absorbing above 1.02), and that voltage includes every hub's effect, so the outputs
   are a fixed point (damped iteration). Hubs crowded on one lateral raise each other's
   voltage and so inject less: the model sees it. On IEEE 123 the estimated hourly mean is
   within 0.001 pu of the simulated droop day.
4. Greedy: each round adds the candidate whose estimated day is best by, in order: fewer
   violation hours of the metric nodes' hourly mean, then a smaller summed shortfall of that
   mean below 0.95 pu, then a higher summed hourly mean (a light day with no violation), then
   the largest effect of a hub on its own bus (the electrically weakest point).
5. A candidate is skipped when it lies within :data:`MIN_ELECTRICAL_DISTANCE` of a chosen hub.
   The distance of buses a and b is ``1 - sqrt(dv_a[b] * dv_b[a] / (dv_a[a] * dv_b[b]))``
   (``dv_x[y]``: voltage change at y for a hub at x): 0 where the two share all their path to
   the source, 1 where they share none. The estimate already charges crowding, so the rule
   only keeps two hubs off one electrical point (a bus and the far side of a closed switch);
   the wider 0.2 of the peak-only method dropped good buses (IEEE 123, droop, mild day x1.4:
   4 violation hours against 2). If the rule leaves fewer than N candidates it is halved
   until N fit.

The droop is the response a hub has without communication; a coordinated controller (oracle,
``droop-coord``) can drive the same hubs harder, so for it the estimate is a floor. EV energy
limits are not modelled. Costs one solve per candidate and one per hour (IEEE 123: 70
candidates; IEEE 8500: 647).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from v2gctl.controllers.droop import PAPER
from v2gctl.errors import ConfigError, SolveError
from v2gctl.metrics import V_MIN

if TYPE_CHECKING:
    from v2gctl.engine import FeederEngine

AUTO_PREFIX = "auto:"
_AUTO = re.compile(r"^auto:(\d+)$")
#: Electrical distance (0..1) a new hub keeps from every chosen one, where the feeder allows.
MIN_ELECTRICAL_DISTANCE = 0.02
#: The hubs' response in the day estimate: the paper's Volt-Var / Volt-Watt droop, and its
#: steepest slope (1/pu), which sets the damping of the fixed point.
RESPONSE_SLOPE = float(np.max(np.abs(np.diff(PAPER.y) / np.diff(PAPER.v))))
#: The fixed point stops when no hub's output moves by more than this fraction of its rating.
RESPONSE_TOLERANCE = 1e-7
MAX_RESPONSE_ITERATIONS = 5000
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
            f"three-phase primary buses, for the day's hours with local droop, sensitivities at "
            f"the peak load multiplier {self.peak_load_multiplier:g}, min. electrical distance "
            f"{self.min_distance:g})"
        )


@dataclass(frozen=True)
class DayEstimate:
    """Step 3's linear model of the day, over the V2G-active hours (an idle hour is the same
    for every placement). Arrays index the candidates in the order of ``candidates``."""

    candidates: tuple[str, ...]
    peak_load_multiplier: float
    #: Active hours: the metric nodes' mean voltage with the hubs idle.
    idle_mean: np.ndarray
    #: Active hours x candidates: each candidate bus's mean voltage with the hubs idle.
    idle_bus: np.ndarray
    #: ``[b, a]``: the change of bus b's mean voltage for a full-rating hub at a.
    mutual: np.ndarray
    #: Candidates: the change of the metric nodes' mean for a full-rating hub there.
    mean_gain: np.ndarray

    def outputs(self, sets: np.ndarray) -> np.ndarray:
        """Each hub's droop output, a fraction of its rating (hours x placements x hubs), for
        placements ``sets`` (placements x hubs, candidate indices)."""
        m = self.mutual[sets[:, :, None], sets[:, None, :]]  # placements x [b, a]
        v_idle = self.idle_bus[:, sets]
        # Damped so that the iteration contracts: the step is 1 / (1 + the largest loop gain,
        # the curve's slope times a row sum of m), per placement.
        gain = RESPONSE_SLOPE * np.abs(m).sum(axis=2).max(axis=1)
        step = (1.0 / (1.0 + gain))[None, :, None]
        u = np.zeros(v_idle.shape)
        if not u.size:  # a day without V2G hours
            return u
        for _ in range(MAX_RESPONSE_ITERATIONS):
            change = PAPER(v_idle + np.einsum("pba,hpa->hpb", m, u)) - u
            u += step * change
            if np.abs(change).max() < RESPONSE_TOLERANCE:
                break
        return u

    def hourly_means(self, sets: np.ndarray) -> np.ndarray:
        """The metric nodes' estimated mean voltage, active hours x placements."""
        u = self.outputs(sets)
        return self.idle_mean[:, None] + np.einsum("hpk,pk->hp", u, self.mean_gain[sets])

    def placement_means(self, buses: Sequence[str]) -> np.ndarray:
        """The estimated mean of each active hour with hubs at ``buses`` (candidates)."""
        sets = np.array([[self.candidates.index(b) for b in buses]])
        return self.hourly_means(sets)[:, 0]


def day_estimate(
    feeder: str | Path,
    count: int,
    *,
    load_multipliers: Sequence[float],
    p_max_kw: float,
    q_max_kvar: float,
    vminpu: float,
    v2g_active: Sequence[bool] | None = None,
    metric_nodes: str = "all",
) -> DayEstimate:
    """Steps 1 to 3 for the day of hourly ``load_multipliers`` (hubs idle where
    ``v2g_active`` is false); ``count`` hubs are checked against the candidates."""
    from v2gctl.engine import FeederEngine, HubModel
    from v2gctl.metrics import metric_node_indices

    day = np.asarray(load_multipliers, dtype=float)
    active = np.ones(day.size, bool) if v2g_active is None else np.asarray(v2g_active, bool)
    engine = FeederEngine(feeder, regulators=False)
    nodes = metric_node_indices(metric_nodes, engine.node_base_kv_ll())
    candidates = _checked_candidates(engine, count)
    engine.add_hubs(candidates, HubModel(vminpu=vminpu))
    peak = float(day.max())
    engine.set_load_multiplier(peak)
    sens = _sensitivities(engine, p_max_kw, q_max_kvar)
    idle = _idle_day(engine, day[active])
    bus_rows = np.array([_bus_mean_row(engine, b) for b in candidates])  # candidates x nodes
    return DayEstimate(
        candidates=tuple(candidates),
        peak_load_multiplier=peak,
        idle_mean=idle[:, nodes].mean(axis=1),
        idle_bus=idle @ bus_rows.T,
        mutual=bus_rows @ sens.T,
        mean_gain=sens[:, nodes].mean(axis=1),
    )


def site_hubs(feeder: str | Path, count: int, **day: Any) -> Siting:
    """Choose ``count`` hub buses on ``feeder`` by the greedy method of this module; ``day``
    as :func:`day_estimate` takes it."""
    estimate = day_estimate(feeder, count, **day)
    own = np.diag(estimate.mutual)  # dv_a[a]: each hub's effect on its own bus
    closeness = estimate.mutual * estimate.mutual.T / np.maximum(np.outer(own, own), 1e-12)
    distance = 1.0 - np.sqrt(np.clip(closeness, 0.0, 1.0))
    min_distance = MIN_ELECTRICAL_DISTANCE
    while True:
        chosen = _greedy(estimate, own, distance, count, min_distance)
        if len(chosen) == count:
            break
        min_distance /= 2
    return Siting(
        tuple(estimate.candidates[i] for i in chosen),
        len(estimate.candidates),
        min_distance,
        estimate.peak_load_multiplier,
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


def _sensitivities(engine: FeederEngine, p_kw: float, q_kvar: float) -> np.ndarray:
    """Each node's voltage change (columns) for a full-rating hub at each candidate (rows)."""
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
    return sens


def _idle_day(engine: FeederEngine, load_multipliers: np.ndarray) -> np.ndarray:
    """Node voltages (hours x nodes) of the given hours with every hub idle."""
    zeros = np.zeros(len(engine.hub_buses))
    engine.set_hub_setpoints(zeros, zeros)
    rows = []
    for lam in load_multipliers:
        engine.set_load_multiplier(float(lam))
        rows.append(_solved(engine, f"with the hubs idle (hour at load multiplier {lam:g})"))
    return np.array(rows).reshape(len(load_multipliers), len(engine.node_names))


def _solved(engine: FeederEngine, what: str) -> np.ndarray:
    """A solve, or a short SolveError (the engine's would list every candidate's setpoint)."""
    try:
        return engine.solve()
    except SolveError:
        raise SolveError(
            f"hub siting: the power flow did not converge at load multiplier "
            f"{engine.load_multiplier:g} {what}; try a smaller --load-scale"
        ) from None


def _bus_mean_row(engine: FeederEngine, bus: str) -> np.ndarray:
    row = np.zeros(len(engine.node_names))
    idx = engine.node_indices(bus)
    row[idx] = 1.0 / len(idx)
    return row


def _greedy(
    estimate: DayEstimate, own: np.ndarray, distance: np.ndarray, count: int, min_distance: float
) -> list[int]:
    """Indices of up to ``count`` candidates, each round the best estimated day (step 4)."""
    chosen: list[int] = []
    allowed = np.ones(len(own), dtype=bool)
    while len(chosen) < count and allowed.any():
        options = np.flatnonzero(allowed)
        sets = np.column_stack([np.tile(chosen, (options.size, 1)).astype(int), options])
        means = estimate.hourly_means(sets)  # hours x options
        hours = (means < V_MIN).sum(axis=0)
        # Rounded so that placements equal but for float noise tie, and the next key decides.
        shortfall = np.round(np.maximum(V_MIN - means, 0.0).sum(axis=0), 9)
        total = np.round(means.sum(axis=0), 9)
        # lexsort: the last key sorts first and the sort is stable, so the order is total.
        best = int(options[np.lexsort((-own[options], -total, shortfall, hours))[0]])
        chosen.append(best)
        allowed &= distance[best] >= min_distance
        allowed[best] = False
    return chosen
