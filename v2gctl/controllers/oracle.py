"""The optimal-dispatch reference: the best the hubs can physically do on the paper's metrics.

A centralised controller that knows the day (the profile and, with EV constraints, the
fleet and its seed) and plans it in :meth:`Oracle.reset` on a private feeder engine and a
private copy of the supply (:mod:`v2gctl.optimal.plan`). Each hour it returns the planned
setpoints; what counts is still the simulator's own OpenDSS solve.

Objective, lexicographic, on the paper's table: first the fewest violation hours (hourly
feeder mean below 0.95 pu), then the highest minimum of the hourly means, then the least
battery energy; no node is pushed above 1.05 pu. With EV constraints the energy over the day
is spent where it removes the most violation hours, and what is left lifts the worst hours.

It may charge the EVs (``charge=yes``, the default) in hours that are in the band without the
hubs, keeping them there: the day is planned with and without charging and the better plan
kept, so charging never costs a violation hour (once, on a day with no such hour: both plans
would be the same; the two planners share what they solve). The charging plan comes first:
the other's water level stops once it cannot reach that plan's Min.

With forecast error (``--load-noise``, ``--participation-noise``) the oracle plans the day
that actually happens: it alone reads ``context.extras["actual_day"]`` (seed -> the actual
:class:`~v2gctl.profiles.DayProfile`), which the simulator provides so that the bound stays a
bound. Every deployable controller plans on ``context.profile``, the forecast.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from v2gctl.controllers.base import (
    Controller,
    ControllerContext,
    Observation,
    raise_unknown_options,
)
from v2gctl.errors import ConfigError
from v2gctl.supply import HubSupply, make_supply

#: How far (relative) the fleet the plan saw may differ from the one observed before the
#: oracle re-solves the hour on what it observes.
SYNC_TOL = 1e-6


def parse_switch(owner: str, key: str, text: str) -> bool:
    """A yes/no controller option."""
    value = SWITCH.get(text.strip().lower())
    if value is None:
        raise ConfigError(f"{owner} option {key}={text!r} is not valid; valid: yes, no")
    return value


SWITCH = {"yes": True, "true": True, "on": True, "no": False, "false": False, "off": False}


def parse_number(key: str, text: str, low: float, high: float, owner: str = "oracle") -> float:
    """A numeric controller option within [low, high]."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not low <= value <= high:
        raise ConfigError(f"{owner} option {key}={text!r} must be a number in [{low:g}, {high:g}]")
    return value


def normalised(x: np.ndarray, p_max: np.ndarray, q_max: np.ndarray) -> np.ndarray:
    """Setpoints ``[P_1..P_n, Q_1..Q_n]`` (kW, kvar) as the (n, 2) action in [-1, 1]."""
    n = len(p_max)
    a_p = np.divide(x[:n], p_max, out=np.zeros(n), where=p_max > 0)
    a_q = np.divide(x[n:], q_max, out=np.zeros(n), where=q_max > 0)
    return np.clip(np.column_stack([a_p, a_q]), -1.0, 1.0)


def parse_band(owner: str, options: Mapping[str, str]) -> tuple[float, float, float]:
    """The ``threshold``, ``margin`` and ``v_max`` options (pu) of a planning controller."""
    return (
        parse_number("threshold", options.get("threshold", "0.95"), 0.5, 1.2, owner),
        parse_number("margin", options.get("margin", "3e-4"), 0.0, 0.05, owner),
        parse_number("v_max", options.get("v_max", "1.05"), 1.0, 1.5, owner),
    )


class Oracle(Controller):
    """Centralised optimal dispatch with perfect knowledge of the day (the best possible).

    Options (``--option KEY=VALUE``):
        threshold: the hourly-mean voltage below which an hour is a violation (0.95 pu).
        margin: how far above the threshold the oracle aims, pu (default 3e-4).
        v_max: the node voltage cap, pu (default 1.05).
        objective: ``table`` (default: fewest violation hours, then the highest minimum
            hourly mean, then the least energy) or ``hours`` (fewest violation hours, then
            the least energy).
        charge: ``yes`` (default) or ``no``: whether the EV plan may charge the fleet.
        scarcity: ``no`` (default) or ``yes``: on EV days with several hubs, also plan with
            each hub's kWh priced by its scarcity and keep the better plan (a tighter bound
            on 54 of 60 five-hub aggressive fleet-aware days, worse on none; 2-3x the CPU).
    """

    OPTIONS: ClassVar[tuple[str, ...]] = (
        "threshold",
        "margin",
        "v_max",
        "objective",
        "charge",
        "scarcity",
    )
    description = "optimal dispatch knowing the whole day (SLP on OpenDSS; the best possible)"

    def __init__(self, context: ControllerContext, **options: str) -> None:
        self.context = context
        raise_unknown_options(type(self).__name__, options, self.OPTIONS)
        if context.profile is None:
            raise ConfigError("the oracle needs the day's profile in its context")
        self.threshold, self.margin, self.v_max = parse_band("oracle", options)
        from v2gctl.optimal.plan import OBJECTIVES

        self.objective = options.get("objective", OBJECTIVES[0])
        if self.objective not in OBJECTIVES:
            raise ConfigError(
                f"oracle option objective={self.objective!r} is not valid; "
                f"valid: {', '.join(OBJECTIVES)}"
            )
        self.charge = parse_switch("oracle", "charge", options.get("charge", "yes"))
        self.scarcity = parse_switch("oracle", "scarcity", options.get("scarcity", "no"))
        self.p_max = np.array([h.p_max_kw for h in context.hubs], dtype=float)
        self.q_max = np.array([h.q_max_kvar for h in context.hubs], dtype=float)
        self._planning: Any = None
        self._plans: dict[int, Any] = {}
        self.plan: Any = None
        #: Hours re-solved because the observed fleet differed from the planned one.
        self.resolved_hours = 0

    def _make_supply(self, seed: int) -> HubSupply:
        ctx = self.context
        return make_supply(ctx.hubs, ctx.fleet if ctx.ev_constraints else None, seed=seed)

    def day(self, seed: int) -> Any:
        """The day the oracle plans: the actual one when the simulator tells it."""
        actual = self.context.extras.get("actual_day")
        return actual(seed) if callable(actual) else self.context.profile

    def planner(self, seed: int, *, charge: bool = False, scarcity: bool = False) -> Any:
        from v2gctl.optimal.plan import DayPlanner, shared_planning

        # The planners of a day and every day share one engine and what is solved on it
        # (they meet many of the same hours); in a ``compare``, mpc's too.
        if self._planning is None:
            self._planning = shared_planning(self.context)
        shared = self._planning
        return DayPlanner(
            shared.engine,
            self.day(seed),
            self.p_max,
            self.q_max,
            lambda: self._make_supply(seed),
            threshold=self.threshold,
            margin=self.margin,
            v_max=self.v_max,
            objective=self.objective,
            charge=charge,
            scarcity=scarcity,
            sensitivities=shared.sensitivities,
            solved=shared.solved,
        )

    def _best_plan(self, seed: int) -> Any:
        """The day's plan: the best of its candidates, each planned against the best so far
        (its water level stops once it cannot win; a tie keeps the earlier). With charging
        allowed on an EV day, the charging plan first, then the plan without. With the
        ``scarcity`` option, an EV day with several hubs plans both by the SLP's capped rule,
        unpriced (the default plans, first, so on the same engine history), then at scarcity
        prices, kept where better: the price is a heuristic, and alone it gave a lower Min
        on 5 of 60 five-hub aggressive days under load noise (the same or a higher on 55)."""
        ev = self.context.ev_constraints
        # One hub: nothing to price against (DayPlanner).
        priced = self.scarcity and ev and len(self.p_max) > 1
        candidates = []
        for scarcity in (False, True) if priced else (False,):
            if self.charge and ev:
                charging = self.planner(seed, charge=True, scarcity=scarcity)
                if charging.may_charge():  # else it would plan the same day again
                    candidates.append(charging)
            candidates.append(self.planner(seed, scarcity=scarcity))
        best = None
        for planner in candidates:
            plan = planner.plan(rival=best)
            hours = list(range(len(plan.means)))
            key = (self.threshold, self.objective, hours)
            if best is None or plan.score(*key) < best.score(*key):
                best = plan
        return best

    def reset(self, seed: int | None = None) -> None:
        """Plan the day (once per seed)."""
        seed = self.context.seed if seed is None else int(seed)
        if seed not in self._plans:
            self._plans[seed] = self._best_plan(seed)
        self.plan = self._plans[seed]
        self._seed = seed

    def act(self, observation: Observation) -> np.ndarray:
        if self.plan is None:
            self.reset(self.context.seed)
        hour = observation.hour
        x = self.plan.x[hour]
        planned = self.plan.discharge_avail(hour)
        fleet = observation.fleet
        if fleet is not None and planned is not None:
            seen = np.asarray(fleet.p_discharge_avail_kw, dtype=float)
            if np.any(np.abs(seen - planned) > SYNC_TOL * (1.0 + np.abs(planned))):
                x = self._resolve(observation)
        return normalised(x, self.p_max, self.q_max)

    def _resolve(self, observation: Observation) -> np.ndarray:
        """The hour's optimum on the fleet as observed (the plan no longer matches it)."""
        from v2gctl.optimal.plan import hour_limits

        self.resolved_hours += 1
        planner = self.planner(self._seed)

        class _Seen:
            cfg = getattr(planner.make_supply(), "cfg", None)

            def view(self) -> Any:
                return observation.fleet

        limits = hour_limits(_Seen(), self.p_max, self.q_max)  # type: ignore[arg-type]
        return planner.solve(observation.hour, limits, self.threshold + self.margin)
