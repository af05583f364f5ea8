"""The oracle's day: which hours to fix, and how the EV energy is spread over the day.

The objective is the paper's table read lexicographically (``objective="table"``): the fewest
violation hours (hourly feeder mean below 0.95 pu), then the highest minimum of the hourly
means, then the least battery energy. ``objective="hours"`` drops the second stage: the least
energy that removes every avoidable violation hour (unfixable hours are still lifted).

Without EV constraints the hours are independent: each hour's best mean ``M_t`` comes from
the SLP of :mod:`~v2gctl.optimal.slp` (maximise), the day's best minimum is ``L = min M_t``
(or an idle hour outside the V2G window), and each hour then gets the least-energy dispatch
that reaches ``max(L, 0.95 + margin)`` where it can (its maximum where it cannot).

With EV constraints the fleet's energy couples the hours. The planner knows the day (profile
and fleet seed) and simulates it on a private copy of the supply, hour by hour, with the same
allocation and SOC model the simulator uses:

1. greedy: hours are tried cheapest first (smallest idle shortfall); an hour joins the set of
   fixed hours only if the whole day, replayed from that hour on, still fixes every hour in
   the set (spending energy early can starve a later hour);
2. water level: a common floor ``L`` under every active hour (``hours``: under the unfixed
   hours only) is raised by bisection as long as every fixed hour stays fixed.

Charging (``charge=True``, EV days): in an active hour that is in the band without the hubs
and needs no lift, the plan charges the plugged-in EVs as hard as the hour allows while its
mean stays at or above its target (:meth:`DayPlanner.charge`): energy taken where it costs no
violation hour, for the hours that need it. ``hour_kwh=K`` prices a violation hour at K kWh of
battery energy: the greedy step then keeps an hour only if fixing it costs at most K more
kWh, and nothing is spent lifting hours that stay violated.

``first_hour`` plans the rest of a day (a receding-horizon controller's view): the supply
factory then gives the state at that hour and earlier hours are left alone.

Greedy and bisection are heuristics on a problem with integer hours: the plan is an upper
reference that no controller in this package beats, not a proven global optimum.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from v2gctl.controllers.base import FleetView
from v2gctl.engine import FeederEngine
from v2gctl.errors import SolveError
from v2gctl.optimal.sensitivity import SensitivityCache, solve_at
from v2gctl.optimal.slp import (
    CAPPED_TOL,
    EQUAL_TOL,
    POLYGON,
    HourLimits,
    mean,
    solve_hour,
    violation,
)
from v2gctl.profiles import DayProfile
from v2gctl.supply import HubSupply

#: An hour counts as fixed when its mean is at least the threshold plus this (pu), so that
#: the simulator's own solve (warm-started differently, ~1e-7 pu apart) agrees.
FIXED_SLACK = 1e-4
#: Bisection steps of the water level.
LEVEL_STEPS = 10
#: How far above a water level the SLP aims (its tolerance is 2e-5 pu).
LEVEL_MARGIN = 5e-5
#: A target no hour reaches: the SLP then maximises the hourly mean (within the node caps).
MAXIMISE = 2.0
#: Tries of a charge share (each one OpenDSS solve).
CHARGE_STEPS = 6
#: Hour solutions a planner remembers before it starts again (each a few setpoints).
SOLVED_ENTRIES = 50_000
#: ``table``: fewest violation hours, then the highest hourly-mean minimum, then the least
#: energy; ``hours``: fewest violation hours, then the least energy.
OBJECTIVES = ("table", "hours")


@dataclass
class DayPlan:
    """Setpoints for every hour (kW, kvar; rows ``[P_1..P_n, Q_1..Q_n]``) and what they give."""

    x: np.ndarray
    means: np.ndarray
    targets: dict[int, float]
    #: Each hour's fleet view the plan saw; ``None`` without a fleet. Kept as the fleet
    #: handed it (its capability computed when first read): a replay that is thrown away
    #: never computes its idle hours' capability.
    views: list[FleetView | None]
    #: Supply state before each hour (EV days), to replay the day from any hour.
    states: dict[int, Any] = field(default_factory=dict, repr=False)
    #: Battery energy the day discharges, as the supply counts it (kWh).
    cost_kwh: float = 0.0
    simulations: int = 0

    def discharge_avail(self, hour: int) -> np.ndarray | None:
        """The hour's discharge capability the plan saw (kW per hub); ``None`` without a fleet."""
        view = self.views[hour]
        return None if view is None else np.array(view.p_discharge_avail_kw)

    def fixed(self, threshold: float) -> set[int]:
        return {h for h in self.targets if self.means[h] >= threshold + FIXED_SLACK}

    def score(self, threshold: float, objective: str, hours: Sequence[int]) -> tuple:
        """Smaller is better: violation hours among ``hours``, then (``table``) the lowest
        mean negated, then the energy."""
        means = self.means[list(hours)]
        worst = -float(means.min()) if objective == "table" else 0.0
        return (int(np.sum(means < threshold)), worst, self.cost_kwh)


def hour_limits(
    supply: HubSupply, p_max: np.ndarray, q_max: np.ndarray, asking: int = 0
) -> HourLimits:
    """The hub limits and energy cost this hour, read from the supply; with ``asking``
    (the hours after this one that will ask the hubs for energy) each hub's kWh at its
    :func:`scarcity_price`."""
    view = supply.view()
    if view is None:
        return HourLimits(-p_max, p_max, q_max)
    avail = np.asarray(view.p_discharge_avail_kw, dtype=float)
    cfg = getattr(supply, "cfg", None)
    zero = np.zeros_like(p_max)
    if cfg is None:  # an unknown fleet model: its discharge capability bounds P
        return HourLimits(zero, np.minimum(p_max, avail), q_max)
    eta = float(cfg.discharge_efficiency)
    price = scarcity_price(cfg, view, p_max, q_max, asking) if asking else None
    if cfg.reactive_power == "battery":
        return HourLimits(
            zero, p_max, q_max, s_cap=eta * avail, eta=eta, apparent=True, price=price
        )
    return HourLimits(zero, np.minimum(p_max, eta * avail), q_max, eta=eta, price=price)


#: The most a hub's kWh may cost against a hub with energy to spare (keeps the LP scaled).
MAX_PRICE = 100.0


def scarcity_price(
    cfg: Any, view: FleetView, p_max: np.ndarray, q_max: np.ndarray, asking: int
) -> np.ndarray:
    """What a battery kWh of each hub is worth this hour: what the ``asking`` later hours
    could draw from it (its rating, battery side, every hour) over the energy its EVs still
    hold above the V2G floor, at least 1.

    Why: the hubs' effect on the feeder mean differs (844 and 860 lift it most per kW), so
    the least-energy hour takes them first; their EVs then run low (and their capability with
    them) while 890's keep theirs, and a later hour that needs 844 cannot be fixed. Energy
    used now is energy missing later, and it is missed most where it is scarce against what
    the rest of the day will ask: a hub that could serve every later hour at full rating is
    not scarce (price 1); one whose store covers a third of that costs three times as much,
    so the hour spends the hubs with energy to spare first. The store is read from the fleet
    mean SOC (capacity times SOC above ``soc_min``, new packs): an estimate, not the packs'
    exact integral, which only ranks the hubs.
    """
    left = (
        cfg.evs_per_hub
        * cfg.capacity_kwh
        * np.maximum(np.asarray(view.mean_soc) - cfg.soc_min, 0.0)
    )
    ask = asking * np.hypot(p_max, q_max) / float(cfg.discharge_efficiency)
    return np.clip(ask / np.maximum(left, ask / MAX_PRICE), 1.0, MAX_PRICE)


def _inside(limits: HourLimits, x: np.ndarray) -> np.ndarray:
    """``x`` moved inside the hour's limits (a warm start from another plan)."""
    lo, hi = limits.box()
    x = np.clip(x, lo, hi)
    if limits.s_cap is not None:
        n = limits.n
        s = np.hypot(x[:n], x[n:])
        room = limits.s_cap * np.cos(np.pi / POLYGON)
        scale = np.where(s > room, room / np.maximum(s, 1e-12), 1.0)
        x = x * np.concatenate([scale, scale])
    return x


def _limits_key(limits: HourLimits) -> tuple:
    """The hour's limits as a hashable key (exact: the same bytes, the same SLP)."""
    s_cap = None if limits.s_cap is None else limits.s_cap.tobytes()
    price = None if limits.price is None else limits.price.tobytes()
    arrays = (limits.p_lo, limits.p_hi, limits.q_max)
    return (*(a.tobytes() for a in arrays), s_cap, limits.eta, limits.apparent, price)


@dataclass
class Planning:
    """What the planners of one scenario share (:func:`sharing_planning`): the engine, the
    Jacobians measured on it and the hour solutions found on it (keyed by everything the SLP
    reads)."""

    engine: FeederEngine
    sensitivities: SensitivityCache = field(default_factory=SensitivityCache)
    solved: dict[tuple, np.ndarray] = field(default_factory=dict)


#: Scenario -> its planning, while :func:`sharing_planning` is open (``None``: not open).
_SHARED: dict[tuple, Planning] | None = None


@contextmanager
def sharing_planning() -> Iterator[None]:
    """Within: the oracles and ``mpc`` of one scenario (feeder, regulators, hubs, hub model,
    EV setting, fleet and day) plan on one engine and reuse each other's hour solutions
    where an hour's inputs are the same (the oracle's no-EV day solves the very hours
    ``mpc`` solves), instead of compiling an engine and solving them again per controller;
    ``compare`` opens one around its rows. Outside, each controller plans on its own engine.

    Scoped, not process-wide: a plan's bisection decisions turn on ~1e-7 pu, which another
    history of solves on the engine moves (sharing across the paper's scenarios moved the
    five-hub aggressive EV oracle's Min by 2e-4), so a row must not depend on what else ran
    in the process: a sweep's tasks, or another scenario's rows.
    """
    global _SHARED
    outer = _SHARED
    _SHARED = {} if outer is None else outer
    try:
        yield
    finally:
        _SHARED = outer


def shared_planning(context: Any) -> Planning:
    """The planning of the context's scenario inside :func:`sharing_planning` (a new one
    the first time); outside, a new one."""
    from v2gctl.optimal.forecast import planning_engine

    if _SHARED is None:
        return Planning(planning_engine(context))
    day = context.profile
    arrays = () if day is None else (day.load_multiplier, day.participation, day.v2g_active)
    key = (
        context.feeder,
        context.regulators,
        context.hub_buses,
        context.hub_vminpu,
        context.ev_constraints,
        context.fleet,
        *(np.asarray(a, dtype=float).tobytes() for a in arrays),
    )
    if key not in _SHARED:
        _SHARED[key] = Planning(planning_engine(context))
    return _SHARED[key]


class DayPlanner:
    """Plans a day on a private engine and a private supply copy.

    Args:
        engine: a private feeder engine with the scenario's hubs (same hub model).
        profile: the day.
        p_max, q_max: hub ratings (kW, kvar).
        make_supply: builds a fresh supply reset to the day's seed.
        threshold: the violation threshold of the hourly mean (0.95 pu).
        margin: how far above the threshold the SLP aims (pu).
        v_max: the upper voltage limit of every node (1.05 pu).
        objective: one of :data:`OBJECTIVES`.
        charge: charge the EVs in hours that are in the band without help (EV days).
        hour_kwh: the battery kWh one violation hour is worth (``None``: any number).
        first_hour: the first hour the plan may act in (earlier hours stay idle).
        first_hour_only: only the first hour's setpoints will be used (a receding-horizon
            controller): work that cannot change them is skipped.
        level_steps: bisection steps of the water level.
        protect_fixed: lift unfixed hours only once no fixed hour lies ahead (a plan on a
            forecast cannot count on the energy its fixed hours were planned to leave).
        sensitivities: the Jacobians measured on ``engine`` (share one between planners on
            the same engine; a new one by default).
        solved: the hour solutions found on ``engine`` (share one between planners on the
            same engine, as :meth:`solve` keys them by everything the SLP reads; a new one by
            default).
        scarcity: EV days with several hubs: solve the hours to convergence with each
            hub's kWh at its :func:`scarcity_price` (default, and always with one hub: by the
            SLP's capped rule, unpriced; the controllers' ``scarcity`` option).
    """

    def __init__(
        self,
        engine: FeederEngine,
        profile: DayProfile,
        p_max: np.ndarray,
        q_max: np.ndarray,
        make_supply: Callable[[], HubSupply],
        *,
        threshold: float = 0.95,
        margin: float = 3e-4,
        v_max: float = 1.05,
        objective: str = "table",
        charge: bool = False,
        hour_kwh: float | None = None,
        first_hour: int = 0,
        first_hour_only: bool = False,
        level_steps: int = LEVEL_STEPS,
        protect_fixed: bool = False,
        sensitivities: SensitivityCache | None = None,
        solved: dict[tuple, np.ndarray] | None = None,
        scarcity: bool = False,
    ) -> None:
        self.engine = engine
        # One hub has no other to spend first: its price would only scale its cost.
        self.scarcity = scarcity and len(p_max) > 1
        self.p_max, self.q_max = np.asarray(p_max, float), np.asarray(q_max, float)
        self.make_supply = make_supply
        self.threshold, self.target, self.v_max = threshold, threshold + margin, v_max
        self.objective = objective
        self.charge_hours, self.hour_kwh = charge, hour_kwh
        self.first_hour_only = first_hour_only
        self.level_steps, self.protect_fixed = level_steps, protect_fixed
        self._set_day(profile, first_hour)
        self._idle: dict[tuple[int, float], np.ndarray] = {}
        self._warm: dict[int, np.ndarray] = {}
        # The day is replayed many times: an hour often meets the same limits, target and
        # warm start again, and the SLP is deterministic in them.
        self._solved: dict[tuple, np.ndarray] = {} if solved is None else solved
        self.sensitivities = SensitivityCache() if sensitivities is None else sensitivities
        self.simulations = 0
        self._rival: DayPlan | None = None  # see plan()
        #: Whether hours are solved to convergence (hours a fleet does not couple; plan()).
        self._converge = True

    def restart(
        self, profile: DayProfile, make_supply: Callable[[], HubSupply], first_hour: int
    ) -> None:
        """Plan again from ``first_hour`` on a new forecast and supply state, keeping what
        this planner learnt (idle solves, each hour's last optimum as a warm start)."""
        self.make_supply = make_supply
        self._set_day(profile, first_hour)
        self.simulations = 0

    def _set_day(self, profile: DayProfile, first_hour: int) -> None:
        """The day to plan from ``first_hour``, and what every replay reads of it per hour
        (as Python floats and a set: a day is replayed a hundred times)."""
        self.profile, self.first_hour = profile, first_hour
        self.active = [h for h in profile.hours if profile.v2g_active[h] and h >= first_hour]
        self._active = frozenset(self.active)
        self._hour_inputs = [
            (float(lam), float(part))
            for lam, part in zip(profile.load_multiplier, profile.participation, strict=True)
        ]

    def _easy(self, hour: int, idle_mean: float | None = None) -> bool:
        """Whether ``hour`` (its idle mean, if known) is fixed with the hubs idle, by
        :data:`FIXED_SLACK` above the threshold; the other hours ask the hubs for energy."""
        if idle_mean is None:
            idle_mean = mean(self.idle_voltages(hour))
        return idle_mean >= self.threshold + FIXED_SLACK

    def _asking_after(self, hour: int) -> int:
        """The active hours after ``hour`` that will ask the hubs for energy (not
        :meth:`_easy`; :func:`scarcity_price`)."""
        return sum(1 for h in self.active if h > hour and not self._easy(h))

    def idle_voltages(self, hour: int) -> np.ndarray:
        lam = float(self.profile.load_multiplier[hour])
        key = (hour, lam)  # a re-planning controller may change an hour's λ
        if key not in self._idle:
            self.engine.set_load_multiplier(lam)
            self._idle[key] = solve_at(self.engine, np.zeros(2 * len(self.p_max)))
        return self._idle[key]

    def solve(self, hour: int, limits: HourLimits, target: float) -> np.ndarray:
        """The hour's SLP optimum (kW, kvar), warm-started from the last answer for the hour;
        an hour met again with the same λ, limits, target and warm start is not re-solved."""
        lam = float(self.profile.load_multiplier[hour])
        warm = self._warm.get(hour)
        warm_key = None if warm is None else warm.tobytes()
        key = (hour, lam, target, self.v_max, _limits_key(limits), warm_key, self._converge)
        x = self._solved.get(key)
        if x is None:
            x = self._solve(hour, limits, target, warm)
            if len(self._solved) >= SOLVED_ENTRIES:
                self._solved.clear()
            self._solved[key] = x
        self._warm[hour] = x
        return x

    def _solve(
        self, hour: int, limits: HourLimits, target: float, warm: np.ndarray | None
    ) -> np.ndarray:
        v_idle = self.idle_voltages(hour)
        self.engine.set_load_multiplier(float(self.profile.load_multiplier[hour]))
        x0 = None if warm is None else _inside(limits, warm)
        cap = np.maximum(self.v_max, v_idle)
        cache, converge = self.sensitivities, self._converge
        sol = solve_hour(
            self.engine, limits, target, cap, x0, sensitivities=cache, converge=converge
        )
        # A warm start that ends worse than the idle hubs is trapped: solve from idle too.
        # (Re-solving every warm answer short of its target from idle, as before, found the
        # same violation to ~1e-8 pu, OpenDSS's own noise, at ~5 ms each.)
        idle = violation(v_idle, target, cap) + (EQUAL_TOL if self._converge else CAPPED_TOL)
        if x0 is not None and sol.violation > max(idle, 1e-6) and x0.any():
            cold = solve_hour(
                self.engine, limits, target, cap, None, sensitivities=cache, converge=converge
            )
            if (cold.violation, cold.cost) < (sol.violation, sol.cost):
                sol = cold
        return sol.x

    # -- simulating a day ----------------------------------------------------------------
    def simulate(
        self,
        targets: Mapping[int, float],
        *,
        base: DayPlan | None = None,
        start: int = 0,
        required: Sequence[int] = (),
        at_least: tuple[Sequence[int], float] | None = None,
    ) -> DayPlan | None:
        """The day with ``targets`` (hour -> target mean; other hours idle).

        With ``base`` the hours before ``start`` are taken from it and the supply resumes from
        its state at ``start`` (a supply without a fleet view, whose hours do not couple,
        keeps no states: its day is simulated from the first hour). ``None`` as soon as an
        hour in ``required`` ends unfixed, or (``at_least = (hours, level)``) an hour in
        ``hours`` ends below ``level``: the caller would reject the day, so the hours after it
        are not planned.
        """
        self.simulations += 1
        n_hours, n2 = len(self.profile.load_multiplier), 2 * len(self.p_max)
        if base is not None and start in base.states:
            plan = DayPlan(
                base.x.copy(),
                base.means.copy(),
                dict(targets),
                list(base.views),
                {h: s for h, s in base.states.items() if h <= start},
            )
            supply = copy.deepcopy(base.states[start])
        else:
            start = self.first_hour
            plan = DayPlan(
                np.zeros((n_hours, n2)), np.zeros(n_hours), dict(targets), [None] * n_hours
            )
            supply = self.make_supply()
        # Snapshots serve replays from an hour (``base``), which only a fleet's coupled hours
        # need: a supply without a fleet view is not copied every hour.
        coupled = supply.view() is not None
        need = set(required)
        active, n = self._active, len(self.p_max)
        hour = start
        try:
            for hour in range(start, n_hours):
                lam, participation = self._hour_inputs[hour]
                if coupled and hour in active:
                    plan.states[hour] = copy.deepcopy(supply)
                supply.start_hour(hour, participation, 1.0)
                view = plan.views[hour] = supply.view()
                x = np.zeros(n2)
                if hour in active and hour in targets:
                    floor = max(targets[hour], self.target)
                    if self.charge_hours and view is not None and self._in_band(hour, floor):
                        x = self.charge(hour, supply, floor)
                    else:
                        asking = self._asking_after(hour) if self.scarcity else 0
                        limits = hour_limits(supply, self.p_max, self.q_max, asking)
                        x = self.solve(hour, limits, targets[hour])
                dispatch = supply.limit(x[:n], x[n:])
                x = np.concatenate([dispatch.p_kw, dispatch.q_kvar])
                plan.x[hour] = x
                self.engine.set_load_multiplier(lam)
                plan.means[hour] = mean(solve_at(self.engine, x))
                if hour in need and plan.means[hour] < self.threshold + FIXED_SLACK:
                    return None
                if at_least is not None and hour in at_least[0] and plan.means[hour] < at_least[1]:
                    return None
                supply.commit(dispatch, 1.0)
        except SolveError as exc:  # name the hour being planned (the oracle plans before hour 0)
            raise SolveError(f"planning hour {hour}: {exc}") from None
        plan.cost_kwh = float(supply.summary().get("energy_discharged_kwh", 0.0))
        return plan

    def may_charge(self) -> bool:
        """Whether any active hour is in the band without the hubs, so that ``charge`` can
        change the plan (else a charging planner replays this one's day)."""
        return any(self._in_band(h, self.target) for h in self.active)

    def _in_band(self, hour: int, floor: float) -> bool:
        """Whether the hour's idle mean is above ``floor`` (with room to charge)."""
        return mean(self.idle_voltages(hour)) >= floor + 2 * FIXED_SLACK

    def charge(self, hour: int, supply: HubSupply, floor: float) -> np.ndarray:
        """The hardest charge (kW < 0; no vars) that keeps the hour's mean above ``floor``.

        The full charge the supply allows first; else a share of it, from the line between
        the idle and the full-charge mean, shrunk until OpenDSS confirms it (halved where the
        power flow has no solution, rather than failing the day).
        """
        n = len(self.p_max)
        full = supply.limit(-self.p_max, np.zeros(n)).p_kw
        if not full.any():
            return np.zeros(2 * n)
        self.engine.set_load_multiplier(float(self.profile.load_multiplier[hour]))
        m0 = mean(self.idle_voltages(hour))
        want = floor + FIXED_SLACK
        share = 1.0
        for _ in range(CHARGE_STEPS):
            x = np.concatenate([share * full, np.zeros(n)])
            try:
                m = mean(solve_at(self.engine, x))
            except SolveError:
                # Past what the feeder can carry (IEEE 8500: twenty hubs charging in full at
                # λ 0.27 has no power-flow solution): the engine is back at idle hubs and the
                # same λ; try half.
                share *= 0.5
                continue
            if m >= want:
                return x
            # Linear in the charge between idle (m0 at 0) and here (m at share).
            share *= 0.98 * (m0 - want) / max(m0 - m, 1e-12)
        return np.zeros(2 * n)

    # -- planning ------------------------------------------------------------------------
    def plan(self, rival: DayPlan | None = None) -> DayPlan:
        """The day's plan (see the module docstring).

        ``rival``: a plan of the same day the caller keeps unless this one scores better
        (``table``). The water level then tries first the level this plan needs to reach
        the rival's minimum, and stops where it cannot (the caller's choice is the same;
        the losing plan's own level is left short).
        """
        coupled = self.make_supply().view() is not None
        # Coupled hours are solved to convergence at scarcity prices, or by the SLP's capped
        # rule (``solve_hour(converge=False)`` says why).
        self._converge = self.scarcity or not coupled
        self._rival = rival
        plan = self._plan_coupled() if coupled else self._plan_independent()
        plan.simulations = self.simulations
        return plan

    def _rival_level(self, plan: DayPlan) -> float:
        """The water level below which ``plan`` cannot reach the rival's minimum with no
        fewer violation hours (its minimum is its level plus the margin it aims above, to
        the SLP's tolerance); ``-inf`` without a rival, or where it may win on hours."""
        rival = self._rival
        if rival is None or self.objective != "table":
            return -np.inf
        if np.sum(rival.means < self.threshold) > np.sum(plan.means < self.threshold):
            return -np.inf
        return float(rival.means.min()) - 4 * LEVEL_MARGIN

    def _inactive_floor(self) -> float:
        """The lowest hourly mean the hubs cannot touch (hours outside the V2G window)."""
        idle = [self.idle_voltages(h).mean() for h in self.profile.hours if h not in self.active]
        return float(min(idle, default=np.inf))

    def _plan_independent(self) -> DayPlan:
        """No energy coupling: each hour's best, then the least energy that keeps it."""
        if self.objective == "hours":
            plan = self.simulate(dict.fromkeys(self.active, self.target))
            assert plan is not None
            return plan
        best = self.simulate(dict.fromkeys(self.active, MAXIMISE))
        assert best is not None
        level = min(min(best.means[h] for h in self.active), self._inactive_floor())
        targets = {}
        for h in self.active:
            want = level + LEVEL_MARGIN
            if best.means[h] >= self.threshold + FIXED_SLACK:
                want = max(want, self.target)
            targets[h] = MAXIMISE if want >= best.means[h] - 1e-5 else want
            if targets[h] != MAXIMISE:
                # From idle, not from the hour's maximum: the least energy is found as fast
                # (both crawl along the target), and an hour that is only fixed is then the
                # very problem ``objective=hours`` and ``mpc`` solve (one memo entry).
                self._warm.pop(h, None)
        plan = self.simulate(targets)
        assert plan is not None
        return plan

    def _plan_coupled(self) -> DayPlan:
        """Energy over the day: greedy fixed hours, then a water level (module docstring)."""
        idle_mean = {h: mean(self.idle_voltages(h)) for h in self.active}
        easy = [h for h in self.active if self._easy(h, idle_mean[h])]
        hard = sorted((h for h in self.active if h not in easy), key=lambda h: (-idle_mean[h], h))
        fixed: list[int] = []
        plan = self.simulate(dict.fromkeys(easy, self.target))
        assert plan is not None
        for hour in hard:
            if self._first_hour_settled(hard, fixed, tried=hour):
                break
            trial = sorted([*fixed, hour])
            targets = dict.fromkeys([*easy, *trial], self.target)
            got = self.simulate(targets, base=plan, start=hour, required=trial)
            if got is not None and self._worth(got, plan):
                fixed, plan = trial, got
        if self.hour_kwh is not None:  # a lift that fixes no hour is not worth its energy
            return plan
        if self.objective == "hours":
            rest = [h for h in hard if h not in fixed]
            if self.first_hour_only and self.first_hour not in rest:
                return plan  # the water level re-plans from min(rest) on: after the first hour
            if self.protect_fixed and any(h > min(rest, default=0) for h in fixed):
                return plan
            return self._water_level(plan, easy + fixed, rest, self.threshold) if rest else plan
        return self._water_level(plan, easy + fixed, [], self._inactive_floor())

    def _first_hour_settled(self, hard: list[int], fixed: list[int], *, tried: int) -> bool:
        """Whether the first hour's setpoints are final before ``tried`` is tried
        (``first_hour_only``): no later greedy step can change them.

        A trial replays the day from its own hour, so after the first hour's trial (or with
        no trial of it) its setpoints stay as they are; what is left to decide is only
        whether the water level will lift it, which it does not when the first hour is
        fixed or easy, nor with ``hour_kwh``, nor (``protect_fixed``) once any later hour
        is fixed.
        """
        if not self.first_hour_only or (self.objective != "hours" and self.hour_kwh is None):
            return False
        first = self.first_hour
        if first not in hard or first in fixed:
            return True
        if hard.index(tried) <= hard.index(first):
            return False  # the first hour's trial is still to come
        return self.hour_kwh is not None or (self.protect_fixed and bool(fixed))

    def _worth(self, got: DayPlan, plan: DayPlan) -> bool:
        """Whether one more fixed hour is worth its extra energy (``hour_kwh``)."""
        return self.hour_kwh is None or got.cost_kwh - plan.cost_kwh <= self.hour_kwh

    def _water_level(
        self, plan: DayPlan, fixed: list[int], rest: list[int], ceiling: float
    ) -> DayPlan:
        """Raise a floor under the hours (``rest``, or every active hour when empty) by
        bisection, as long as every fixed hour stays fixed."""
        lifted = rest or self.active
        lo, hi = min(plan.means[h] for h in lifted), min(ceiling, self.v_max)
        start = min(lifted)
        required = [h for h in fixed if h >= start]

        def reached(level: float) -> DayPlan | None:
            """The day with its floor at ``level``, if every lifted hour reaches it."""
            floor = level + LEVEL_MARGIN
            targets = {h: (max(self.target, floor) if rest == [] else self.target) for h in fixed}
            targets.update({h: max(targets.get(h, floor), floor) for h in lifted})
            got = self.simulate(
                targets, base=plan, start=start, required=required, at_least=(lifted, level)
            )
            return got if got is not None and min(got.means[h] for h in lifted) >= level else None

        best = plan
        need = self._rival_level(plan) if rest == [] else -np.inf
        if lo < need < hi:  # below it the plan loses: try it first
            got = reached(need)
            if got is None:
                return best
            best, lo = got, need
        for _ in range(self.level_steps):
            level = 0.5 * (lo + hi)
            got = reached(level)
            if got is not None:
                best, lo = got, level
            else:
                hi = level
        return best
