"""What a deployable planner knows at an hour: the forecast and the fleet as observed.

A receding-horizon controller may not read the fleet's seed or the true future. What it has:

* the forecast (the scenario's nominal profile) for the hours ahead, and the present hour's
  λ and plugged-in count as measured (:func:`forecast_day`);
* the fleet file (the EV model, public) and each hub's observed :class:`FleetView`, from
  which :func:`observed_supply` builds a stand-in fleet of two groups per hub, at the file's
  mean initial SOH: the plugged-in EVs all at the SOC that gives the observed discharge
  capability (when that says more than the mean SOC: an EV at the power limit shows only a
  floor), the absent ones at the SOC that keeps the observed mean (as far as an EV can be
  empty). Whom the seed sends
  driving is unknown, so within a group the EVs are alike and only counts matter. Its energy
  and power then follow the same pack, allocation and driving model the simulator uses
  (:class:`~v2gctl.fleet.FleetSupply`), so the planner of :mod:`~v2gctl.optimal.plan` runs
  on it unchanged.
"""

from __future__ import annotations

import numpy as np

from v2gctl.controllers.base import ControllerContext, FleetView
from v2gctl.engine import FeederEngine
from v2gctl.fleet import FleetConfig, FleetSupply
from v2gctl.fleet.ageing import AgeingState
from v2gctl.hubs import Hub
from v2gctl.profiles import DayProfile


def planning_engine(context: ControllerContext) -> FeederEngine:
    """A private feeder engine with the scenario's hubs (the same hub model)."""
    from v2gctl.engine import HubModel

    engine = FeederEngine(context.feeder, regulators=context.regulators)
    engine.add_hubs(context.hub_buses, HubModel(vminpu=context.hub_vminpu))
    return engine


def forecast_day(
    forecast: DayProfile, hour: int, load_multiplier: float, participation: float | None
) -> DayProfile:
    """The forecast with ``hour``'s λ (and participation, when known) as observed."""
    lam = np.array(forecast.load_multiplier, dtype=float)
    part = np.array(forecast.participation, dtype=float)
    lam[hour] = load_multiplier
    if participation is not None:
        part[hour] = participation
    return DayProfile(forecast.name, lam, part, forecast.v2g_active, forecast.source)


def observed_participation(view: FleetView, evs_per_hub: int) -> float:
    """The participation rate that plugs in the observed number of EVs (hub mean)."""
    return float(np.mean(view.plugged_in)) / evs_per_hub


def observed_supply(cfg: FleetConfig, hubs: tuple[Hub, ...], view: FleetView) -> FleetSupply:
    """A stand-in fleet at the start of the observed hour (module docstring)."""
    supply = FleetSupply(cfg, hubs, seed=0)  # any draw: the state is replaced below
    shape = supply.shape
    soh = 0.5 * (cfg.soh_initial_min + cfg.soh_initial_max)
    lost = np.full(shape, 1.0 - soh)
    soc = _group_soc(supply, view, soh)
    wear = AgeingState.from_losses(cfg.calendar_share * lost, (1.0 - cfg.calendar_share) * lost)
    # The plugged-in group holds the lowest ranks: it stays longest as participation falls.
    ranks = np.tile(np.arange(shape[1]), (shape[0], 1))
    # Same as reset() after a draw: the stand-in's state, then a fresh day from it.
    supply._drawn = (None, soc, ranks, wear)
    supply.soc, supply.ranks, supply.wear = soc, ranks, wear
    supply.soh = wear.soh()
    supply._morning_soc = soc
    supply.next_day(recharge=False)
    return supply


#: Bisection steps of the plugged-in group's SOC (2**-30: far below any SOC that matters).
SOC_STEPS = 30


def _group_soc(supply: FleetSupply, view: FleetView, soh: float) -> np.ndarray:
    """Per EV (hubs x EVs): the plugged-in group's SOC, then the absent group's."""
    n_hubs, n = supply.shape
    mean = np.asarray(view.mean_soc, dtype=float)
    plugged = np.asarray(view.plugged_in, dtype=int)
    seen = np.asarray(view.p_discharge_avail_kw, dtype=float)
    pack, soh_arr = supply.pack, np.full(n_hubs, soh)
    k = pack.k(soh_arr)

    def capability(s: np.ndarray) -> np.ndarray:  # the plugged-in group's total, kW
        return plugged * pack.capability(s, soh_arr, k, k * pack.integral(s), 1.0)[0]

    lo, hi = np.zeros(n_hubs), np.ones(n_hubs)
    for _ in range(SOC_STEPS):  # the lowest SOC that shows the observed capability
        mid = 0.5 * (lo + hi)
        below = capability(mid) < seen
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    s_plugged = np.where(plugged > 0, np.maximum(hi, mean), mean)
    absent = n - plugged
    rest = np.divide(n * mean - plugged * s_plugged, absent, out=mean.copy(), where=absent > 0)
    s_absent = np.clip(rest, 0.0, 1.0)
    ev = np.arange(n)[None, :]
    return np.where(ev < plugged[:, None], s_plugged[:, None], s_absent[:, None])
