"""Battery capacity fade (SOH loss) from calendar and cycle ageing.

Model: Schmalstieg et al., "A holistic aging model for Li(NiMnCo)O2 based 18650 lithium-ion
batteries", J. Power Sources 257 (2014) 325-334 (as used by EV2Gym and NREL's BLAST-Lite),
with the cell voltage ``V = 3.3324 + 0.8263*SOC``:

* calendar: ``q_cal = alpha * t**0.75``, t in days,
  ``alpha = (7.543e6 * V - 23.75e6) * exp(-6976 / T)`` per day**0.75, T in kelvin;
* cycle: ``q_cyc = beta * Q**0.5``, Q the charge throughput in Ah of the model's 2.15 Ah
  reference cell (an EV's throughput is scaled to it through equivalent full cycles),
  ``beta = 7.348e-3 * (V - 3.667)**2 + 7.6e-4 + 4.081e-3 * DoD`` per Ah**0.5.

Both laws are power laws ``q = r * x**p`` of an accumulated stressor ``x`` (days, Ah) whose
rate ``r`` changes with SOC and DoD, so each step advances a "virtual" stressor consistent
with the loss so far (the state update of BLAST-Lite): the rate of wear depends on how worn
the battery already is. In closed form, ``q**(1/p)`` grows by ``r**(1/p) * dx`` per step, so
the fleet keeps its state as ``u = q**(1/p)`` per law (:class:`AgeingState`), one addition a
step instead of solving for the virtual stressor. The initial loss ``1 - SOH0`` is split
between the two mechanisms by ``calendar_share``. SOH is the remaining capacity fraction,
``1 - q_cal - q_cyc`` (per unit).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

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
_ZERO = np.array(0.0)


def cell_voltage(soc: np.ndarray) -> np.ndarray:
    """The ageing model's cell voltage at ``soc``, V."""
    return _V0 + _V1 * np.asarray(soc)


def calendar_rate(soc: np.ndarray, temperature_c: float) -> np.ndarray:
    """alpha, capacity loss per day**0.75 (>= 0)."""
    return _calendar_rate(cell_voltage(soc), temperature_c)


def cycle_rate(soc: np.ndarray, dod: np.ndarray) -> np.ndarray:
    """beta, capacity loss per Ah**0.5 of reference-cell throughput."""
    return _cycle_rate(cell_voltage(soc), dod)


def _calendar_rate(v: np.ndarray, temperature_c: float) -> np.ndarray:
    # np.maximum(x, 0.0) is np.clip(x, 0.0, None) without its overhead.
    return np.maximum(_CAL_A * v + _CAL_B, _ZERO) * _arrhenius(temperature_c)


@functools.cache
def _arrhenius(temperature_c: float) -> np.ndarray:
    """The calendar law's temperature factor (the same value every step: computed once)."""
    return np.array(np.exp(-CAL_EA / (temperature_c + 273.15)))


def _cycle_rate(v: np.ndarray, dod: np.ndarray) -> np.ndarray:
    return _CYC_A * (v - _CYC_V0) ** 2 + _CYC_C + _CYC_DOD * np.asarray(dod)


def power_law_step(loss: np.ndarray, dx: np.ndarray, rate: np.ndarray, p: float) -> np.ndarray:
    """Extra loss when ``loss = rate * x**p`` advances by ``dx`` (virtual-x update)."""
    loss, rate, dx = (np.asarray(x, dtype=float) for x in (loss, rate, dx))
    grown = (loss ** (1.0 / p) + rate ** (1.0 / p) * dx) ** p
    return np.where(rate > 0, np.maximum(grown - loss, 0.0), 0.0)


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
    state = AgeingState.from_losses(np.asarray(cal, dtype=float), np.asarray(cyc, dtype=float))
    before = state.losses()
    state.advance(*stress, capacity_kwh=capacity_kwh, dt_h=dt_h, t_c=temperature_c)
    d = np.maximum(state.losses() - before, 0.0)
    return d[0], d[1]


class AgeingState:
    """Calendar and cycle losses of a set of batteries, kept as ``u = q**(1/p)`` per law.

    One :meth:`advance` is one step of both laws, ``u += r**(1/p) * dx``. The arrays are
    replaced, never changed in place, so the state may be shared with a copy.
    """

    def __init__(self, u_cal: np.ndarray, u_cyc: np.ndarray) -> None:
        self.u_cal, self.u_cyc = u_cal, u_cyc
        self._q_cyc = np.sqrt(u_cyc)
        #: The last calendar step and what it was computed from (see :meth:`advance`).
        self._calendar_for: tuple = (None, (None, None))

    @classmethod
    def from_losses(cls, cal_loss: np.ndarray, cyc_loss: np.ndarray) -> AgeingState:
        return cls(np.asarray(cal_loss) ** (1.0 / CAL_P), np.asarray(cyc_loss) ** (1.0 / CYC_P))

    def losses(self) -> np.ndarray:
        """``[q_cal, q_cyc]``, per unit of capacity."""
        return np.stack([_three_quarters(self.u_cal), self._q_cyc])

    def soh(self) -> np.ndarray:
        """Remaining capacity fraction, ``1 - q_cal - q_cyc``."""
        # _ONE - _three_quarters(u_cal) - q_cyc, each step written into one array.
        root = np.sqrt(self.u_cal)
        soh = np.sqrt(root)
        np.multiply(root, soh, out=soh)
        np.subtract(_ONE, soh, out=soh)
        return np.subtract(soh, self._q_cyc, out=soh)

    def advance(
        self,
        soc_mean: np.ndarray,
        dod: np.ndarray | None,
        throughput_kwh: np.ndarray | None,
        *,
        capacity_kwh: float,
        dt_h: float,
        t_c: float,
    ) -> None:
        """Age by one step of ``dt_h`` hours at mean SOC ``soc_mean``, depth of discharge
        ``dod`` and pack throughput ``throughput_kwh`` kWh (both ``None``: nothing moved).

        Arrays given are not changed in place afterwards (the fleet replaces its SOC): a step
        at the very ``soc_mean`` array of the last one (hours in which nothing moves) reuses
        its calendar step.
        """
        c = _step_constants(capacity_kwh, dt_h, t_c)
        last_soc, step = self._calendar_for
        if last_soc is not soc_mean or step[0] is not c:
            step = (c, self._calendar_step(c, soc_mean))
            self._calendar_for = (soc_mean, step)
        self.u_cal = self.u_cal + step[1]
        if throughput_kwh is not None and not _moves_no_charge(soc_mean, dod, throughput_kwh):
            # Cycle: beta**2 * Ah of the reference cell (the EV's equivalent full cycles).
            dv = c.cyc_slope * soc_mean + c.cyc_offset  # V - CYC_V0
            beta = _CYC_A * (dv * dv) + _CYC_C + _CYC_DOD * np.asarray(dod)
            ah = np.asarray(throughput_kwh) * c.ah_per_kwh
            self.u_cyc = self.u_cyc + beta * beta * ah
            self._q_cyc = np.sqrt(self.u_cyc)

    def _calendar_step(self, c: _StepConstants, soc_mean: np.ndarray) -> np.ndarray:
        """The calendar step at ``soc_mean`` (:func:`_calendar_formula`).

        Its cube root costs more than the rest of the fleet's hour, and most EVs hold their
        SOC from one hour to the next (those V2G leaves alone): their step is the last one's,
        so only the packs whose mean SOC moved are recomputed (the formula is elementwise).
        """
        last_soc, (last_c, last_step) = self._calendar_for
        if last_c is c and last_soc.shape == soc_mean.shape:
            # The packs that moved, as flat indices (nan counts as moved): integer take and
            # put cost a fraction of boolean indexing.
            moved = np.not_equal(soc_mean, last_soc).ravel().nonzero()[0]
            if 2 * len(moved) < soc_mean.size:  # else the whole formula is cheaper
                step = last_step.copy()
                step.put(moved, _calendar_formula(c, soc_mean.take(moved)))
                return step
        return _calendar_formula(c, soc_mean)


def _moves_no_charge(soc_mean: np.ndarray, dod: np.ndarray, throughput_kwh: np.ndarray) -> bool:
    """Whether no pack moves charge and the cycle step is therefore zero: ``u + beta**2 * 0``
    is ``u`` exactly (``u >= +0.0``) wherever ``beta**2`` is finite, which bounded SOCs and
    depths guarantee (|beta| grows as soc**2; nan fails the bounds). In the afternoon the
    absent EVs sit at their driving floor and nobody moves energy."""
    if np.count_nonzero(throughput_kwh):
        return False
    # (An empty array gives inf > -inf here: no claim, the step runs as written.)
    for x in (soc_mean, dod):
        if not -_BOUND < _min(x, None, initial=np.inf) <= _max(x, None, initial=-np.inf) < _BOUND:
            return False
    return True


#: Bounds on |SOC| and |DoD| under which beta**2 stays finite (it overflows past ~1e77).
_BOUND = 1e50
_min, _max = np.minimum.reduce, np.maximum.reduce


def _calendar_formula(c: _StepConstants, soc_mean: np.ndarray) -> np.ndarray:
    """Calendar: ``alpha**(4/3) * days``, ``alpha = max(CAL_A * V + CAL_B, 0) * arrhenius``
    with V linear in SOC: the constants are folded, and ``x**(4/3)`` is ``x * cbrt(x)``."""
    x = np.maximum(c.cal_slope * soc_mean + c.cal_offset, _ZERO)
    return x * np.cbrt(x) * c.cal_scale


def _three_quarters(u: np.ndarray) -> np.ndarray:
    """``u**0.75`` as ``sqrt(u) * sqrt(sqrt(u))`` (two square roots are cheaper than a power)."""
    root = np.sqrt(u)
    return root * np.sqrt(root)


class _StepConstants(NamedTuple):
    cal_slope: np.ndarray
    cal_offset: np.ndarray
    cal_scale: np.ndarray
    cyc_slope: np.ndarray
    cyc_offset: np.ndarray
    ah_per_kwh: np.ndarray


@functools.cache
def _step_constants(capacity_kwh: float, dt_h: float, t_c: float) -> _StepConstants:
    """The constants of one :meth:`AgeingState.advance` (0-d arrays), computed once."""
    v0, v1 = float(_V0), float(_V1)
    return _StepConstants(
        *(
            np.array(x)
            for x in (
                CAL_A * v1,
                CAL_A * v0 + CAL_B,
                float(_arrhenius(t_c)) ** (1.0 / CAL_P) * dt_h / 24.0,
                v1,
                v0 - CYC_V0,
                REF_CELL_AH / capacity_kwh,
            )
        )
    )


_ONE = np.array(1.0)
