"""What stands between a controller's request and the grid: the hub's power supply.

A :class:`HubSupply` turns per-hub requests into feasible setpoints. :class:`RatedSupply`
is the paper's "no EV" case: a hub delivers the request up to its rating. The EV fleet
(``v2gctl.fleet``) implements the same interface with per-EV batteries behind each hub.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from v2gctl.controllers.base import FleetView
from v2gctl.hubs import Hub


@dataclass(frozen=True)
class Dispatch:
    """Feasible setpoints for one step, per hub; positive = into the grid."""

    p_kw: np.ndarray
    q_kvar: np.ndarray
    #: The paper's scaling factor rho in [0, 1] (1 = the request is met).
    rho: np.ndarray

    def __init__(self, p_kw: np.ndarray, q_kvar: np.ndarray, rho: np.ndarray) -> None:
        # The dataclass's __init__, writing the instance dict at once (one per solve).
        fields = self.__dict__
        fields["p_kw"], fields["q_kvar"], fields["rho"] = p_kw, q_kvar, rho


class HubSupply(Protocol):
    """The interface the day simulation uses; see :class:`RatedSupply`."""

    def reset(self, seed: int) -> None:
        """Start a new day from the initial state drawn with ``seed``."""

    def next_day(self) -> None:
        """Start the next day from the state the last one left (multi-day runs)."""

    def start_hour(self, hour: int, participation: float, dt_h: float) -> None:
        """Plug in the EVs available this hour."""

    def view(self) -> FleetView | None:
        """What a controller may see of the supply (``None``: nothing to see)."""

    def limit(self, p_req_kw: np.ndarray, q_req_kvar: np.ndarray) -> Dispatch:
        """Feasible setpoints for a request; no state changes (called many times an hour)."""

    def commit(self, dispatch: Dispatch, dt_h: float) -> None:
        """Apply a dispatch for ``dt_h`` hours (once an hour, after the last ``limit``)."""

    def hourly_columns(self) -> dict[str, np.ndarray]:
        """Per-hub result columns for the hours committed since ``reset``, each of shape
        ``(hours, n_hubs)``; the same keys every day."""

    def deferred_columns(self) -> Callable[[], dict[str, np.ndarray]]:
        """:meth:`hourly_columns` of the day as it is now, computed when called (even after
        later days): most runs read only the summary."""

    def summary(self) -> dict[str, float]:
        """Day totals for the summary."""


class RatedSupply:
    """Hubs limited only by their ratings (no EV constraints)."""

    def __init__(self, hubs: tuple[Hub, ...]) -> None:
        self.p_max = np.array([h.p_max_kw for h in hubs])
        self.q_max = np.array([h.q_max_kvar for h in hubs])
        # limit() runs once per solve: its constants are computed once.
        self._p_min, self._q_min = -self.p_max, -self.q_max
        self._met = np.ones(len(hubs))
        self._met.flags.writeable = False
        self._p_kw: list[np.ndarray] = []

    def reset(self, seed: int) -> None:
        self._p_kw = []

    def next_day(self) -> None:
        self._p_kw = []  # nothing carries over: a rated hub has no state

    def start_hour(self, hour: int, participation: float, dt_h: float) -> None:
        return None

    def view(self) -> FleetView | None:
        return None

    def limit(self, p_req_kw: np.ndarray, q_req_kvar: np.ndarray) -> Dispatch:
        if is_idle(p_req_kw, q_req_kvar):  # clipping would keep the zeros (and their signs)
            return Dispatch(
                np.array(p_req_kw, dtype=float), np.array(q_req_kvar, dtype=float), self._met
            )
        p = np.minimum(np.maximum(p_req_kw, self._p_min), self.p_max)
        q = np.minimum(np.maximum(q_req_kvar, self._q_min), self.q_max)
        return Dispatch(p, q, self._met)

    def commit(self, dispatch: Dispatch, dt_h: float) -> None:
        # x * 1.0 is x (signed zeros and nan alike): the usual hour copies instead.
        self._p_kw.append(dispatch.p_kw.copy() if dt_h == 1.0 else dispatch.p_kw * dt_h)

    def hourly_columns(self) -> dict[str, np.ndarray]:
        return {"rho": np.ones((len(self._p_kw), len(self._met)))}

    def deferred_columns(self) -> Callable[[], dict[str, np.ndarray]]:
        columns = self.hourly_columns()  # one small array: nothing worth deferring
        return lambda: columns

    def summary(self) -> dict[str, float]:
        energy = np.array(self._p_kw) if self._p_kw else np.zeros(1)
        return {
            "energy_discharged_kwh": round(float(energy[energy > 0].sum()), 6),
            "energy_charged_kwh": round(float(-energy[energy < 0].sum()), 6) + 0.0,
        }


def is_idle(p_req_kw: np.ndarray, q_req_kvar: np.ndarray) -> bool:
    """Whether a request asks for nothing (zeros of either sign): the common case of ``limit``.

    ``np.count_nonzero`` is several times cheaper than ``ndarray.any`` on a few hubs, and
    agrees with it (-0.0 counts as zero, nan does not).
    """
    return not (np.count_nonzero(p_req_kw) or np.count_nonzero(q_req_kvar))


def make_supply(hubs: tuple[Hub, ...], fleet: str | None, *, seed: int = 0) -> HubSupply:
    """The hubs' supply: the EV fleet file ``fleet`` (a name or path), or ``None`` for the
    hub ratings alone (the paper's "no EV" case)."""
    if fleet is None:
        return RatedSupply(hubs)
    from v2gctl.fleet import make_fleet_supply

    return make_fleet_supply(fleet, hubs, seed=seed)
