"""``mpc``: a receding-horizon controller that plans on the forecast and the observed fleet.

Each hour it knows what a real operator knows: the observation (voltages, the present λ, the
fleet view per hub) and the forecast (``context.profile``: the nominal λ and participation of
the hours ahead). It plans the rest of the day with the oracle's planner
(:mod:`v2gctl.optimal.plan`: OpenDSS sensitivities, the greedy choice of hours to fix, the
EV energy over the day) on a stand-in fleet it tracks (:mod:`v2gctl.optimal.forecast`: the
fleet file's SOC spread at first, then the last hour's stand-in moved on by the setpoints it
applied, each hour shifted to show the observed SOC and capability), applies the plan's first
hour and plans again the next hour. It never reads the fleet seed, the true future
(``context.extras["actual_day"]`` is the oracle's), or the oracle's plan; a test proves the
first action depends only on the forecast and the past.

Objectives: ``objective=hours`` (default): the fewest violation hours, then the highest
minimum (the unfixed hours are lifted, but only where no fixed hour lies ahead: a plan on a
forecast cannot count on the energy a later fixed hour was planned to leave: lifting anyway,
tried on five hubs, aggressive, seed 1, load noise 0, gave Min 0.812 for 12 violation hours
instead of 0.808 for 11), then the least battery energy. ``hour_kwh=K``: the least battery
kWh + K per violation hour, so an hour that costs more than K kWh to fix is
left in violation and its energy kept in the batteries (the operator's price of an hour outside
the band). The plan may charge the EVs in hours that are in the band without help
(``charge=yes``, the default).
"""

from __future__ import annotations

import copy
from typing import Any, ClassVar

import numpy as np

from v2gctl.controllers.base import (
    Controller,
    ControllerContext,
    Observation,
    raise_unknown_options,
)
from v2gctl.controllers.oracle import normalised, parse_band, parse_number, parse_switch
from v2gctl.errors import ConfigError

#: Objectives of ``objective=`` (``hour_kwh=K`` prices hours instead).
OBJECTIVES = ("hours",)
#: Water-level bisection steps per plan (the oracle's 10 resolve the level to 1e-4 pu; the
#: level only ranks days by their Min, and a plan is made every hour).
LEVEL_STEPS = 6
#: The largest price of a violation hour accepted, kWh.
MAX_HOUR_KWH = 1e6


class MPC(Controller):
    """Receding-horizon planning on the forecast and the observed fleet (deployable).

    Options (``--option KEY=VALUE``):
        objective: ``hours`` (default; see the module docstring).
        hour_kwh: the battery kWh one violation hour is worth (>= 0); unset: any number.
        charge: ``yes`` (default) or ``no``: whether the plan may charge the EVs.
        scarcity: ``no`` (default) or ``yes``: on EV days with several hubs, each hub's kWh
            priced by its scarcity (the oracle's option; on 30 five-hub aggressive
            fleet-aware days one hour fewer on one, worse on none, 0-6 % more kWh on most).
        threshold, margin, v_max: as the oracle's (0.95, 3e-4, 1.05 pu).
    """

    OPTIONS: ClassVar[tuple[str, ...]] = (
        "objective",
        "hour_kwh",
        "charge",
        "scarcity",
        "threshold",
        "margin",
        "v_max",
    )
    description = "receding-horizon plan on the forecast and the observed fleet (deployable)"

    def __init__(self, context: ControllerContext, **options: str) -> None:
        self.context = context
        raise_unknown_options(type(self).__name__, options, self.OPTIONS)
        if context.profile is None:
            raise ConfigError("mpc needs the day's forecast (profile) in its context")
        self.objective = options.get("objective", OBJECTIVES[0])
        if self.objective not in OBJECTIVES:
            raise ConfigError(
                f"mpc option objective={self.objective!r} is not valid; "
                f"valid: {', '.join(OBJECTIVES)}"
            )
        self.hour_kwh: float | None = None
        if "hour_kwh" in options:
            self.hour_kwh = parse_number(
                "hour_kwh", options["hour_kwh"], 0.0, MAX_HOUR_KWH, owner="mpc"
            )
        self.charge = parse_switch("mpc", "charge", options.get("charge", "yes"))
        self.scarcity = parse_switch("mpc", "scarcity", options.get("scarcity", "no"))
        self.threshold, self.margin, self.v_max = parse_band("mpc", options)
        self.p_max = np.array([h.p_max_kw for h in context.hubs], dtype=float)
        self.q_max = np.array([h.q_max_kvar for h in context.hubs], dtype=float)
        self._planner: Any = None
        self._fleet_cfg: Any = None
        #: Plans made since the last reset (one per hour acted in).
        self.plans = 0
        #: (hour, participation, stand-in fleet, setpoints) of the last hour acted in.
        self._last: tuple[int, float, Any, np.ndarray] | None = None

    def reset(self, seed: int | None = None) -> None:
        """A new day: nothing carries over but what the planner learnt about the feeder.

        The seed is not read: the fleet it draws is only known through observations.
        """
        self.plans = 0
        self._last = None

    def act(self, observation: Observation) -> np.ndarray:
        x = self.plan_hour(observation)
        return normalised(x, self.p_max, self.q_max)

    def plan_hour(self, observation: Observation) -> np.ndarray:
        """The setpoints (kW, kvar) of the plan made at this hour, for this hour."""
        from v2gctl.optimal.forecast import forecast_day, observed_participation, observed_supply

        hour, fleet = observation.hour, observation.fleet
        planner = self._get_planner()
        forecast = self.context.profile
        assert forecast is not None
        self.plans += 1
        if fleet is None or self._fleet_cfg is None:  # no energy coupling: this hour only
            day = forecast_day(forecast, hour, observation.load_multiplier, None)
            only = np.zeros(len(day.v2g_active), dtype=bool)
            only[hour] = True
            day = type(day)(day.name, day.load_multiplier, day.participation, only, day.source)
            planner.restart(day, planner.make_supply, hour)
            return planner.plan().x[hour]
        cfg = self._fleet_cfg
        share = observed_participation(fleet, cfg.evs_per_hub)
        day = forecast_day(forecast, hour, observation.load_multiplier, share)
        stand_in = observed_supply(cfg, self.context.hubs, fleet, self._expected(hour))
        planner.restart(day, lambda: copy.deepcopy(stand_in), hour)
        x = planner.plan().x[hour]
        self._last = (hour, share, stand_in, x)
        return x

    def _expected(self, hour: int) -> Any:
        """The last hour's stand-in fleet moved on by the setpoints applied in it (what this
        controller expects the fleet to be now); ``None`` when it did not act the hour before."""
        from v2gctl.optimal.forecast import advanced

        if self._last is None or self._last[0] != hour - 1:
            return None
        last_hour, share, stand_in, x = self._last
        return advanced(stand_in, last_hour, share, x)

    def _get_planner(self) -> Any:
        if self._planner is None:
            from v2gctl.optimal.plan import DayPlanner, shared_planning
            from v2gctl.supply import RatedSupply

            ctx = self.context
            if ctx.ev_constraints:
                from v2gctl.fleet import load_fleet

                self._fleet_cfg = load_fleet(ctx.fleet)
            shared = shared_planning(ctx)  # in a ``compare``, the oracle's too
            self._planner = DayPlanner(
                shared.engine,
                ctx.profile,  # type: ignore[arg-type]
                self.p_max,
                self.q_max,
                lambda: RatedSupply(ctx.hubs),
                threshold=self.threshold,
                margin=self.margin,
                v_max=self.v_max,
                objective="hours",
                charge=self.charge,
                scarcity=self.scarcity,
                hour_kwh=self.hour_kwh,
                first_hour_only=True,
                level_steps=LEVEL_STEPS,
                protect_fixed=True,
                sensitivities=shared.sensitivities,
                solved=shared.solved,
            )
        return self._planner
