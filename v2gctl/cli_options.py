"""Options shared by several commands, so that each is spelled and documented once."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import click

from v2gctl.errors import ConfigError

FORMATS = ("table", "json", "csv")
#: As :data:`v2gctl.metrics.METRIC_NODES` (not imported: numpy stays out of CLI start-up).
METRIC_NODES = ("all", "primary")


def parse_options(pairs: tuple[str, ...]) -> dict[str, str]:
    options: dict[str, str] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--option {pair!r} is not KEY=VALUE")
        options[key.strip()] = value.strip()
    return options


def scenario_options(func: Callable[..., Any]) -> Callable[..., Any]:
    """The options that define a scenario, shared by simulate, compare and sweep."""
    options = [
        click.option(
            "--profile",
            default="mild",
            show_default=True,
            help="Day profile: a shipped name (mild, aggressive) or a CSV path.",
        ),
        click.option(
            "--hubs",
            default="890",
            show_default=True,
            help="Comma-separated hub buses, e.g. 890,844,832,830,860, or auto:N to site N hubs "
            "on three-phase primary buses (greedy on the day's violation hours with local droop).",
        ),
        click.option(
            "--feeder",
            default="ieee34",
            show_default=True,
            help="Shipped feeder (ieee34, ieee34mod2) or an OpenDSS master file path.",
        ),
        click.option(
            "--p-max", type=float, default=500.0, show_default=True, help="Hub rating, kW."
        ),
        click.option(
            "--q-max", type=float, default=400.0, show_default=True, help="Hub rating, kvar."
        ),
        click.option(
            "--hub-vminpu",
            type=float,
            default=0.9,
            show_default=True,
            help="Below this bus voltage (pu) OpenDSS models a hub as a constant impedance.",
        ),
        click.option(
            "--regulators/--no-regulators",
            default=False,
            show_default=True,
            help="Keep the feeder's voltage regulators active (the paper holds taps at neutral).",
        ),
        click.option(
            "--ev-constraints/--no-ev-constraints",
            default=True,
            show_default=True,
            help="Limit hubs by their EV fleet (SOC, SOH, availability) or by rating only.",
        ),
        click.option(
            "--fleet",
            default="default",
            show_default=True,
            help="Fleet file: a shipped name or a TOML path.",
        ),
        click.option(
            "--load-noise",
            type=float,
            default=0.0,
            show_default=True,
            help="Forecast error of the hourly load multiplier, a relative standard deviation "
            "in [0, 1): the day run is drawn around the profile (the forecast).",
        ),
        click.option(
            "--participation-noise",
            type=float,
            default=0.0,
            show_default=True,
            help="Forecast error of the fleet's hourly participation, likewise.",
        ),
        click.option(
            "--seed",
            type=click.IntRange(min=0),
            default=0,
            show_default=True,
            help="Random seed: the same seed gives byte-identical result files.",
        ),
    ]
    for option in reversed(options):
        func = option(func)
    return func


def day_options(func: Callable[..., Any]) -> Callable[..., Any]:
    """--load-scale and --metric-nodes: simulate and compare (sweep has its own load axis)."""
    options = [
        click.option(
            "--load-scale",
            type=float,
            default=1.0,
            show_default=True,
            help="Multiply the profile's load multipliers, in (0, 10]: fits a shipped day to a "
            "feeder of another nominal load (ieee8500: 0.4).",
        ),
        metric_nodes_option,
    ]
    for option in reversed(options):
        func = option(func)
    return func


#: --metric-nodes, shared by simulate, compare and sweep.
metric_nodes_option = click.option(
    "--metric-nodes",
    type=click.Choice(METRIC_NODES),
    default="all",
    show_default=True,
    help="Nodes every summary figure is taken over: all (the paper's) or primary "
    "(base >= 1 kV; leaves out low-voltage secondaries).",
)


def build_scenario(kw: dict[str, Any]) -> Any:
    from v2gctl.hubs import parse_hub_spec
    from v2gctl.simulation import Scenario
    from v2gctl.uncertainty import check_noise

    return Scenario(
        feeder=kw.pop("feeder"),
        profile=kw.pop("profile"),
        hubs=parse_hub_spec(kw.pop("hubs")),
        p_max_kw=kw.pop("p_max"),
        q_max_kvar=kw.pop("q_max"),
        hub_vminpu=kw.pop("hub_vminpu"),
        regulators=kw.pop("regulators"),
        ev_constraints=kw.pop("ev_constraints"),
        fleet=kw.pop("fleet"),
        seed=kw.pop("seed"),
        load_scale=kw.pop("load_scale", 1.0),
        metric_nodes=kw.pop("metric_nodes", "all"),
        load_noise=check_noise("--load-noise", kw.pop("load_noise")),
        participation_noise=check_noise("--participation-noise", kw.pop("participation_noise")),
    )


def output_help(what: str, default: str) -> str:
    """An --output help text whose default folder stays on one line: click would otherwise
    break ``v2gctl-runs/...`` after the hyphen (``\\b`` marks lines click keeps as they are,
    so ``what`` must be short)."""
    return f"\b\n{what}\n(default: {default})"


def common_options(func: Callable[..., Any]) -> Callable[..., Any]:
    """--format, --debug: shared by every command that prints results."""

    @click.option(
        "--format",
        "fmt",
        type=click.Choice(FORMATS),
        default="table",
        show_default=True,
        help="table for people; json or csv for scripts (to stdout).",
    )
    @click.option("--debug", is_flag=True, help="Show the Python traceback on errors.")
    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        kwargs.pop("debug", None)
        return func(*args, **kwargs)

    return wrapper


def collapse_message(result: Any) -> str | None:
    """The warning for ``result`` (a DayResult) if a node fell below 0.5 pu, else ``None``."""
    if not result.summary.get("collapse_hours"):
        return None
    from v2gctl.metrics import collapse_warning

    lam = result.columns["load_multiplier"][:: len(result.scenario.hubs)]
    return collapse_warning(result.voltage_matrix, result.node_names, lam)


def warn_if_collapsed(*labelled: tuple[str, str | None], noun: str = "runs") -> None:
    """On stderr, each distinct :func:`collapse_message` once, naming the runs that share it
    (:func:`v2gctl.metrics.collapse_notices`)."""
    from v2gctl.metrics import collapse_notices

    for notice in collapse_notices(labelled, noun):
        click.echo(f"v2gctl: warning: {notice}", err=True)
