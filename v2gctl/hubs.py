"""V2G hubs: where they connect and what they are rated for."""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from v2gctl.errors import ConfigError

if TYPE_CHECKING:
    from v2gctl.engine import FeederEngine

DEFAULT_P_MAX_KW = 500.0
DEFAULT_Q_MAX_KVAR = 400.0
PAPER_SINGLE_HUB = ("890",)
PAPER_FIVE_HUBS = ("890", "844", "832", "830", "860")
_BUS_NAME = re.compile(r"^[A-Za-z0-9_\-]+$")


@dataclass(frozen=True)
class Hub:
    """One charging hub: a three-phase generator at ``bus`` with P and Q limits.

    ``p_max_kw`` bounds |P| (discharge into and charge from the grid), ``q_max_kvar`` bounds
    |Q| (injection and absorption). The paper's hubs are 500 kW / 400 kvar.
    """

    bus: str
    p_max_kw: float = DEFAULT_P_MAX_KW
    q_max_kvar: float = DEFAULT_Q_MAX_KVAR

    def __post_init__(self) -> None:
        for field, value in (("p_max_kw", self.p_max_kw), ("q_max_kvar", self.q_max_kvar)):
            if not (value > 0 and value < 1e6):
                raise ConfigError(f"hub {self.bus}: {field} {value} must be in (0, 1e6)")


def parse_hub_buses(text: str | Sequence[str]) -> tuple[str, ...]:
    """Split ``"890,844"`` into bus names; reject empty, malformed and duplicated entries."""
    items = text.split(",") if isinstance(text, str) else list(text)
    for item in items:
        if not isinstance(item, str):
            raise ConfigError(f"hub list {text!r} has {item!r}, not a bus name; use e.g. 890,844")
    buses = tuple(item.strip().lower() for item in items)
    if not buses or any(not b for b in buses):
        raise ConfigError(f"hub list {text!r} has an empty entry; use e.g. 890,844,832")
    for bus in buses:
        if not _BUS_NAME.match(bus):
            raise ConfigError(f"hub bus {bus!r} is not a bus name (letters, digits, _ or -)")
    seen: set[str] = set()
    for bus in buses:
        if bus in seen:
            raise ConfigError(f"hub bus {bus!r} is listed twice in {text!r}; list each bus once")
        seen.add(bus)
    return buses


def parse_hub_spec(text: str) -> tuple[str, ...]:
    """A hub list (``890,844``) or a siting request (``auto:N``, kept as one entry)."""
    from v2gctl.siting import auto_hub_count

    count = auto_hub_count(text)
    return (f"auto:{count}",) if count is not None else parse_hub_buses(text)


def make_hubs(
    buses: Sequence[str],
    valid_buses: Sequence[str],
    *,
    p_max_kw: float = DEFAULT_P_MAX_KW,
    q_max_kvar: float = DEFAULT_Q_MAX_KVAR,
) -> tuple[Hub, ...]:
    """Hubs at ``buses``, each checked against the feeder's three-phase buses."""
    valid = set(valid_buses)
    for bus in buses:
        if bus not in valid:
            raise ConfigError(
                f"hub bus {bus!r} is not a three-phase bus of this feeder; valid buses: "
                + ", ".join(sorted(valid))
            )
    return tuple(Hub(bus, p_max_kw, q_max_kvar) for bus in buses)


def connect_hubs(
    engine: FeederEngine,
    hubs: str | Sequence[str],
    *,
    p_max_kw: float = DEFAULT_P_MAX_KW,
    q_max_kvar: float = DEFAULT_Q_MAX_KVAR,
    vminpu: float,
) -> tuple[Hub, ...]:
    """Parse and check a hub list against the engine's three-phase buses and add the hubs'
    generators (OpenDSS voltage model ``vminpu``) to it."""
    from v2gctl.engine import HubModel

    buses = parse_hub_buses(hubs)
    made = make_hubs(buses, engine.three_phase_buses(), p_max_kw=p_max_kw, q_max_kvar=q_max_kvar)
    engine.add_hubs(buses, HubModel(vminpu=vminpu))
    return made
