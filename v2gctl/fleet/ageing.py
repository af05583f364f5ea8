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

import functools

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


#: The constants as 0-d arrays: numpy combines an array with one about a third faster than
#: with a Python float, for the same float64 result.
_V0, _V1 = np.array(3.3324), np.array(0.8263)
_CAL_A, _CAL_B = np.array(CAL_A), np.array(CAL_B)
_CYC_A, _CYC_V0, _CYC_C, _CYC_DOD = (np.array(x) for x in (CYC_A, CYC_V0, CYC_C, CYC_DOD))
_REF_CELL_AH, _ZERO = np.array(REF_CELL_AH), np.array(0.0)


def cell_voltage(soc: np.ndarray) -> np.ndarray:
    """The ageing model's cell voltage at ``soc``, V."""
    return _V0 + _V1 * np.asarray(soc)


def calendar_rate(soc: np.ndarray, temperature_c: float) -> np.ndarray:
    """alpha, capacity loss per day**0.75 (>= 0)."""
    return _calendar_rate(cell_voltage(soc), temperature_c)


def cycle_rate(soc: np.ndarray, dod: np.ndarray) -> np.ndarray:
    """beta, capacity loss per Ah**0.5 of reference-cell throughput."""
    return _cycle_rate(cell_voltage(soc), dod)


def _calendar_rate(
    v: np.ndarray, temperature_c: float, out: np.ndarray | None = None
) -> np.ndarray:
    # np.maximum(x, 0.0) is np.clip(x, 0.0, None) without its overhead.
    return np.multiply(np.maximum(_CAL_A * v + _CAL_B, _ZERO), _arrhenius(temperature_c), out=out)


@functools.cache
def _arrhenius(temperature_c: float) -> np.ndarray:
    """The calendar law's temperature factor (the same value every step: computed once)."""
    return np.array(np.exp(-CAL_EA / (temperature_c + 273.15)))


def _cycle_rate(v: np.ndarray, dod: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    return np.add(_CYC_A * (v - _CYC_V0) ** 2 + _CYC_C, _CYC_DOD * np.asarray(dod), out=out)


def power_law_step(loss: np.ndarray, dx: np.ndarray, rate: np.ndarray, p: float) -> np.ndarray:
    """Extra loss when ``loss = rate * x**p`` advances by ``dx`` (virtual-x update)."""
    loss, rate, _ = np.broadcast_arrays(np.asarray(loss, dtype=float), rate, np.asarray(dx))
    return power_law_steps(loss[None], (dx,), np.asarray(rate, dtype=float)[None], (p,))[0]


def power_law_steps(
    loss: np.ndarray, dxs: tuple[np.ndarray | float, ...], rate: np.ndarray, ps: tuple[float, ...]
) -> np.ndarray:
    """:func:`power_law_step` for stacked laws: row ``i`` advances by ``dxs[i]`` with ``ps[i]``.

    Calendar and cycle ageing share every step but the two powers, so one call does both.
    ``loss`` has the full shape: ``rate`` and each ``dxs[i]`` broadcast to it (or its rows).
    One test covers all rows: the masked path gives the same numbers where the rate is > 0.
    """
    if rate.size and rate.min() > 0:  # the usual case, without the masking below
        x = loss / rate
        for i, (dx, p) in enumerate(zip(dxs, ps, strict=True)):
            # x[i] is a scalar for 0-d laws, so they take numpy's scalar power, as before.
            x[i] = (x[i] ** (1.0 / p) + dx) ** p
        return np.maximum(rate * x - loss, _ZERO)
    positive = rate > 0
    x = loss / np.where(positive, rate, 1.0)
    for i, p in enumerate(ps):
        x[i] = x[i] ** (1.0 / p)
    x = np.where(positive, x, 0.0)
    for i, (dx, p) in enumerate(zip(dxs, ps, strict=True)):
        x[i] = (x[i] + dx) ** p
    return np.where(positive, np.maximum(rate * x - loss, 0.0), 0.0)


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
    cal, cyc, *stress = np.broadcast_arrays(cal_loss, cyc_loss, soc_mean, dod, throughput_kwh)
    loss = np.stack([cal, cyc])
    d = step_losses(loss, *stress, capacity_kwh=capacity_kwh, dt_h=dt_h, t_c=temperature_c)
    return d[0], d[1]


def step_losses(
    loss: np.ndarray, *stress: np.ndarray, capacity_kwh: float, dt_h: float, t_c: float
) -> np.ndarray:
    """:func:`soh_loss` with the losses so far stacked, ``loss = [calendar, cycle]``.

    ``stress`` is (soc_mean, dod, throughput_kwh), each of shape ``loss.shape[1:]`` (or
    broadcasting to it).
    """
    soc_mean, dod, throughput_kwh = stress
    v = cell_voltage(soc_mean)  # both laws' voltage, computed once
    rate = np.empty(loss.shape)
    _calendar_rate(v, t_c, out=rate[0, ...])
    _cycle_rate(v, dod, out=rate[1, ...])
    ah = np.asarray(throughput_kwh) / capacity_kwh * _REF_CELL_AH
    return power_law_steps(loss, (dt_h / 24.0, ah), rate, (CAL_P, CYC_P))
