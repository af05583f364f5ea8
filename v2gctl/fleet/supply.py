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
        self.reset(seed)

    @property
    def shape(self) -> tuple[int, int]:
        return (len(self.hubs), self.cfg.evs_per_hub)

    def reset(self, seed: int) -> None:
        """Draw a new day's fleet: initial SOC and SOH, and the EVs' stay ranks."""
        cfg, shape = self.cfg, self.shape
        rng = np.random.default_rng(seed)
        self.soc = rng.uniform(cfg.soc_initial_min, cfg.soc_initial_max, shape)
        self.soh = rng.uniform(cfg.soh_initial_min, cfg.soh_initial_max, shape)
        self.ranks = availability.stay_ranks(rng, *shape)
        lost = 1.0 - self.soh
        self.cal_loss = cfg.calendar_share * lost
        self.cyc_loss = (1.0 - cfg.calendar_share) * lost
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
        self.start_hour(0, 0.0, 1.0)

    def start_hour(self, hour: int, participation: float, dt_h: float) -> None:
        """Plug in this hour's EVs and cache their capability for ``dt_h`` hours."""
        self.active = participation > 0
        self.plugged = availability.plugged_mask(self.ranks, participation)
        cap_dis, cap_ch = battery.capability_kw(self.cfg, self.soc, self.soh, dt_h)
        self.cap_dis = np.where(self.plugged, cap_dis, 0.0)
        self.cap_ch = np.where(self.plugged, cap_ch, 0.0)
        self.p_dis_avail = self.cap_dis.sum(axis=1)
        self.p_ch_avail = self.cap_ch.sum(axis=1)
        self._view = FleetView(
            plugged_in=self.plugged.sum(axis=1),
            mean_soc=self.soc.sum(axis=1) / self.cfg.evs_per_hub,
            p_discharge_avail_kw=self.p_dis_avail.copy(),
            p_charge_avail_kw=self.p_ch_avail.copy(),
        )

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
        cfg = self.cfg
        p_hub = allocation.battery_power_kw(cfg, dispatch.p_kw, dispatch.q_kvar)
        p_hub = np.minimum(np.maximum(p_hub, -self.p_ch_avail), self.p_dis_avail)
        if np.any(p_hub != 0):
            p_ev = allocation.split_over_evs(p_hub, self.cap_dis, self.cap_ch, self.soc, self.soh)
            e_v2g = p_ev * dt_h
        else:
            e_v2g = np.zeros(self.shape)
        e_drive = self._driving_kwh(dt_h)
        soc0 = self.soc
        soc1 = battery.soc_after(cfg, soc0, self.soh, e_v2g + e_drive)
        # Rounding only: a full-capability step lands on the bound to within 1e-15.
        bounded = np.minimum(np.maximum(soc1, np.minimum(soc0, cfg.soc_min)), self._soc_hi_bound)
        soc1 = np.minimum(np.where(self.plugged, bounded, soc1), 1.0)
        self.soc_lo = np.minimum(self.soc_lo, soc1)
        self.soc_hi = np.maximum(self.soc_hi, soc1)
        d_cal, d_cyc = ageing.soh_loss(
            self.cal_loss,
            self.cyc_loss,
            0.5 * (soc0 + soc1),
            self.soc_hi - self.soc_lo,
            np.abs(e_v2g + e_drive),
            cfg.capacity_kwh,
            dt_h,
            cfg.temperature_c,
        )
        self._soc_hi_bound = np.maximum(soc1, cfg.soc_max)
        self.soc = soc1
        self.cal_loss = self.cal_loss + d_cal
        self.cyc_loss = self.cyc_loss + d_cyc
        self.soh = self.soh - d_cal - d_cyc
        out = np.maximum(e_v2g, 0.0).sum(axis=1)
        into = np.maximum(-e_v2g, 0.0).sum(axis=1)
        drive = e_drive.sum(axis=1)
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
            "soh_loss": (d_cal + d_cyc).sum(axis=1) / n_ev,
            "fleet_mean_soh": self.soh.sum(axis=1) / n_ev,
        }

    def _driving_kwh(self, dt_h: float) -> np.ndarray:
        """Energy each absent EV uses on the road this step (0 outside the V2G window)."""
        if not self.active or self.cfg.driving_kw == 0:
            return np.zeros(self.shape)
        floor = battery.stored_kwh(self.cfg, np.full(self.shape, self.cfg.soc_floor), self.soh)
        room = np.maximum(battery.stored_kwh(self.cfg, self.soc, self.soh) - floor, 0.0)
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
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, (x * mask).sum(axis=1) / n, np.nan)
