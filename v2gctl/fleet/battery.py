"""One EV battery pack: voltage model, stored energy, power capability and the SOC step.

Everything is vectorised over EVs (numpy arrays of SOC and SOH).

Voltage model: cell open-circuit voltage linear in SOC, ``OCV = a + b*SOC`` (the fit of
Schmalstieg et al., J. Power Sources 257 (2014), also used by the ageing model), times the
cells in series. A pack of nominal charge ``Q`` (Ah) and health ``SOH`` therefore stores
``E(SOC) = Q * SOH * N_s * (a*SOC + b*SOC**2/2)`` Wh above empty, and the paper's SOC law
``SOC' = SOC + I*dt/(C*SOH)`` with ``I = P/V`` is integrated exactly (``V`` = the mean OCV
over the step) so that stored energy changes by exactly ``P*dt``.

Power capability (battery side, >= 0): ``P_bat = min(P_voltage, P_current, P_energy)``.

* ``P_current``: the C-rate limit ``I_max = c_rate * Q * SOH`` at the terminal voltage
  ``OCV -/+ I_max*R`` (discharge/charge).
* ``P_voltage``: the terminal voltage must stay inside [cell_v_min, cell_v_max] * N_s, which
  bounds the current to ``(OCV - V_min)/R`` (discharge) and ``(V_max - OCV)/R`` (charge):
  this derates discharge near empty and charge near full.
* ``P_energy``: a whole step at that power must keep SOC inside [soc_min, soc_max].

The resistance only bounds the power; its loss is inside the charger efficiency.
"""

from __future__ import annotations

import numpy as np

from v2gctl.fleet.config import FleetConfig


def pack_ocv(cfg: FleetConfig, soc: np.ndarray) -> np.ndarray:
    """Pack open-circuit voltage, V."""
    return cfg.cells_series * (cfg.ocv_a + cfg.ocv_b * np.asarray(soc))


def _k_kwh(cfg: FleetConfig, soh: np.ndarray) -> np.ndarray:
    """Charge capacity times cells in series, in kWh per volt of cell OCV."""
    return cfg.capacity_ah * np.asarray(soh) * cfg.cells_series / 1000.0


def stored_kwh(cfg: FleetConfig, soc: np.ndarray, soh: np.ndarray) -> np.ndarray:
    """Energy stored above SOC 0, kWh."""
    soc = np.asarray(soc)
    return _k_kwh(cfg, soh) * (cfg.ocv_a * soc + 0.5 * cfg.ocv_b * soc**2)


def soc_after(
    cfg: FleetConfig, soc: np.ndarray, soh: np.ndarray, e_out_kwh: np.ndarray
) -> np.ndarray:
    """SOC after taking ``e_out_kwh`` out of the pack (negative: put in), exactly."""
    k = _k_kwh(cfg, soh)
    target = np.maximum(stored_kwh(cfg, soc, soh) - np.asarray(e_out_kwh), 0.0)
    a, b = cfg.ocv_a, cfg.ocv_b
    if b == 0:
        return target / (k * a)
    # Solve k*(a*s + b*s^2/2) = target for s >= 0 (the numerically stable root).
    return 2.0 * target / k / (a + np.sqrt(a * a + 2.0 * b * target / k))


def capability_kw(
    cfg: FleetConfig, soc: np.ndarray, soh: np.ndarray, dt_h: float
) -> tuple[np.ndarray, np.ndarray]:
    """(discharge, charge) power each pack can sustain for ``dt_h`` hours, kW, battery side."""
    soc = np.asarray(soc, dtype=float)
    soh = np.asarray(soh, dtype=float)
    ocv = pack_ocv(cfg, soc)
    r = cfg.resistance_ohm
    v_min = cfg.cells_series * cfg.cell_v_min
    v_max = cfg.cells_series * cfg.cell_v_max
    i_rate = cfg.c_rate * cfg.capacity_ah * soh
    i_dis = np.maximum(np.minimum(i_rate, (ocv - v_min) / r), 0.0)
    i_ch = np.maximum(np.minimum(i_rate, (v_max - ocv) / r), 0.0)
    p_dis = (ocv - i_dis * r) * i_dis / 1000.0
    p_ch = (ocv + i_ch * r) * i_ch / 1000.0
    k = _k_kwh(cfg, soh)
    e_now = k * (cfg.ocv_a * soc + 0.5 * cfg.ocv_b * soc**2)
    e_dis = np.maximum(e_now - k * _poly(cfg, cfg.soc_min), 0.0)
    e_ch = np.maximum(k * _poly(cfg, cfg.soc_max) - e_now, 0.0)
    return np.minimum(p_dis, e_dis / dt_h), np.minimum(p_ch, e_ch / dt_h)


def _poly(cfg: FleetConfig, soc: float) -> float:
    return cfg.ocv_a * soc + 0.5 * cfg.ocv_b * soc * soc
