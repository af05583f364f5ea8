"""The sweep grid: axes (profiles x hub sets x controllers x EV on/off x seeds x load scale x
fleet size) plus the scenario fields every task shares, from command-line options or a TOML file.

An ``auto:N`` hub set is sited once per (profile, load scale) before any task runs
(:meth:`SweepGrid.sitings`); its tasks get the chosen buses, and ``hub_siting = "auto:N"``.

Parsed and validated once, before any task runs; every error names where the value came from
(the option, or the file and field) and what is allowed. A TOML grid looks like::

    [grid]
    profiles = ["mild", "aggressive"]
    hubs = ["890", "890,844,832,830,860", "auto:5"]   # auto:N: sited (v2gctl.siting)
    controllers = ["none", "droop"]
    ev_constraints = [true, false]     # or "on,off"
    seeds = "0-9"                      # or [0, 1, 2]
    load_scale = [0.9, 1.0, 1.1]
    fleet_size = [10, 20]              # EVs per hub (EV-constrained tasks only)

    [scenario]                         # shared by every task
    feeder = "ieee34"
    fleet = "default"
    metric_nodes = "all"               # or "primary" (nodes with base >= 1 kV)

    [options.droop]                    # controller options (KEY = VALUE)
    curve = "ieee1547-b"
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from v2gctl.config_files import read_toml
from v2gctl.errors import ConfigError
from v2gctl.hubs import DEFAULT_P_MAX_KW, DEFAULT_Q_MAX_KVAR
from v2gctl.resources import user_path

#: The grid's axes, in the order of the ``[grid]`` table and of ``--help``.
AXES = ("profiles", "hubs", "controllers", "ev_constraints", "seeds", "load_scale", "fleet_size")
#: Scenario fields shared by every task (``[scenario]``), with their defaults.
FIXED: dict[str, Any] = {
    "feeder": "ieee34",
    "p_max_kw": DEFAULT_P_MAX_KW,
    "q_max_kvar": DEFAULT_Q_MAX_KVAR,
    "hub_vminpu": 0.9,
    "regulators": False,
    "fleet": "default",
    "load_noise": 0.0,
    "participation_noise": 0.0,
    "metric_nodes": "all",
}
#: Shared fields that take one of a few words.
_FIXED_CHOICES = {"metric_nodes": ("all", "primary")}  # as v2gctl.metrics.METRIC_NODES
SECTIONS = ("grid", "scenario", "options")
#: Fleet sizes (EVs per hub) accepted, as in the fleet file's ``fleet.evs_per_hub``.
FLEET_SIZE_RANGE = (1, 100_000)
_SWITCH = {"on": True, "true": True, "yes": True, "off": False, "false": False, "no": False}
_PATH_FIELDS = ("profiles", "feeder", "fleet")


@dataclass
class SweepGrid:
    """What a sweep runs: the product of the axes, each task sharing ``fixed``."""

    profiles: tuple[str, ...] = ("mild",)
    hubs: tuple[tuple[str, ...], ...] = (("890",),)
    controllers: tuple[str, ...] = ("none",)
    ev_constraints: tuple[bool, ...] = (True,)
    seeds: tuple[int, ...] = (0,)
    load_scale: tuple[float, ...] = (1.0,)
    #: EVs per hub; ``None`` keeps the fleet file's ``evs_per_hub``.
    fleet_size: tuple[int | None, ...] = (None,)
    fixed: dict[str, Any] = field(default_factory=lambda: dict(FIXED))
    #: Controller name -> its ``KEY=VALUE`` options.
    options: dict[str, dict[str, str]] = field(default_factory=dict)
    #: Where the grid came from, for messages (``command line`` or ``grid FILE``).
    source: str = "command line"
    #: (profile, auto:N hub set, load scale) -> its Siting, filled by :meth:`sitings`.
    _sited: dict[tuple[str, tuple[str, ...], float], Any] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )

    def sitings(self) -> dict[tuple[str, tuple[str, ...], float], Any]:
        """Site every ``auto:N`` hub set once per (profile, load scale), on first call.

        The siting depends on the day's hourly load multipliers (profile times scale) and the
        shared fields (feeder, ratings, metric nodes), never on the seed, the controller or the
        fleet, so every task of one (profile, hub set, scale) gets the same buses.
        """
        from v2gctl.simulation import Scenario, site_scenario_hubs
        from v2gctl.siting import auto_hub_count

        for profile, hubs, scale in itertools.product(self.profiles, self.hubs, self.load_scale):
            key = (profile, hubs, scale)
            if key in self._sited or auto_hub_count(hubs) is None:
                continue
            scenario = Scenario(profile=profile, hubs=hubs, load_scale=scale, **self.fixed)
            try:
                self._sited[key] = site_scenario_hubs(scenario)[1]
            except ConfigError as exc:
                raise ConfigError(f"{self.source}: hubs: {exc}") from None
        return self._sited

    def tasks(self) -> list[Any]:
        """Every task of the grid, without duplicates, controllers and seeds innermost.

        Tasks that share a scenario up to the seed are adjacent, so a worker's cached
        simulator serves them in turn. Without EV constraints the fleet size is irrelevant:
        those tasks are generated once, with ``fleet_size`` ``None``.
        """
        from v2gctl.simulation import Scenario
        from v2gctl.sweep.tasks import SweepTask

        axes = (self.profiles, self.hubs, self.load_scale, self.ev_constraints, self.fleet_size)
        size = len(self.seeds) * len(self.controllers)
        for axis in axes:
            size *= len(axis)
        if size > MAX_TASKS:
            raise ConfigError(
                f"{self.source}: the grid has {size} combinations, more than {MAX_TASKS}; "
                "split it into several sweeps"
            )
        sitings = self.sitings()
        tasks: dict[str, SweepTask] = {}
        for profile, hubs, scale, ev, size, seed, name in itertools.product(
            self.profiles,
            self.hubs,
            self.load_scale,
            self.ev_constraints,
            self.fleet_size,
            self.seeds,
            self.controllers,
        ):
            scenario = Scenario(
                profile=profile, hubs=hubs, ev_constraints=ev, seed=seed, load_scale=scale,
                **self.fixed,
            )  # fmt: skip
            siting = sitings.get((profile, hubs, scale))
            if siting is not None:
                scenario = dataclasses.replace(scenario, hubs=siting.buses, hub_siting=hubs[0])
            options = tuple(sorted(self.options.get(name, {}).items()))
            task = SweepTask(scenario, name, options, size if ev else None)
            tasks.setdefault(task.task_id, task)
        return list(tasks.values())

    def as_dict(self) -> dict[str, Any]:
        """The grid as ``sweep.json`` records it (and as a TOML grid would spell it)."""
        return {
            "grid": {
                "profiles": list(self.profiles),
                "hubs": [",".join(h) for h in self.hubs],
                "controllers": list(self.controllers),
                "ev_constraints": list(self.ev_constraints),
                "seeds": list(self.seeds),
                "load_scale": list(self.load_scale),
                "fleet_size": [s for s in self.fleet_size if s is not None],
            },
            "scenario": dict(self.fixed),
            "options": {k: dict(v) for k, v in self.options.items()},
            **({"sitings": self._siting_records()} if self._sited else {}),
        }

    def _siting_records(self) -> list[dict[str, Any]]:
        """``sweep.json``'s record of each siting: what was asked, what was chosen, and how."""
        return [
            {
                "profile": profile,
                "load_scale": scale,
                "hubs": hubs[0],
                "buses": list(siting.buses),
                "candidates": siting.candidates,
                "min_distance": siting.min_distance,
                "peak_load_multiplier": siting.peak_load_multiplier,
            }
            for (profile, hubs, scale), siting in self._sited.items()
        ]


# -- parsing one axis ---------------------------------------------------------------------------
def _fail(where: str, value: object, valid: str) -> ConfigError:
    return ConfigError(f"{where} = {value!r} is not valid; {valid}")


def _items(where: str, value: object) -> list[Any]:
    """A list from a TOML array or a comma-separated string (``"a,b"``)."""
    if isinstance(value, str):
        items: list[Any] = [v.strip() for v in value.split(",")]
    elif isinstance(value, list):
        items = [v.strip() if isinstance(v, str) else v for v in value]
    else:
        raise _fail(where, value, "give a list or a comma-separated string")
    if not items or any(v == "" for v in items):
        raise _fail(where, value, "give at least one value and no empty entries")
    return items


def parse_names(where: str, value: object) -> tuple[str, ...]:
    """Names (profiles, controllers): non-empty strings, duplicates dropped."""
    items = _items(where, value)
    if not all(isinstance(v, str) for v in items):
        raise _fail(where, value, "every entry must be a string")
    return tuple(dict.fromkeys(items))


def parse_hub_sets(where: str, value: object) -> tuple[tuple[str, ...], ...]:
    """Hub sets: each ``"890,844"``, ``"auto:N"`` or a list of buses; a string is one set."""
    from v2gctl.hubs import parse_hub_buses, parse_hub_spec

    sets = [value] if isinstance(value, str) else value
    if not isinstance(sets, list | tuple) or not sets:
        raise _fail(where, value, 'give hub sets such as ["890", "890,844,832,830,860"]')
    out = []
    for item in sets:
        if not isinstance(item, str | list | tuple):
            raise _fail(where, value, 'each hub set is a string such as "890,844"')
        try:
            out.append(parse_hub_spec(item) if isinstance(item, str) else parse_hub_buses(item))
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}") from None
    return tuple(dict.fromkeys(out))


def parse_switches(where: str, value: object) -> tuple[bool, ...]:
    """EV constraints on/off: ``on,off`` or TOML booleans."""
    valid = "use on, off (or true, false)"
    out = []
    for item in _items(where, value):
        if isinstance(item, bool):
            out.append(item)
        elif isinstance(item, str) and item.lower() in _SWITCH:
            out.append(_SWITCH[item.lower()])
        else:
            raise _fail(where, item, valid)
    return tuple(dict.fromkeys(out))


#: Upper bounds that keep a typo (``0-1000000``) from hanging the task-list build.
MAX_SEEDS = 10_000
MAX_TASKS = 100_000


def parse_seeds(where: str, value: object) -> tuple[int, ...]:
    """Seeds: ``0-9``, ``0,3,7``, ``0-4,10`` or a list of integers (each >= 0)."""
    valid = f"give non-negative integers or ranges such as 0-9 or 0-4,10 (at most {MAX_SEEDS})"
    out: list[int] = []
    for item in _items(where, value):
        if isinstance(item, bool):
            raise _fail(where, item, valid)
        if isinstance(item, int):
            lo = hi = item
        elif isinstance(item, str):
            lo_text, dash, hi_text = item.partition("-")
            try:
                lo = int(lo_text)
                hi = int(hi_text) if dash else lo
            except ValueError:
                raise _fail(where, item, valid) from None
        else:
            raise _fail(where, item, valid)
        if lo < 0 or hi < lo or len(out) + hi - lo + 1 > MAX_SEEDS:
            raise _fail(where, item, valid)
        out.extend(range(lo, hi + 1))
    return tuple(dict.fromkeys(out))


def parse_load_scales(where: str, value: object) -> tuple[float, ...]:
    """Load scales (every hour's λ times this): numbers in (0, 10]."""
    return _numbers(where, value, float, 0.0, 10.0, "numbers in (0, 10]")


def parse_fleet_sizes(where: str, value: object) -> tuple[int | None, ...]:
    """Fleet sizes (EVs per hub): integers in [1, 100000]."""
    lo, hi = FLEET_SIZE_RANGE
    return _numbers(where, value, int, lo - 1, hi, f"integers in [{lo}, {hi}]")


def _numbers(
    where: str, value: object, kind: Callable[[Any], Any], lo: float, hi: float, valid: str
) -> tuple[Any, ...]:
    out = []
    for item in _items(where, value):
        try:
            if isinstance(item, bool) or (kind is int and isinstance(item, float)):
                raise ValueError
            number = kind(item)
        except (TypeError, ValueError):
            raise _fail(where, item, f"give {valid}") from None
        if not lo < number <= hi:
            raise _fail(where, item, f"give {valid}")
        out.append(number)
    return tuple(dict.fromkeys(out))


_AXIS_PARSERS: dict[str, Callable[[str, object], tuple[Any, ...]]] = {
    "profiles": parse_names,
    "hubs": parse_hub_sets,
    "controllers": parse_names,
    "ev_constraints": parse_switches,
    "seeds": parse_seeds,
    "load_scale": parse_load_scales,
    "fleet_size": parse_fleet_sizes,
}


# -- the fixed scenario fields and controller options ---------------------------------------------
def _fixed_value(where: str, key: str, value: object) -> Any:
    default = FIXED[key]
    if key in ("load_noise", "participation_noise"):
        from v2gctl.uncertainty import check_noise

        if isinstance(value, bool) or not isinstance(value, int | float):
            raise _fail(where, value, "give a number in [0, 1)")
        return check_noise(where, value)
    if key in _FIXED_CHOICES:
        choices = _FIXED_CHOICES[key]
        if value not in choices:
            raise _fail(where, value, f"use one of {', '.join(choices)}")
        return value
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise _fail(where, value, "use true or false")
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, int | float) or value <= 0:
            raise _fail(where, value, "give a positive number")
        return float(value)
    if not isinstance(value, str) or not value.strip():
        raise _fail(where, value, "give a shipped name or a file path")
    return value.strip()


def parse_option_pairs(pairs: Iterable[str]) -> dict[str, dict[str, str]]:
    """``--option CONTROLLER.KEY=VALUE`` (repeatable) as controller -> {key: value}."""
    out: dict[str, dict[str, str]] = {}
    for pair in pairs:
        target, sep, value = pair.partition("=")
        controller, dot, key = target.strip().rpartition(".")
        if not sep or not dot or not controller or not key:
            raise ConfigError(
                f"--option {pair!r} is not CONTROLLER.KEY=VALUE (e.g. droop.curve=ieee1547-b)"
            )
        out.setdefault(controller, {})[key] = value.strip()
    return out


def _options_table(where: str, table: object) -> dict[str, dict[str, str]]:
    if not isinstance(table, dict):
        raise _fail(where, table, "give [options.CONTROLLER] tables of KEY = VALUE")
    out = {}
    for name, opts in table.items():
        if not isinstance(opts, dict) or any(isinstance(v, dict | list) for v in opts.values()):
            raise _fail(f"{where}.{name}", opts, "give KEY = VALUE pairs (strings or numbers)")
        out[name] = {k: str(v).lower() if isinstance(v, bool) else str(v) for k, v in opts.items()}
    return out


# -- building a grid ----------------------------------------------------------------------------
def load_grid(path: str | Path) -> SweepGrid:
    """Read and validate a TOML grid; relative data paths are taken from the file's folder."""
    path = user_path(path)
    return parse_grid(read_toml(path, "grid"), source=f"grid {path}", base=path.parent)


def parse_grid(data: Mapping[str, Any], *, source: str, base: Path | None = None) -> SweepGrid:
    """A grid from parsed TOML; unknown sections and fields are refused with the valid ones."""
    grid = SweepGrid(source=source)
    for section, table in data.items():
        if section not in SECTIONS or not isinstance(table, dict):
            raise ConfigError(
                f"{source}: unknown section [{section}]; valid: {', '.join(SECTIONS)}"
            )
    for key, value in data.get("grid", {}).items():
        if key not in AXES:
            raise ConfigError(f"{source}: unknown field grid.{key}; valid: {', '.join(AXES)}")
        value = _relative(key, value, base)
        setattr(grid, key, _AXIS_PARSERS[key](f"{source}: grid.{key}", value))
    for key, value in data.get("scenario", {}).items():
        if key not in FIXED:
            raise ConfigError(f"{source}: unknown field scenario.{key}; valid: {', '.join(FIXED)}")
        value = _relative(key, value, base)
        grid.fixed[key] = _fixed_value(f"{source}: scenario.{key}", key, value)
    if "options" in data:
        grid.options = _options_table(f"{source}: options", data["options"])
    return grid


def _relative(key: str, value: Any, base: Path | None) -> Any:
    """A data path written relative to the grid file, made usable from any folder."""
    if base is None or key not in _PATH_FIELDS:
        return value

    def fix(item: Any) -> Any:
        if isinstance(item, str) and "/" in item and not Path(item).is_absolute():
            candidate = base / item
            if candidate.exists():
                return str(candidate)
        return item

    return [fix(v) for v in value] if isinstance(value, list) else fix(value)


def with_overrides(
    grid: SweepGrid,
    axes: Mapping[str, object],
    fixed: Mapping[str, Any],
    options: Mapping[str, Mapping[str, str]],
) -> SweepGrid:
    """``grid`` with the axes, shared fields and options given on the command line on top."""
    grid = dataclasses.replace(grid, fixed=dict(grid.fixed), options=dict(grid.options))
    for key, value in axes.items():
        if value is not None:
            flag = "--" + key.replace("_", "-")
            setattr(grid, key, _AXIS_PARSERS[key](f"command line: {flag}", value))
    grid.fixed.update(fixed)
    for name, opts in options.items():
        grid.options[name] = {**grid.options.get(name, {}), **opts}
    return grid


def validate_grid(grid: SweepGrid) -> None:
    """Check what every task needs before any runs: profiles, hub buses, controllers, fleet.

    A typo then fails the whole sweep at once, with the valid choices, instead of failing
    every task one by one.
    """
    from v2gctl.comparison import check_names
    from v2gctl.engine import FeederEngine
    from v2gctl.hubs import make_hubs
    from v2gctl.profiles import load_profile
    from v2gctl.resources import resolve_feeder
    from v2gctl.siting import auto_hub_count

    where = grid.source
    for key in ("load_noise", "participation_noise"):
        grid.fixed[key] = _fixed_value(f"{where}: --{key.replace('_', '-')}", key, grid.fixed[key])
    for name in grid.profiles:
        _checked(where, "profiles", load_profile, name)
    feeder = _checked(where, "feeder", resolve_feeder, grid.fixed["feeder"])
    valid = FeederEngine(feeder).three_phase_buses()
    for hubs in grid.hubs:
        if auto_hub_count(hubs) is None:  # auto:N is checked when sited
            _checked(where, "hubs", make_hubs, hubs, valid, p_max_kw=grid.fixed["p_max_kw"])
    _checked(where, "controllers", check_names, list(grid.controllers))
    if any(grid.ev_constraints):
        from v2gctl.fleet import load_fleet

        _checked(where, "fleet", load_fleet, grid.fixed["fleet"])
    unused = sorted(set(grid.options) - set(grid.controllers))
    if unused:
        raise ConfigError(
            f"{where}: options given for {', '.join(unused)}, which the grid does not run; "
            f"controllers: {', '.join(grid.controllers)}"
        )
    for name, options in grid.options.items():
        _check_options(grid, name, options)


def _check_options(grid: SweepGrid, name: str, options: dict[str, str]) -> None:
    """Build the controller with its options: a bad option fails the sweep before it starts.

    The options count as valid when the controller builds on one of the grid's hub sets (a
    policy trained for one hub set fails the other's tasks one by one, as any task can fail).
    """
    from v2gctl.simulation import DaySimulator, Scenario

    first: ConfigError | None = None
    profile, scale = grid.profiles[0], grid.load_scale[0]
    for hubs in grid.hubs:
        siting = grid.sitings().get((profile, hubs, scale))
        buses = hubs if siting is None else siting.buses
        scenario = Scenario(profile=profile, hubs=buses, ev_constraints=False, **grid.fixed)
        try:
            DaySimulator(scenario).make_controller(name, options)
            return
        except ConfigError as exc:
            first = first or exc
    if first is not None:
        raise ConfigError(f"{grid.source}: options of {name}: {first}")


def _checked(where: str, what: str, check: Callable[..., Any], *args: Any, **kw: Any) -> Any:
    try:
        return check(*args, **kw)
    except ConfigError as exc:
        raise ConfigError(f"{where}: {what}: {exc}") from None
