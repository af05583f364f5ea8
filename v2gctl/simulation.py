"""The simulated day: profile -> solve -> controller -> supply -> solve -> record.

Data flows one way through each hour::

    set λ, hubs idle -> solve -> observation -> controller.act -> requests (kW, kvar)
      -> supply.limit -> feasible setpoints -> solve -> record the hour -> supply.commit

A closed-loop controller (a local droop) is re-evaluated on the voltages its last request
produced until its requests settle (damped fixed point with a tolerance).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator, Mapping
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
import pandas as pd

from v2gctl.actions import checked_action
from v2gctl.controllers.base import Controller, ControllerContext, Observation
from v2gctl.controllers.registry import describe_controller
from v2gctl.engine import FeederEngine, HubModel
from v2gctl.errors import ConfigError, PluginError, SolveError, V2GError
from v2gctl.hubs import DEFAULT_P_MAX_KW, DEFAULT_Q_MAX_KVAR, Hub, connect_hubs
from v2gctl.metrics import day_metrics, metric_node_indices
from v2gctl.multiday import MAX_DAYS
from v2gctl.profiles import DayProfile, load_profile
from v2gctl.resources import resolve_feeder
from v2gctl.siting import Siting, auto_hub_count, site_hubs
from v2gctl.supply import HubSupply, make_supply
from v2gctl.uncertainty import actual_day, check_noise

#: Closed-loop iteration limit per hour (a safety net; convergence is by tolerance).
MAX_INNER_ITERATIONS = 500
#: Floor of the closed-loop step size, which halves whenever the residual stops shrinking.
MIN_DAMPING = 1 / 64
#: numpy combines an array with a 0-d float64 array faster than with a Python float (same
#: result): the open-loop step uses it every control step.
_ZERO = np.array(0.0)
#: ``x.sum()`` without its Python layer (``np.add.reduce(x, None)`` is that sum).
_add = np.add.reduce
#: ``np.max(x)`` without its Python layer (``np.maximum.reduce(x, None)``; nan propagates).
_max = np.maximum.reduce


@dataclass(frozen=True)
class Scenario:
    """Everything that defines a simulated day except the controller."""

    feeder: str = "ieee34"
    profile: str = "mild"
    hubs: tuple[str, ...] = ("890",)
    p_max_kw: float = DEFAULT_P_MAX_KW
    q_max_kvar: float = DEFAULT_Q_MAX_KVAR
    hub_vminpu: float = HubModel.vminpu
    regulators: bool = False
    ev_constraints: bool = True
    fleet: str = "default"
    seed: int = 0
    load_scale: float = 1.0
    #: Nodes the summary's figures are taken over: ``all`` (the paper's) or ``primary``.
    metric_nodes: str = "all"
    #: How the hubs were chosen: ``""`` (listed by the user) or ``auto:N`` (see siting).
    hub_siting: str = ""
    #: Forecast error of the hourly λ and of the fleet's participation (relative standard
    #: deviations; :mod:`v2gctl.uncertainty`): the day run is drawn around the profile.
    load_noise: float = 0.0
    participation_noise: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["hubs"] = list(self.hubs)
        # Fields added after v0.1 appear only when set, so that a sweep's task ids (hashes of
        # this dict) and its resumed folders stay what they were.
        for key, default in _LATER_FIELDS.items():
            if d[key] == default:
                del d[key]
        return d


#: Scenario fields added after v0.1, with the value at which :meth:`Scenario.as_dict` omits them.
_LATER_FIELDS = {
    "metric_nodes": "all",
    "hub_siting": "",
    "load_noise": 0.0,
    "participation_noise": 0.0,
}


@dataclass
class DayResult:
    """One simulated day: tidy hourly rows, the node voltage matrix and the summary.

    The tables are built from plain arrays on first access, so that runs which only need the
    summary (sweeps, training evaluation) do not pay for pandas.
    """

    scenario: Scenario
    controller: str
    #: Column name -> one value per (hour, hub) row, hour-major.
    columns: dict[str, np.ndarray]
    #: Hours x nodes, per-unit voltage magnitudes after the control action.
    voltage_matrix: np.ndarray
    node_names: tuple[str, ...]
    summary: dict[str, Any]
    meta: dict[str, Any] = field(default_factory=dict)

    @functools.cached_property
    def hourly(self) -> pd.DataFrame:
        """One row per hour and hub."""
        return pd.DataFrame(self.columns)

    @functools.cached_property
    def voltages(self) -> pd.DataFrame:
        """Hours x nodes (node names as columns), per-unit voltage magnitudes."""
        frame = pd.DataFrame(self.voltage_matrix, columns=list(self.node_names))
        frame.index.name = "hour"
        return frame


class DaySimulator:
    """Builds the feeder, hubs and profile once and simulates days with any controller."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        #: How ``auto:N`` hubs were chosen (``None`` for hubs the scenario lists).
        self.siting: Siting | None = None
        self.feeder_path = resolve_feeder(scenario.feeder)
        #: The nominal day (the forecast controllers see; the actual day: :meth:`actual_day`).
        self.profile: DayProfile = day_profile(scenario)
        if auto_hub_count(scenario.hubs) is not None:
            scenario, self.siting = site_scenario_hubs(scenario, self.profile)
            self.scenario = scenario
        check_noise("load noise", scenario.load_noise)
        check_noise("participation noise", scenario.participation_noise)
        self.engine = FeederEngine(self.feeder_path, regulators=scenario.regulators)
        self._metric_nodes = metric_node_indices(
            scenario.metric_nodes, self.engine.node_base_kv_ll()
        )
        self.hubs: tuple[Hub, ...] = connect_hubs(
            self.engine,
            scenario.hubs,
            p_max_kw=scenario.p_max_kw,
            q_max_kvar=scenario.q_max_kvar,
            vminpu=scenario.hub_vminpu,
        )
        buses = [h.bus for h in self.hubs]
        self.hub_nodes = tuple(self.engine.node_indices(b) for b in buses)
        # Row h averages hub h's phases: hub voltages in one matrix product.
        self._hub_mean = np.zeros((len(buses), len(self.engine.node_names)))
        for h, idx in enumerate(self.hub_nodes):
            self._hub_mean[h, idx] = 1.0 / len(idx)
        self.p_max = np.array([h.p_max_kw for h in self.hubs])
        self.q_max = np.array([h.q_max_kvar for h in self.hubs])
        self._pq_max = np.column_stack([self.p_max, self.q_max])
        fleet = scenario.fleet if scenario.ev_constraints else None
        self.supply: HubSupply = make_supply(self.hubs, fleet, seed=scenario.seed)
        #: The name the running controller was asked for (for error messages).
        self._controller_name = ""

    def context(self, extras: Mapping[str, object] | None = None) -> ControllerContext:
        """The :class:`ControllerContext` for this scenario."""
        return ControllerContext(
            hubs=self.hubs,
            node_names=self.engine.node_names,
            hub_node_indices=self.hub_nodes,
            feeder=str(self.feeder_path),
            profile=self.profile,
            ev_constraints=self.scenario.ev_constraints,
            seed=self.scenario.seed,
            hub_vminpu=self.scenario.hub_vminpu,
            regulators=self.scenario.regulators,
            fleet=str(self.scenario.fleet),
            # The true day for a seed: for the clairvoyant oracle only (a bound, not a
            # controller anyone can deploy); every other controller plans on ``profile``.
            extras={"actual_day": self.actual_day, **(extras or {})},
        )

    def actual_day(self, seed: int | None = None) -> DayProfile:
        """The day that happens with ``seed`` (the scenario's): the profile with the
        scenario's forecast error drawn in (itself without noise)."""
        s = self.scenario
        seed = s.seed if seed is None else seed
        key = (seed, s.load_noise, s.participation_noise)
        if getattr(self, "_actual_key", None) != key:
            self._actual = actual_day(self.profile, seed, s.load_noise, s.participation_noise)
            self._actual_key = key
        return self._actual

    def make_controller(self, name: str, options: Mapping[str, str] | None = None) -> Controller:
        """Load a controller by registry name (or ``module:Class``) and build it."""
        from v2gctl.controllers.registry import build

        return build(name, self.context(), options or {})

    def hub_voltages(self, v: np.ndarray) -> np.ndarray:
        return self._hub_mean @ v

    def run(
        self,
        controller: Controller,
        *,
        name: str = "",
        progress: Callable[[int], None] | None = None,
        next_day: bool = False,
    ) -> DayResult:
        """Simulate the 24-hour day with ``controller`` (reset with the scenario's seed).

        ``next_day``: the supply is not reset but goes on from the last day's state (the
        fleet's wear, after its overnight charge; see :meth:`run_days`).
        """
        seed = self.scenario.seed
        self._controller_name = name
        controller.reset(seed)
        engine, supply, n_hubs = self.engine, self.supply, len(self.hubs)
        profile = self.actual_day()
        if next_day:
            supply.next_day()
        else:
            supply.reset(seed)
        # Every day starts from the flat state, so it does not depend on earlier runs.
        engine.flat_start()
        zeros = np.zeros(n_hubs)
        n_hours = len(profile.load_multiplier)
        volts = np.zeros((n_hours, len(engine.node_names)))
        # One write per hour and array: (a_P, a_Q), (P_set, Q_set), (P_grid, Q_grid), V_hub.
        actions = np.zeros((n_hours, n_hubs, 2))
        setpoints = np.zeros((n_hours, 2, n_hubs))
        grid = np.zeros((n_hours, n_hubs, 2))
        hub_v = np.zeros((n_hours, n_hubs))
        iterations = np.zeros(n_hours, dtype=int)
        settled = np.ones(n_hours, dtype=bool)
        idle = supply.limit(zeros, zeros)
        hours = zip(
            np.asarray(profile.load_multiplier, dtype=float).tolist(),
            np.asarray(profile.participation, dtype=float).tolist(),
            np.asarray(profile.v2g_active).tolist(),
            strict=True,
        )
        for hour, (lam, participation, active) in enumerate(hours):
            engine.set_load_multiplier(lam)
            supply.start_hour(hour, participation, 1.0)
            dispatch = idle
            try:
                if not engine.hubs_idle:  # else setting zeros would change nothing
                    engine.set_hub_setpoints(zeros, zeros)
                v = engine.solve()
                if active:
                    v, actions[hour], dispatch, iterations[hour], settled[hour] = (
                        self._control_hour(controller, hour, lam, v)
                    )
            except SolveError as exc:
                raise SolveError(f"hour {hour}: {exc}") from None
            volts[hour] = v
            if active:  # else the hubs idle: their rows keep the zeros they start with
                setpoints[hour, 0], setpoints[hour, 1] = dispatch.p_kw, dispatch.q_kvar
                if not engine.hubs_idle:  # else it delivers zeros: the row keeps its zeros
                    grid[hour] = engine.hub_output()
            np.matmul(self._hub_mean, v, out=hub_v[hour])
            supply.commit(dispatch, 1.0)
            if progress:
                progress(hour)
        per_hub = {
            "a_p": actions[:, :, 0],
            "a_q": actions[:, :, 1],
            "p_set_kw": setpoints[:, 0],
            "q_set_kvar": setpoints[:, 1],
            "p_grid_kw": grid[:, :, 0],
            "q_grid_kvar": grid[:, :, 1],
            "hub_voltage_pu": hub_v,
            "p_req_kw": actions[:, :, 0] * self.p_max,
            "q_req_kvar": actions[:, :, 1] * self.q_max,
        }
        per_hub.update(supply.hourly_columns())
        if profile is not self.profile:  # the hours as they happened, not as forecast
            per_hub["load_multiplier"] = np.repeat(profile.load_multiplier[:, None], n_hubs, 1)
            per_hub["participation"] = np.repeat(profile.participation[:, None], n_hubs, 1)
        return self._result(controller, name, per_hub, iterations, settled, volts)

    def run_days(self, controller: Controller, days: int, *, name: str = "") -> list[DayResult]:
        """``days`` consecutive days on one fleet, as a list (see :meth:`iter_days`)."""
        return list(self.iter_days(controller, days, name=name))

    def iter_days(
        self, controller: Controller, days: int, *, name: str = ""
    ) -> Iterator[DayResult]:
        """``days`` consecutive days: the fleet's SOH and wear carry over from day to day.

        Every morning starts with each EV back at (at least) its first morning's SOC:
        overnight charging behind the meter, whose energy and cycle wear the day's summary
        counts (``overnight_charge_kwh``). Day 1 is :meth:`run`'s day. Each day's
        ``meta["day"]`` is its number. A generator, so that a long run need not keep every
        day's tables.
        """
        if isinstance(days, bool) or not isinstance(days, int) or not 1 <= days <= MAX_DAYS:
            raise ConfigError(f"days {days!r} must be an integer in [1, {MAX_DAYS}]")
        for day in range(1, days + 1):
            result = self.run(controller, name=name, next_day=day > 1)
            result.meta["day"] = day
            yield result

    def _control_hour(
        self, controller: Controller, hour: int, lam: float, v_idle: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, Any, int, bool]:
        """One control step; for closed-loop controllers, iterate to the fixed point."""
        if not getattr(controller, "closed_loop", False):
            # Open loop: one undamped step from idle, 0 + 1 * (wanted - 0) == wanted, except
            # that the sum turned -0.0 into 0.0, as ``+ 0.0`` does.
            action = self._request(controller, hour, lam, v_idle, 0) + _ZERO
            dispatch, v = self._dispatch(action)
            return v, action, dispatch, 1, True
        v = v_idle
        action = np.zeros((len(self.hubs), 2))
        dispatch = None
        damping = float(getattr(controller, "damping", 0.5))
        tolerance = float(getattr(controller, "tolerance", 1e-4))
        last_residual = np.inf
        for iteration in range(MAX_INNER_ITERATIONS):
            step = self._request(controller, hour, lam, v, iteration) - action
            residual = float(_max(np.abs(step), None))
            if iteration > 0 and residual < tolerance:
                return v, action, dispatch, iteration, True
            if residual >= last_residual:
                # Oscillating (hubs coupled through the feeder): a smaller step is stable.
                damping = max(damping / 2, MIN_DAMPING)
            last_residual = residual
            action = action + damping * step
            dispatch, v = self._dispatch(action)
        return v, action, dispatch, MAX_INNER_ITERATIONS, False

    def _request(
        self, controller: Controller, hour: int, lam: float, v: np.ndarray, iteration: int
    ) -> np.ndarray:
        """The controller's clipped action on the voltages ``v``."""
        obs = Observation(
            hour=hour,
            load_multiplier=lam,
            node_voltages_pu=v,
            hub_voltages_pu=self.hub_voltages(v),
            fleet=self.supply.view(),
            iteration=iteration,
        )
        try:
            action = controller.act(obs)
        except V2GError:
            raise
        except Exception as exc:  # a plugin's bug: one line naming it and the hour
            hint = " (the arrays it is given are read-only: copy one to change it)"
            raise PluginError(
                f"{describe_controller(controller, self._controller_name)} failed in hour "
                f"{hour}: {type(exc).__name__}: {exc}{hint if 'read-only' in str(exc) else ''}"
            ) from None
        try:
            return checked_action(action, len(self.hubs))
        except PluginError as exc:
            who = describe_controller(controller, self._controller_name)
            raise PluginError(f"{who} broke its contract in hour {hour}: {exc}") from None

    def _dispatch(self, action: np.ndarray) -> tuple[Any, np.ndarray]:
        """Limit the request ``action`` by the supply, apply it and solve."""
        request = action * self._pq_max  # columns P_req = a_P * p_max, Q_req = a_Q * q_max
        dispatch = self.supply.limit(request[:, 0], request[:, 1])
        self.engine.set_hub_setpoints(dispatch.p_kw, dispatch.q_kvar)
        return dispatch, self.engine.solve()

    @functools.cached_property
    def _scenario_columns(self) -> dict[str, np.ndarray]:
        """The hourly columns that are the same every day (read-only: days share them)."""
        profile, n_hubs = self.profile, len(self.hubs)
        n_hours = len(profile.load_multiplier)
        per_hour = {
            "hour": np.arange(n_hours),
            "load_multiplier": profile.load_multiplier,
            "participation": profile.participation,
            "v2g_active": profile.v2g_active,
        }
        columns = {k: np.repeat(v, n_hubs) for k, v in per_hour.items()}
        columns["hub"] = np.tile(np.arange(n_hubs), n_hours)
        columns["bus"] = np.tile(np.array([h.bus for h in self.hubs], dtype=object), n_hours)
        for values in columns.values():
            values.flags.writeable = False
        return columns

    def _result(
        self,
        controller: Controller,
        name: str,
        per_hub: dict[str, np.ndarray],
        iterations: np.ndarray,
        settled: np.ndarray,
        volts: np.ndarray,
    ) -> DayResult:
        node_names = self.engine.node_names
        n_hubs = len(self.hubs)
        columns: dict[str, Any] = dict(self._scenario_columns)
        for key in ("load_multiplier", "participation"):
            if key in per_hub:
                columns[key] = per_hub.pop(key).reshape(-1)
        for key in _COLUMN_ORDER:
            if key in per_hub:
                columns[key] = per_hub[key].reshape(-1)
        for key, values in per_hub.items():
            columns.setdefault(key, values.reshape(-1))
        columns["inner_iterations"] = _per_row(iterations, n_hubs)
        columns["inner_converged"] = _per_row(settled, n_hubs)
        metric_v, metric_names = volts, node_names
        if self.scenario.metric_nodes != "all":
            chosen = self._metric_nodes
            metric_v, metric_names = volts[:, chosen], tuple(node_names[i] for i in chosen)
        hourly, summary = day_metrics(metric_v, metric_names)
        for key, values in hourly.items():
            columns[key] = _per_row(values, n_hubs)
        summary["metric_nodes"] = self.scenario.metric_nodes
        summary.update(self.supply.summary())
        grid_p = per_hub["p_grid_kw"]
        # np.maximum(x, 0.0) is np.clip(x, 0, None) (-0.0 -> 0.0 included), but cheaper.
        summary["grid_energy_injected_kwh"] = round(float(_add(np.maximum(grid_p, 0.0), None)), 6)
        summary["grid_energy_absorbed_kwh"] = round(float(_add(np.maximum(-grid_p, 0.0), None)), 6)
        summary["unsettled_hours"] = len(settled) - int(np.count_nonzero(settled))
        summary["load_noise"] = self.scenario.load_noise
        summary["participation_noise"] = self.scenario.participation_noise
        label = name or type(controller).__name__
        return DayResult(self.scenario, label, columns, volts, node_names, summary)


#: Per-hour, per-hub arrays the day loop fills, in the order of the hourly.csv columns.
_COLUMN_ORDER = (
    "a_p",
    "a_q",
    "p_req_kw",
    "q_req_kvar",
    "p_set_kw",
    "q_set_kvar",
    "p_grid_kw",
    "q_grid_kvar",
    "hub_voltage_pu",
)


def day_profile(scenario: Scenario) -> DayProfile:
    """The scenario's profile, its load multipliers times its (checked) load scale."""
    profile = load_profile(scenario.profile)
    if scenario.load_scale == 1.0:
        return profile
    if not 0 < scenario.load_scale <= 10:
        raise ConfigError(f"load scale {scenario.load_scale} must be in (0, 10]")
    return profile.scaled(scenario.load_scale)


def site_scenario_hubs(
    scenario: Scenario, profile: DayProfile | None = None
) -> tuple[Scenario, Siting | None]:
    """``scenario`` with its ``auto:N`` hubs sited (see :mod:`v2gctl.siting`), and the siting.

    A scenario that lists its hubs comes back as it is, with ``None``. ``profile`` is the
    scenario's (scaled) day, read from the scenario when not given.
    """
    count = auto_hub_count(scenario.hubs)
    if count is None:
        return scenario, None
    if profile is None:
        profile = day_profile(scenario)
    siting = site_hubs(
        resolve_feeder(scenario.feeder),
        count,
        load_multipliers=profile.load_multiplier,
        v2g_active=profile.v2g_active,
        p_max_kw=scenario.p_max_kw,
        q_max_kvar=scenario.q_max_kvar,
        vminpu=scenario.hub_vminpu,
        metric_nodes=scenario.metric_nodes,
    )
    # The day's records name the buses chosen, and how (auto:N).
    return replace(scenario, hubs=siting.buses, hub_siting=f"auto:{count}"), siting


def _per_row(values: np.ndarray, n_hubs: int) -> np.ndarray:
    """A fresh per-hour array as one entry per (hour, hub) row (itself for one hub)."""
    return values if n_hubs == 1 else np.repeat(values, n_hubs)


def simulate(
    scenario: Scenario, controller: str = "none", options: Mapping[str, str] | None = None
) -> DayResult:
    """Convenience: one day of ``controller`` on ``scenario``."""
    sim = DaySimulator(scenario)
    return sim.run(sim.make_controller(controller, options), name=controller)
