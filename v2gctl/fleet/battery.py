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

import functools

import numpy as np

from v2gctl.fleet.config import FleetConfig


class PackModel:
    """The formulas above for one fleet's packs, with the fleet's constants as 0-d arrays.

    numpy combines an array with a 0-d float64 array about a third faster than with a Python
    float, for the same float64 result; the fleet applies these formulas to every EV every
    hour, so the constants are converted (and combined where a formula allows) once.
    """

    def __init__(self, cfg: FleetConfig) -> None:
        self.cfg = cfg
        self._ocv0 = _c(cfg.cells_series * cfg.ocv_a)
        self._ocv1 = _c(cfg.cells_series * cfg.ocv_b)
        self._a = _c(cfg.ocv_a)
        self._half_b = _c(0.5 * cfg.ocv_b)
        self._a2 = _c(cfg.ocv_a * cfg.ocv_a)
        self._two_b = _c(2.0 * cfg.ocv_b)
        self._kwh_per_volt = _c(cfg.capacity_ah * cfg.cells_series / 1000.0)
        self._i_rate = _c(cfg.c_rate * cfg.capacity_ah)
        r, cells = cfg.resistance_ohm, cfg.cells_series
        # Row constants of capability(): [discharge, charge].
        self._per_ohm = (1.0 / r, -1.0 / r)
        self._amps = (-cells * cfg.cell_v_min / r, cells * cfg.cell_v_max / r)
        self._kilo_ohm = (-r / 1000.0, r / 1000.0)
        self._energy = (_poly(cfg, cfg.soc_min), _poly(cfg, cfg.soc_max))
        self._rows_by_shape: dict[tuple[int, ...], tuple[np.ndarray, ...]] = {}

    def _row_constants(self, shape: tuple[int, ...]) -> tuple[np.ndarray, ...]:
        """The row constants of :meth:`capability` for packs of ``shape`` (one lookup an hour)."""
        rows = self._rows_by_shape.get(shape)
        if rows is None:
            values = (self._per_ohm, self._amps, self._kilo_ohm, self._energy, (1.0, -1.0))
            rows = self._rows_by_shape[shape] = tuple(_rows(v, shape) for v in values)
        return rows

    def ocv(self, soc: np.ndarray) -> np.ndarray:
        """Pack open-circuit voltage, V."""
        return self._ocv0 + self._ocv1 * soc

    def k(self, soh: np.ndarray) -> np.ndarray:
        """Charge capacity times cells in series, in kWh per volt of cell OCV."""
        return soh * self._kwh_per_volt

    def integral(self, soc: np.ndarray) -> np.ndarray:
        """The cell OCV integrated from SOC 0 to ``soc``, V: stored energy is ``k`` times it."""
        return soc * (self._a + self._half_b * soc)

    def soc_at(self, k: np.ndarray, stored: np.ndarray) -> np.ndarray:
        """The SOC at which packs with ``k`` store ``stored`` kWh (>= 0)."""
        if self.cfg.ocv_b == 0:
            return stored / (k * self._a)
        # Solve a*s + b*s^2/2 = stored/k for s >= 0 (the numerically stable root).
        y = stored / k
        return _TWO * y / (self._a + np.sqrt(self._a2 + self._two_b * y))

    def capability(
        self, soc: np.ndarray, soh: np.ndarray, k: np.ndarray, stored: np.ndarray, dt_h: float
    ) -> np.ndarray:
        """:func:`capability_kw` as one array ``[discharge, charge]``, given ``k`` and ``stored``.

        Charging mirrors discharging (``v_max - ocv`` for ``ocv - v_min``, ``+ i*r`` for
        ``- i*r``, ``e_full - e`` for ``e - e_empty``), so each step runs once on both rows,
        with the divisions by ``r`` and by 1000 folded into the row constants.
        """
        ocv = self.ocv(soc)
        per_ohm, amps, kilo_ohm, energy, sign = self._row_constants(ocv.shape)
        # Each step writes into one of two stacked arrays (the same ufuncs on the same
        # operands, so the same bits): a whole day's hours at once allocates no temporaries.
        # Current: [min(i_rate, (ocv - v_min) / r), min(i_rate, (v_max - ocv) / r)], >= 0.
        i = np.multiply(ocv, per_ohm)
        np.add(i, amps, out=i)
        np.minimum(self._i_rate * soh, i, out=i)
        np.maximum(i, _ZERO, out=i)
        # Power at the terminal voltage, kW: [(ocv - i*r) * i, (ocv + i*r) * i] / 1000.
        p = np.multiply(i, kilo_ohm)
        np.add(ocv * _MILLI, p, out=p)
        np.multiply(p, i, out=p)
        # Energy a whole step may move: [e - e(soc_min), e(soc_max) - e], >= 0.
        e = np.multiply(k, energy, out=i)
        np.subtract(stored, e, out=e)
        np.multiply(e, sign, out=e)
        np.maximum(e, _ZERO, out=e)
        if dt_h != 1.0:  # x / 1.0 == x exactly: the usual hour skips the division
            np.divide(e, dt_h, out=e)
        return np.minimum(p, e, out=p)


def pack_ocv(cfg: FleetConfig, soc: np.ndarray) -> np.ndarray:
    """Pack open-circuit voltage, V."""
    return PackModel(cfg).ocv(np.asarray(soc))


def stored_kwh(cfg: FleetConfig, soc: np.ndarray, soh: np.ndarray) -> np.ndarray:
    """Energy stored above SOC 0, kWh."""
    pack = PackModel(cfg)
    return pack.k(np.asarray(soh)) * pack.integral(np.asarray(soc))


def soc_after(
    cfg: FleetConfig, soc: np.ndarray, soh: np.ndarray, e_out_kwh: np.ndarray
) -> np.ndarray:
    """SOC after taking ``e_out_kwh`` out of the pack (negative: put in), exactly."""
    target = np.maximum(stored_kwh(cfg, soc, soh) - np.asarray(e_out_kwh), 0.0)
    pack = PackModel(cfg)
    return pack.soc_at(pack.k(np.asarray(soh)), target)


def capability_kw(
    cfg: FleetConfig, soc: np.ndarray, soh: np.ndarray, dt_h: float
) -> tuple[np.ndarray, np.ndarray]:
    """(discharge, charge) power each pack can sustain for ``dt_h`` hours, kW, battery side."""
    soc = np.asarray(soc, dtype=float)
    soh = np.asarray(soh, dtype=float)
    pack = PackModel(cfg)
    k = pack.k(soh)
    cap = pack.capability(soc, soh, k, k * pack.integral(soc), dt_h)
    return cap[0, ...], cap[1, ...]


_ZERO, _TWO, _MILLI = np.array(0.0), np.array(2.0), np.array(1e-3)


def _c(value: float) -> np.ndarray:
    return np.array(float(value))


@functools.lru_cache(maxsize=64)
def _rows(values: tuple[float, ...], shape: tuple[int, ...]) -> np.ndarray:
    """``values[i]`` filling row ``i`` of a stacked array of ``(len(values), *shape)``.

    Materialised rather than broadcast from a column: numpy combines two arrays of the same
    shape about twice as fast as an array with a (2, 1, 1) column.
    """
    rows = np.stack([np.full(shape, value) for value in values])
    rows.flags.writeable = False
    return rows


def _poly(cfg: FleetConfig, soc: float) -> float:
    return cfg.ocv_a * soc + 0.5 * cfg.ocv_b * soc * soc
