"""The EV fleet model: per-EV batteries behind each hub (``--ev-constraints``).

Modules: :mod:`~v2gctl.fleet.config` (the fleet TOML), :mod:`~v2gctl.fleet.battery` (voltage
model, power capability, the exact SOC step), :mod:`~v2gctl.fleet.ageing` (SOH loss),
:mod:`~v2gctl.fleet.availability` (who is plugged in), :mod:`~v2gctl.fleet.allocation` (the
paper's S_req / P_fleet / rho and the SOH-ordered split) and :mod:`~v2gctl.fleet.supply`
(:class:`FleetSupply`, the :class:`v2gctl.supply.HubSupply` the simulation uses).
"""

from __future__ import annotations

from pathlib import Path

from v2gctl.fleet.config import FleetConfig, load_fleet, parse_fleet
from v2gctl.fleet.supply import FleetSupply
from v2gctl.hubs import Hub

__all__ = ["FleetConfig", "FleetSupply", "load_fleet", "make_fleet_supply", "parse_fleet"]


def make_fleet_supply(fleet: str | Path, hubs: tuple[Hub, ...], *, seed: int) -> FleetSupply:
    """The fleet ``fleet`` (a shipped name such as ``default``, or a TOML path) behind ``hubs``."""
    return FleetSupply(load_fleet(fleet), hubs, seed)
