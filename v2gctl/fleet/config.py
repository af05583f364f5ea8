"""The fleet file: a TOML description of the EVs behind every hub, validated once on load.

Every field has a default (``fleets/default.toml`` ships them, ``fleets/README.md`` explains
them), a unit and an allowed range; an error names the file, the field and that range.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from v2gctl.config_files import read_toml
from v2gctl.errors import ConfigError
from v2gctl.resources import resolve_data_file

REACTIVE_MODES = ("battery", "inverter")


@dataclass(frozen=True)
class FleetConfig:
    """Per-hub fleet parameters (every hub gets the same fleet; its EVs differ by the seed)."""

    # [fleet]
    #: EVs that belong to each hub (plugged in or away).
    evs_per_hub: int = 160
    #: Battery-side power an EV uses while away from the hub in the V2G window, kW.
    driving_kw: float = 8.0
    #: Driving never takes an EV below this SOC (it comes back with at least this).
    soc_floor: float = 0.05
    # [battery]
    #: Nominal (new) energy capacity, kWh.
    capacity_kwh: float = 75.0
    #: Initial SOC is drawn uniformly from this range.
    soc_initial_min: float = 0.2
    soc_initial_max: float = 0.9
    #: Initial SOH is drawn uniformly from this range (equal ends: every EV the same).
    soh_initial_min: float = 0.95
    soh_initial_max: float = 0.95
    #: V2G keeps SOC inside [soc_min, soc_max] (soc_min is the driving reserve).
    soc_min: float = 0.2
    soc_max: float = 0.95
    #: Current limit as a C-rate of the present (SOH-scaled) capacity, 1/h.
    c_rate: float = 0.5
    #: Grid-to-battery and battery-to-grid efficiency of the EV charger (the paper's eta_inv).
    charge_efficiency: float = 0.96
    discharge_efficiency: float = 0.96
    #: Pack: cells in series, cell terminal voltage limits (V), pack resistance (ohm).
    cells_series: int = 96
    cell_v_min: float = 3.30
    cell_v_max: float = 4.20
    resistance_ohm: float = 0.10
    #: Cell open-circuit voltage OCV = ocv_a + ocv_b * SOC (V), Schmalstieg et al. (2014).
    ocv_a: float = 3.3324
    ocv_b: float = 0.8263
    # [ageing]
    #: Cell temperature, deg C (calendar ageing).
    temperature_c: float = 25.0
    #: Share of the initial capacity loss (1 - SOH) attributed to calendar ageing.
    calendar_share: float = 0.5
    # [hub]
    #: Where a hub's reactive power comes from: ``battery`` (the paper: S_req / eta is drawn
    #: from the batteries) or ``inverter`` (vars from the converter; the batteries supply P).
    reactive_power: str = "battery"

    @property
    def capacity_ah(self) -> float:
        """Nominal pack charge capacity, Ah, so that a new pack stores ``capacity_kwh``."""
        return self.capacity_kwh * 1000.0 / (self.cells_series * (self.ocv_a + self.ocv_b / 2))


#: (section, field, low, high, inclusive-low). Ranges are closed unless ``inclusive-low`` False.
_SPEC: tuple[tuple[str, str, float, float, bool], ...] = (
    ("fleet", "evs_per_hub", 1, 100_000, True),
    ("fleet", "driving_kw", 0.0, 500.0, True),
    ("fleet", "soc_floor", 0.0, 1.0, True),
    ("battery", "capacity_kwh", 0.0, 10_000.0, False),
    ("battery", "soc_initial_min", 0.0, 1.0, True),
    ("battery", "soc_initial_max", 0.0, 1.0, True),
    ("battery", "soh_initial_min", 0.0, 1.0, False),
    ("battery", "soh_initial_max", 0.0, 1.0, False),
    ("battery", "soc_min", 0.0, 1.0, True),
    ("battery", "soc_max", 0.0, 1.0, True),
    ("battery", "c_rate", 0.0, 10.0, False),
    ("battery", "charge_efficiency", 0.0, 1.0, False),
    ("battery", "discharge_efficiency", 0.0, 1.0, False),
    ("battery", "cells_series", 1, 1000, True),
    ("battery", "cell_v_min", 0.0, 10.0, False),
    ("battery", "cell_v_max", 0.0, 10.0, False),
    ("battery", "resistance_ohm", 0.0, 100.0, False),
    ("battery", "ocv_a", 0.0, 10.0, False),
    ("battery", "ocv_b", 0.0, 10.0, True),
    ("ageing", "temperature_c", -40.0, 80.0, True),
    ("ageing", "calendar_share", 0.0, 1.0, True),
)
_SECTIONS = ("fleet", "battery", "ageing", "hub")
_INTS = {"evs_per_hub", "cells_series"}


def load_fleet(name_or_path: str | Path) -> FleetConfig:
    """Read and validate a fleet: a shipped name (``default``) or a TOML path."""
    path = resolve_data_file("fleets", name_or_path, ".toml")
    return parse_fleet(read_toml(path, "fleet"), source=str(path))


def parse_fleet(data: dict[str, Any], *, source: str = "<fleet>") -> FleetConfig:
    """Validate parsed TOML; every error names the file, the field and what is allowed."""
    known = {f.name for f in fields(FleetConfig)}
    where = {name: sec for sec, name, *_ in _SPEC} | {"reactive_power": "hub"}
    values: dict[str, Any] = {}
    for section, table in data.items():
        if section not in _SECTIONS or not isinstance(table, dict):
            raise ConfigError(
                f"fleet {source}: unknown section [{section}]; valid: {', '.join(_SECTIONS)}"
            )
        for key, value in table.items():
            if key not in known or where[key] != section:
                valid = ", ".join(k for k, s in where.items() if s == section)
                raise ConfigError(f"fleet {source}: unknown field {section}.{key}; valid: {valid}")
            values[key] = value
    for section, key, low, high, closed in _SPEC:
        if key in values:
            values[key] = _number(source, section, key, values[key], low, high, closed)
    mode = values.get("reactive_power", FleetConfig.reactive_power)
    if mode not in REACTIVE_MODES:
        raise ConfigError(
            f"fleet {source}: hub.reactive_power {mode!r} is not valid; "
            f"valid: {', '.join(REACTIVE_MODES)}"
        )
    cfg = FleetConfig(**values)
    _check_order(cfg, source)
    return cfg


def _number(
    source: str, section: str, key: str, value: Any, low: float, high: float, closed: bool
) -> float | int:
    name = f"{section}.{key}"
    bracket = "[" if closed else "("
    allowed = f"{bracket}{low:g}, {high:g}]"
    is_number = isinstance(value, int | float) and not isinstance(value, bool)
    if key in _INTS and not (isinstance(value, int) and not isinstance(value, bool)):
        raise ConfigError(f"fleet {source}: {name} = {value!r} must be an integer in {allowed}")
    if not is_number or not (low <= value <= high) or (not closed and value == low):
        raise ConfigError(f"fleet {source}: {name} = {value!r} must be a number in {allowed}")
    return int(value) if key in _INTS else float(value)


def _check_order(cfg: FleetConfig, source: str) -> None:
    """Ranges whose ends depend on each other."""
    pairs = (
        ("battery", "soc_initial_min", "battery", "soc_initial_max"),
        ("battery", "soh_initial_min", "battery", "soh_initial_max"),
        ("battery", "soc_min", "battery", "soc_max"),
        ("fleet", "soc_floor", "battery", "soc_min"),
        ("battery", "cell_v_min", "battery", "cell_v_max"),
    )
    for lo_sec, lo_key, hi_sec, hi_key in pairs:
        lo, hi = getattr(cfg, lo_key), getattr(cfg, hi_key)
        lo_name, hi_name = f"{lo_sec}.{lo_key}", f"{hi_sec}.{hi_key}"
        if lo > hi:
            raise ConfigError(
                f"fleet {source}: {lo_name} = {lo:g} must not exceed {hi_name} = {hi:g}"
            )
    v_lo = cfg.ocv_a
    v_hi = cfg.ocv_a + cfg.ocv_b
    if not cfg.cell_v_min < v_hi or not cfg.cell_v_max > v_lo:
        raise ConfigError(
            f"fleet {source}: cell voltage limits [{cfg.cell_v_min:g}, {cfg.cell_v_max:g}] V "
            f"leave no usable window on the OCV curve {v_lo:g}-{v_hi:g} V"
        )
