"""FleetSupply: the EV fleet behind each hub, as a :class:`v2gctl.supply.HubSupply`.

Per hour the simulation calls ``start_hour`` (plug in the EVs available, compute their power
capability for the hour), then ``limit`` as often as it likes (pure: the paper's rho scaling
against the cached capability), then ``commit`` once (split the hub's battery power over its
EVs, step SOC exactly, drive the absent EVs, age every battery). State lives in arrays of
shape ``(n_hubs, evs_per_hub)``.
"""

from __future__ import annotations

import numpy as np

from v2gctl.controllers.base import FleetView
from v2gctl.fleet import ageing, allocation, availability, battery
from v2gctl.fleet.config import FleetConfig
from v2gctl.hubs import Hub
from v2gctl.supply import Dispatch


class FleetSupply:
    """Hubs limited by their EVs: availability, SOC/SOH-dependent power, the paper's rho."""

    def __init__(self, cfg: FleetConfig, hubs: tuple[Hub, ...], seed: int = 0) -> None:
        self.cfg = cfg
        self.hubs = hubs
        self.p_max = np.array([h.p_max_kw for h in hubs], dtype=float)
        self.q_max = np.array([h.q_max_kvar for h in hubs], dtype=float)
        self.pack = battery.PackModel(cfg)
        self._drawn: tuple = (None,)
        # stored_kwh at soc_floor is k times this (computed elementwise, as over a full array).
        self._floor_integral = self.pack.integral(np.full(1, cfg.soc_floor))
        self.reset(seed)

    @property
    def shape(self) -> tuple[int, int]:
        return (len(self.hubs), self.cfg.evs_per_hub)

    def reset(self, seed: int) -> None:
        """Draw a new day's fleet: initial SOC and SOH, and the EVs' stay ranks."""
        # An integer seed always draws the same fleet: keep the last one's draw.
        if not isinstance(seed, int | np.integer) or self._drawn[0] != seed:
            cfg, shape = self.cfg, self.shape
            rng = np.random.default_rng(seed)
            soc = rng.uniform(cfg.soc_initial_min, cfg.soc_initial_max, shape)
            soh = rng.uniform(cfg.soh_initial_min, cfg.soh_initial_max, shape)
            ranks = availability.stay_ranks(rng, *shape)
            lost = 1.0 - soh
            loss = np.stack([cfg.calendar_share * lost, (1.0 - cfg.calendar_share) * lost])
            self._drawn = (seed, soc, soh, ranks, loss)
        _, soc, soh, self.ranks, loss = self._drawn
        self.soc, self.soh = soc.copy(), soh.copy()
        #: Capacity lost so far, [calendar, cycle] (stacked: one ageing step does both).
        self.loss = loss.copy()
        self.next_day()

    def next_day(self) -> None:
        """Start a new day with the fleet as it is (SOC, SOH and wear carry over)."""
        self.soc_start = self.soc.copy()
        self.soh_start = self.soh.copy()
        self.soc_lo = self.soc.copy()
        self.soc_hi = self.soc.copy()
        self._soc_hi_bound = np.maximum(self.soc, self.cfg.soc_max)
        self.energy_out = np.zeros(len(self.hubs))
        self.energy_in = np.zeros(len(self.hubs))
        self.energy_drive = np.zeros(len(self.hubs))
        self._n_plugged = -1  # no mask yet (reset draws new ranks, then comes here)
        self._energy_for: tuple[np.ndarray, np.ndarray] | None = None
        self.start_hour(0, 0.0, 1.0)

    def start_hour(self, hour: int, participation: float, dt_h: float) -> None:
        """Plug in this hour's EVs and cache their capability for ``dt_h`` hours."""
        self.active = participation > 0
        n_plugged = availability.plugged_count(participation, self.cfg.evs_per_hub)
        if n_plugged != self._n_plugged:  # else the same EVs as last hour: keep the mask
            self.plugged = availability.plugged_mask(self.ranks, participation)
            self._plugged_in = self.plugged.sum(axis=1)
            self._n_plugged = n_plugged
        if n_plugged == 0:  # np.where(False, capability, 0.0) is 0.0 whatever the capability
            cap = np.zeros((2, *self.shape))
        else:
            k, stored = self._stored_kwh()
            cap = self.pack.capability(self.soc, self.soh, k, stored, dt_h)
            if n_plugged < self.cfg.evs_per_hub:  # np.where(True, x, 0.0) is x
                cap = np.where(self.plugged, cap, 0.0)
        self.cap_dis, self.cap_ch = cap[0], cap[1]
        avail = cap.sum(axis=2)
        self.p_dis_avail, self.p_ch_avail = avail[0], avail[1]
        seen = avail.copy()
        self._view = FleetView(
            plugged_in=self._plugged_in.copy(),
            mean_soc=self.soc.sum(axis=1) / self.cfg.evs_per_hub,
            p_discharge_avail_kw=seen[0],
            p_charge_avail_kw=seen[1],
        )

    def _stored_kwh(self) -> tuple[np.ndarray, np.ndarray]:
        """(k, stored kWh) of the packs as they are, computed once per SOC/SOH state.

        The state arrays are replaced by each commit, never changed in place, so their
        identity says whether the cached values still hold.
        """
        if self._energy_for is None or (
            self._energy_for[0] is not self.soc or self._energy_for[1] is not self.soh
        ):
            k = self.pack.k(self.soh)
            self._energy = (k, k * self.pack.integral(self.soc))
            self._energy_for = (self.soc, self.soh)
        return self._energy

    def view(self) -> FleetView:
        return self._view

    def limit(self, p_req_kw: np.ndarray, q_req_kvar: np.ndarray) -> Dispatch:
        p, q, rho = allocation.hub_dispatch(
            self.cfg,
            p_req_kw,
            q_req_kvar,
            self.p_max,
            self.q_max,
            self.p_dis_avail,
            self.p_ch_avail,
        )
        return Dispatch(p, q, rho)

    def commit(self, dispatch: Dispatch, dt_h: float) -> dict[str, np.ndarray]:
        """Apply a dispatch for ``dt_h`` hours; per-hub columns for the results."""
        cfg, n_hubs = self.cfg, len(self.hubs)
        p_hub = allocation.battery_power_kw(cfg, dispatch.p_kw, dispatch.q_kvar)
        p_hub = np.minimum(np.maximum(p_hub, -self.p_ch_avail), self.p_dis_avail)
        k, stored = self._stored_kwh()
        e_drive = self._driving_kwh(dt_h, k, stored)
        if np.any(p_hub != 0):
            e_v2g = allocation.split_over_evs(p_hub, self.cap_dis, self.cap_ch, self.soc, self.soh)
            e_v2g *= dt_h
            moved = e_v2g if e_drive is None else e_v2g + e_drive
            out = np.maximum(e_v2g, 0.0).sum(axis=1)
            into = np.maximum(-e_v2g, 0.0).sum(axis=1)
        else:  # no V2G energy: e_v2g + e_drive == e_drive (driving energy is never -0.0)
            moved = np.zeros(self.shape) if e_drive is None else e_drive
            out, into = np.zeros(n_hubs), np.zeros(n_hubs)
        soc0 = self.soc
        soc1 = self.pack.soc_at(k, np.maximum(stored - moved, 0.0))
        # Rounding only: a full-capability step lands on the bound to within 1e-15.
        if self._n_plugged > 0:  # else np.where(self.plugged, bounded, soc1) is soc1
            lo = np.minimum(soc0, cfg.soc_min)
            bounded = np.minimum(np.maximum(soc1, lo), self._soc_hi_bound)
            soc1 = np.where(self.plugged, bounded, soc1)
        soc1 = np.minimum(soc1, 1.0)
        self.soc_lo = np.minimum(self.soc_lo, soc1)
        self.soc_hi = np.maximum(self.soc_hi, soc1)
        wear = ageing.step_losses(
            self.loss,
            0.5 * (soc0 + soc1),
            self.soc_hi - self.soc_lo,
            np.abs(moved),
            capacity_kwh=cfg.capacity_kwh,
            dt_h=dt_h,
            t_c=cfg.temperature_c,
        )
        self._soc_hi_bound = np.maximum(soc1, cfg.soc_max)
        self.soc = soc1
        self.loss = self.loss + wear
        self.soh = self.soh - wear[0] - wear[1]
        drive = np.zeros(n_hubs) if e_drive is None else e_drive.sum(axis=1)
        self.energy_out += out
        self.energy_in += into
        self.energy_drive += drive
        n_plugged, n_ev = self._view.plugged_in, cfg.evs_per_hub
        return {
            "rho": dispatch.rho,
            "ev_plugged": n_plugged,
            "fleet_mean_soc": soc1.sum(axis=1) / n_ev,
            "plugged_mean_soc": _masked_mean(soc1, self.plugged, n_plugged),
            "p_avail_kw": self.p_dis_avail,
            "p_charge_avail_kw": self.p_ch_avail,
            "p_sup_kw": dispatch.p_kw,
            "q_sup_kvar": dispatch.q_kvar,
            "p_battery_kw": p_hub,
            "energy_out_kwh": out,
            "energy_in_kwh": into,
            "driving_kwh": drive,
            "soh_loss": (wear[0] + wear[1]).sum(axis=1) / n_ev,
            "fleet_mean_soh": self.soh.sum(axis=1) / n_ev,
        }

    def _driving_kwh(self, dt_h: float, k: np.ndarray, stored: np.ndarray) -> np.ndarray | None:
        """Energy each absent EV uses on the road this step (``None``: nobody drives)."""
        if not self.active or self.cfg.driving_kw == 0:
            return None
        room = np.maximum(stored - k * self._floor_integral, 0.0)
        return np.where(self.plugged, 0.0, np.minimum(self.cfg.driving_kw * dt_h, room))

    def summary(self) -> dict[str, float]:
        """Day totals (battery side): V2G energy out and in, driving, SOC and SOH."""
        return {
            "energy_discharged_kwh": round(float(self.energy_out.sum()), 6),
            "energy_charged_kwh": round(float(self.energy_in.sum()), 6),
            "driving_energy_kwh": round(float(self.energy_drive.sum()), 6),
            "start_mean_soc": round(float(self.soc_start.mean()), 6),
            "end_mean_soc": round(float(self.soc.mean()), 6),
            "soh_loss": float((self.soh_start - self.soh).mean()),
            "end_mean_soh": round(float(self.soh.mean()), 8),
            "evs": int(self.soc.size),
        }


def _masked_mean(x: np.ndarray, mask: np.ndarray, n: np.ndarray) -> np.ndarray:
    total = (x * mask).sum(axis=1)
    if n.all():  # every hub has EVs plugged in: no 0 / 0 to silence and replace
        return total / n
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, total / n, np.nan)
