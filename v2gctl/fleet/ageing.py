"""Battery capacity fade (SOH loss) from calendar and cycle ageing.

Model: Schmalstieg et al., "A holistic aging model for Li(NiMnCo)O2 based 18650 lithium-ion
batteries", J. Power Sources 257 (2014) 325-334 (as used by EV2Gym and NREL's BLAST-Lite),
with the cell voltage ``V = 3.3324 + 0.8263*SOC``:

* calendar: ``q_cal = alpha * t**0.75``, t in days,
  ``alpha = (7.543e6 * V - 23.75e6) * exp(-6976 / T)`` per day**0.75, T in kelvin;
* cycle: ``q_cyc = beta * Q**0.5``, Q the charge throughput in Ah of the model's 2.15 Ah
  reference cell (an EV's throughput is scaled to it through equivalent full cycles),
  ``beta = 7.348e-3 * (V - 3.667)**2 + 7.6e-4 + 4.081e-3 * DoD`` per Ah**0.5.

Both laws are power laws of an accumulated stressor, so each step advances a "virtual" time /
throughput consistent with the loss so far (the state-update of BLAST-Lite): the rate of wear
depends on how worn the battery already is. The initial loss ``1 - SOH0`` is split between the
two mechanisms by ``calendar_share``. SOH is the remaining capacity fraction (per unit).
"""

from __future__ import annotations

import numpy as np

CAL_A = 7.543e6  # per day**0.75 per volt
CAL_B = -23.75e6  # per day**0.75
CAL_EA = 6976.0  # K
CAL_P = 0.75
CYC_A = 7.348e-3  # per Ah**0.5 per V**2
CYC_V0 = 3.667  # V
CYC_C = 7.6e-4  # per Ah**0.5
CYC_DOD = 4.081e-3  # per Ah**0.5
CYC_P = 0.5
REF_CELL_AH = 2.15  # Ah, the model's Sanyo UR18650E cell


def cell_voltage(soc: np.ndarray) -> np.ndarray:
    """The ageing model's cell voltage at ``soc``, V."""
    return 3.3324 + 0.8263 * np.asarray(soc)


def calendar_rate(soc: np.ndarray, temperature_c: float) -> np.ndarray:
    """alpha, capacity loss per day**0.75 (>= 0)."""
    t_k = temperature_c + 273.15
    return np.clip(CAL_A * cell_voltage(soc) + CAL_B, 0.0, None) * np.exp(-CAL_EA / t_k)


def cycle_rate(soc: np.ndarray, dod: np.ndarray) -> np.ndarray:
    """beta, capacity loss per Ah**0.5 of reference-cell throughput."""
    return CYC_A * (cell_voltage(soc) - CYC_V0) ** 2 + CYC_C + CYC_DOD * np.asarray(dod)


def power_law_step(loss: np.ndarray, dx: np.ndarray, rate: np.ndarray, p: float) -> np.ndarray:
    """Extra loss when ``loss = rate * x**p`` advances by ``dx`` (virtual-x update)."""
    rate = np.asarray(rate, dtype=float)
    if np.all(rate > 0):  # the usual case, without the masking below
        return np.maximum(rate * ((loss / rate) ** (1.0 / p) + dx) ** p - loss, 0.0)
    safe = np.where(rate > 0, rate, 1.0)
    x0 = np.where(rate > 0, (loss / safe) ** (1.0 / p), 0.0)
    return np.where(rate > 0, np.maximum(rate * (x0 + dx) ** p - loss, 0.0), 0.0)


def soh_loss(
    cal_loss: np.ndarray,
    cyc_loss: np.ndarray,
    soc_mean: np.ndarray,
    dod: np.ndarray,
    throughput_kwh: np.ndarray,
    capacity_kwh: float,
    dt_h: float,
    temperature_c: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(calendar, cycle) capacity loss of one step, per unit, given the losses so far.

    ``throughput_kwh`` is the energy that went in or out of the pack in the step;
    ``capacity_kwh / 2`` of it is half an equivalent full cycle, i.e. ``REF_CELL_AH`` Ah.
    """
    d_cal = power_law_step(cal_loss, dt_h / 24.0, calendar_rate(soc_mean, temperature_c), CAL_P)
    ah = np.asarray(throughput_kwh) / capacity_kwh * REF_CELL_AH
    d_cyc = power_law_step(cyc_loss, ah, cycle_rate(soc_mean, dod), CYC_P)
    return d_cal, d_cyc
