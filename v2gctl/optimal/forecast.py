"""What a deployable planner knows at an hour: the forecast and the fleet as observed.

A receding-horizon controller may not read the fleet's seed or the true future. What it has:

* the forecast (the scenario's nominal profile) for the hours ahead, and the present hour's
  λ and plugged-in count as measured (:func:`forecast_day`);
* the fleet file (the EV model, public), each hub's observed :class:`FleetView` and what it
  did itself, from which :func:`observed_supply` builds a stand-in fleet: a state observer
  on the public model. Before anything is known the EVs' SOCs are the file's initial range
  spread evenly over the stay ranks (:func:`prior_soc`); after that the stand-in is the last
  hour's, moved on by the setpoints the controller applied (:func:`advanced`). Either way two
  per-hub shifts then make it show what is observed: the plugged-in EVs' SOC moves until their
  discharge capability is the observed one, the absent ones' until the hub's mean SOC is.
  Whom the seed sends driving is unknown, so the stand-in keeps a spread of SOCs (the fleet's
  energy is not its mean SOC's: an EV cannot go below ``soc_min``, and a full one shows only
  its power limit) rather than one SOC per group. Its energy and power then follow the same
  pack, allocation and driving model the simulator uses (:class:`~v2gctl.fleet.FleetSupply`),
  so the planner of :mod:`~v2gctl.optimal.plan` runs on it unchanged.
"""

from __future__ import annotations

import copy
from collections.abc import Callable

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


def observed_supply(
    cfg: FleetConfig, hubs: tuple[Hub, ...], view: FleetView, state: FleetSupply | None = None
) -> FleetSupply:
    """A stand-in fleet at the start of the observed hour (module docstring).

    ``state``: the stand-in of the hour before, moved on to this hour (:func:`advanced`);
    ``None``: start from the fleet file's prior.
    """
    supply = FleetSupply(cfg, hubs, seed=0)  # any draw: the state is replaced below
    if state is None:
        shape = supply.shape
        soh = 0.5 * (cfg.soh_initial_min + cfg.soh_initial_max)
        lost = np.full(shape, 1.0 - soh)
        soc = prior_soc(cfg, shape)
        wear = AgeingState.from_losses(cfg.calendar_share * lost, (1.0 - cfg.calendar_share) * lost)
        # The stand-in's ranks are its own: the prior spreads the SOCs over them.
        ranks = np.tile(np.arange(shape[1]), (shape[0], 1))
    else:
        soc, ranks = state.soc, state.ranks
        wear = AgeingState(state.wear.u_cal, state.wear.u_cyc)
    _place(supply, soc, ranks, wear)
    supply.start_hour(0, observed_participation(view, cfg.evs_per_hub), 1.0)
    _place(supply, _shown_soc(supply, view), ranks, wear)
    return supply


def advanced(stand_in: FleetSupply, hour: int, participation: float, x: np.ndarray) -> FleetSupply:
    """The stand-in after ``hour`` with setpoints ``x`` (kW, kvar; ``[P_1..P_n, Q_1..Q_n]``)
    applied: what the controller expects the fleet to be at the next hour."""
    supply = copy.deepcopy(stand_in)
    supply.start_hour(hour, participation, 1.0)
    n = len(supply.hubs)
    supply.commit(supply.limit(x[:n], x[n:]), 1.0)
    return supply


def prior_soc(cfg: FleetConfig, shape: tuple[int, int]) -> np.ndarray:
    """Per EV (hubs x EVs, by stay rank): the file's initial SOC range at evenly spaced
    quantiles, in van der Corput order over the ranks, so that every group of lowest ranks
    (the EVs that stay longest) spans the whole range as a random draw would."""
    n_hubs, n = shape
    order = np.argsort([_van_der_corput(r) for r in range(n)], kind="stable")
    quantile = np.empty(n)
    quantile[order] = (np.arange(n) + 0.5) / n
    soc = cfg.soc_initial_min + (cfg.soc_initial_max - cfg.soc_initial_min) * quantile
    return np.tile(soc, (n_hubs, 1))


def _van_der_corput(r: int) -> float:
    """``r``'s binary digits mirrored behind the point (0, .5, .25, .75, .125, ...)."""
    x, scale = 0.0, 0.5
    while r:
        x, r, scale = x + scale * (r & 1), r >> 1, scale / 2
    return x


def _place(supply: FleetSupply, soc: np.ndarray, ranks: np.ndarray, wear: AgeingState) -> None:
    """Give ``supply`` this state as a fresh day (as ``reset`` does after a draw)."""
    supply._drawn = (None, soc, ranks, wear)
    supply.soc, supply.ranks, supply.wear = soc, ranks, wear
    supply.soh = wear.soh()
    supply._morning_soc = soc
    supply.next_day(recharge=False)


#: Bisection steps of each shift (2**-30: far below any SOC that matters).
SOC_STEPS = 30
#: Relative difference below which a stand-in already shows the observed capability.
SHOWN_RTOL = 1e-9


def _shown_soc(supply: FleetSupply, view: FleetView) -> np.ndarray:
    """The stand-in's SOCs shifted per hub (plugged-in EVs, then absent ones) to show the
    observed discharge capability and mean SOC (module docstring)."""
    soc, plugged = supply.soc, supply.plugged
    pack, soh = supply.pack, supply.soh
    k = pack.k(soh)
    seen = np.asarray(view.p_discharge_avail_kw, dtype=float)

    def capability(shift: np.ndarray) -> np.ndarray:  # the plugged-in EVs' total, kW
        s = np.clip(soc + shift[:, None], 0.0, 1.0)
        cap = pack.capability(s, soh, k, k * pack.integral(s), 1.0)[0]
        return np.where(plugged, cap, 0.0).sum(axis=1)

    zero = np.zeros(len(seen))
    shown = capability(zero)
    up = shown < seen
    # Where the capability is already shown, the state stays (a full EV shows only a floor).
    keep = np.abs(shown - seen) <= SHOWN_RTOL * np.maximum(seen, 1.0)

    # The shift where the capability crosses the observed one, from the side of the state.
    def short_of_seen(shift: np.ndarray) -> np.ndarray:
        c = capability(shift)
        return np.where(up, c < seen, c <= seen)

    crossing = _bisect(np.where(up, 0.0, -1.0), np.where(up, 1.0, 0.0), short_of_seen)
    shift = np.where(keep, 0.0, crossing)
    soc = np.where(plugged, np.clip(soc + shift[:, None], 0.0, 1.0), soc)
    # The absent EVs: the observed mean, as far as an EV can be empty or full.
    n = soc.shape[1]
    want = n * np.asarray(view.mean_soc, dtype=float)
    absent = ~plugged

    def total(shift: np.ndarray) -> np.ndarray:
        return np.where(absent, np.clip(soc + shift[:, None], 0.0, 1.0), soc).sum(axis=1)

    shift = _bisect(np.full(len(want), -1.0), np.full(len(want), 1.0), lambda m: total(m) < want)
    return np.where(absent, np.clip(soc + shift[:, None], 0.0, 1.0), soc)


def _bisect(
    lo: np.ndarray, hi: np.ndarray, below: Callable[[np.ndarray], np.ndarray]
) -> np.ndarray:
    """Per hub, the upper end of ``[lo, hi]`` after :data:`SOC_STEPS` halvings towards where
    ``below(shift)`` turns false (``below`` true at ``lo``, false at ``hi``)."""
    for _ in range(SOC_STEPS):
        mid = 0.5 * (lo + hi)
        is_below = below(mid)
        lo, hi = np.where(is_below, mid, lo), np.where(is_below, hi, mid)
    return hi
