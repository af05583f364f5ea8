"""`v2gctl simulate`: one 24-hour day with one controller."""

from __future__ import annotations

import json
from typing import Any

import click

from v2gctl.cli_options import (
    build_scenario,
    collapse_message,
    common_options,
    day_options,
    output_help,
    parse_options,
    scenario_options,
    warn_if_collapsed,
)
from v2gctl.multiday import MAX_DAYS


@click.command()
@scenario_options
@day_options
@click.option(
    "--controller",
    default="none",
    show_default=True,
    help="Registered controller name (see `v2gctl controllers`) or package.module:Class.",
)
@click.option(
    "--option",
    "controller_options",
    multiple=True,
    metavar="KEY=VALUE",
    help="Controller option, repeatable (e.g. --option curve=ieee1547-b).",
)
@click.option(
    "--days",
    type=click.IntRange(1, MAX_DAYS),
    default=1,
    show_default=True,
    help="Consecutive days on one fleet: SOH carries over and every EV recharges overnight to "
    "its first morning's SOC. Writes days.csv (a row per day); the other files are the last day.",
)
@click.option("--output", type=click.Path(), help=output_help("Output folder.", "v2gctl-runs/..."))
@click.option("--force", is_flag=True, help="Overwrite a non-empty --output folder.")
@common_options
def simulate(
    controller: str,
    controller_options: tuple[str, ...],
    days: int,
    output: str | None,
    force: bool,
    fmt: str,
    **kw: Any,
) -> None:
    """Simulate one 24-hour day (or --days N in a row) and write the hourly results."""
    from v2gctl import tables
    from v2gctl.outputs import default_folder, staged_output
    from v2gctl.run_files import write_day
    from v2gctl.simulation import DaySimulator

    scenario = build_scenario(kw)
    options = parse_options(controller_options)
    sim = DaySimulator(scenario)
    if sim.siting is not None:
        click.echo(f"v2gctl: {sim.siting.describe()}", err=True)
    ctrl = sim.make_controller(controller, options)
    default = default_folder(
        "simulate",
        (
            controller,
            scenario.profile.split("/")[-1],
            "-".join(scenario.hubs),
            "ev" if scenario.ev_constraints else "noev",
            *([f"{days}d"] if days > 1 else []),
        ),
        {"scenario": scenario.as_dict(), "controller": controller, "options": options}
        | {"days": days},
    )
    if days == 1:
        with staged_output(output, default, force=force) as out:
            result = sim.run(ctrl, name=controller)
            write_day(result, out.staging)
        folder = out.path
        warn_if_collapsed(("", collapse_message(result)))
        if fmt == "json":
            click.echo(json.dumps(tables.day_json(result, folder), sort_keys=True))
        elif fmt == "csv":
            click.echo(result.hourly.to_csv(index=False, float_format="%.6g"), nl=False)
        else:
            tables.print_day(result, folder)
        return
    from v2gctl.multiday import day_row, days_frame
    from v2gctl.outputs import write_csv
    from v2gctl.progress import progress_bar

    rows, collapsed = [], []
    with staged_output(output, default, force=force) as out:
        with progress_bar(days, "days") as advance:  # a bar on a terminal's stderr only
            for result in sim.iter_days(ctrl, days, name=controller):  # keeps only the last day
                rows.append(day_row(result))
                collapsed.append((f"day {result.meta['day']}", collapse_message(result)))
                advance(f"day {result.meta['day']}")
        frame = days_frame(rows)
        write_csv(out.staging / "days.csv", frame)
        write_day(result, out.staging)
    folder = out.path
    warn_if_collapsed(*collapsed, noun="days")
    if fmt == "json":
        record = {**tables.day_json(result, folder), "days": frame.to_dict(orient="records")}
        click.echo(json.dumps(record, sort_keys=True))
    elif fmt == "csv":
        click.echo(frame.to_csv(index=False, float_format="%.6g"), nl=False)
    else:
        tables.print_days(frame, folder)
