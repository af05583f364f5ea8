"""`v2gctl sweep`: a grid of scenarios x controllers x seeds, in parallel, resumable."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import click

from v2gctl.cli_options import common_options, metric_nodes_option, output_help, scenario_options
from v2gctl.sweep import EXECUTORS

#: Shared scenario options kept as they are (every task gets the same value), and the
#: Scenario field each sets. The others (profile, hubs, EV constraints, seed) become axes.
_FIXED_OPTIONS = {
    "feeder": "feeder",
    "p_max": "p_max_kw",
    "q_max": "q_max_kvar",
    "hub_vminpu": "hub_vminpu",
    "regulators": "regulators",
    "fleet": "fleet",
    "load_noise": "load_noise",
    "participation_noise": "participation_noise",
    "metric_nodes": "metric_nodes",
}


_AXIS_OPTIONS = ("profile", "hubs", "ev_constraints", "seed")


def _fixed_scenario_options(func: Callable[..., Any]) -> Callable[..., Any]:
    """The shared scenario options, less those that the sweep turns into axes."""
    func = scenario_options(func)
    func.__click_params__ = [  # type: ignore[attr-defined]
        p
        for p in func.__click_params__  # type: ignore[attr-defined]
        if p.name not in _AXIS_OPTIONS
    ]
    return func


@click.command()
@click.option(
    "--grid",
    "grid_file",
    type=click.Path(dir_okay=False),
    help="TOML grid file ([grid], [scenario], [options.CONTROLLER]); options given here win.",
)
@click.option("--profiles", metavar="A,B", help="Day profiles (default mild).")
@click.option(
    "--hubs",
    "hub_sets",
    multiple=True,
    metavar="BUSES",
    help="One hub set, repeatable: --hubs 890 --hubs 890,844,832,830,860 (default 890); "
    "auto:N sites N hubs once per profile and load scale (as simulate --hubs auto:N).",
)
@click.option("--controllers", metavar="A,B", help="Controllers (default none).")
@click.option(
    "--ev-constraints", "ev", metavar="on,off", help="EV constraints on, off or both (default on)."
)
@click.option("--seeds", metavar="0-9", help="Seeds: 0-9, 0,3,7 or 0-4,10 (default 0).")
@click.option("--load-scale", metavar="X,Y", help="Load scales, e.g. 0.9,1.0,1.1 (default 1).")
@click.option(
    "--fleet-size",
    metavar="N,M",
    help="EVs per hub for the EV-constrained tasks (default: the fleet file's evs_per_hub).",
)
@_fixed_scenario_options
@metric_nodes_option
@click.option(
    "--option",
    "controller_options",
    multiple=True,
    metavar="CONTROLLER.KEY=VALUE",
    help="A controller's option, repeatable (e.g. --option droop.curve=ieee1547-b).",
)
@click.option(
    "--workers", type=click.IntRange(min=1), help="Worker processes (default: the CPU count)."
)
@click.option(
    "--executor",
    type=click.Choice(EXECUTORS),
    default="local",
    show_default=True,
    help="local worker processes, or Ray (pip install 'v2gctl[ray]').",
)
@click.option("--address", help="Ray cluster address (default: start a local Ray instance).")
@click.option(
    "--output",
    type=click.Path(file_okay=False),
    help=output_help("Sweep folder; an existing sweep is resumed.", "v2gctl-runs/sweep/<grid id>"),
)
@click.option("--force", is_flag=True, help="Use a non-empty --output folder that is no sweep.")
@common_options
def sweep(
    grid_file: str | None,
    hub_sets: tuple[str, ...],
    controller_options: tuple[str, ...],
    workers: int | None,
    executor: str,
    address: str | None,
    output: str | None,
    force: bool,
    fmt: str,
    **kw: Any,
) -> None:
    """Run every combination of the grid's axes, on local workers or a Ray cluster.

    One task is one day of one controller on one scenario. Each finished task is appended to
    the folder's tasks.jsonl, so an interrupted or repeated sweep skips what is done (failed
    tasks run again). A failed task is recorded with its error and the sweep goes on. Prints
    the mean and 95 % confidence half-width over seeds of every combination; the tidy table
    (one row per task) is results.csv in the folder.
    """
    import hashlib

    from v2gctl.errors import PluginError
    from v2gctl.outputs import DEFAULT_ROOT, output_lock
    from v2gctl.sweep import display, grid, results
    from v2gctl.sweep.executors import make_executor
    from v2gctl.sweep.runner import run_sweep

    ctx = click.get_current_context()
    given = {
        field: kw[name]
        for name, field in _FIXED_OPTIONS.items()
        if ctx.get_parameter_source(name) is not click.core.ParameterSource.DEFAULT
    }
    axes = {
        "profiles": kw.pop("profiles"),
        "hubs": list(hub_sets) or None,
        "controllers": kw.pop("controllers"),
        "ev_constraints": kw.pop("ev"),
        "seeds": kw.pop("seeds"),
        "load_scale": kw.pop("load_scale"),
        "fleet_size": kw.pop("fleet_size"),
    }
    base = grid.load_grid(grid_file) if grid_file else grid.SweepGrid()
    options = grid.parse_option_pairs(controller_options)
    the_grid = grid.with_overrides(base, axes, given, options)
    grid.validate_grid(the_grid)
    tasks = the_grid.tasks()
    for (profile, _, scale), siting in the_grid.sitings().items():
        click.echo(f"v2gctl: {profile} x{scale:g}: {siting.describe()}", err=True)
    grid_id = hashlib.sha256(" ".join(sorted(t.task_id for t in tasks)).encode()).hexdigest()
    default = DEFAULT_ROOT / "sweep" / grid_id[:12]
    folder = results.open_sweep_folder(
        output, default, force=force, task_ids=[t.task_id for t in tasks]
    )
    runner = make_executor(executor, workers, address)
    with output_lock(folder), display.progress_bar() as (on_start, on_record):
        outcome = run_sweep(
            tasks, folder, runner, grid=the_grid.as_dict(), on_start=on_start, on_record=on_record
        )
    summary = outcome.summary
    if fmt == "json":
        payload = {
            "folder": str(folder),
            "tasks": outcome.total,
            "ran": outcome.ran,
            "skipped": outcome.skipped,
            "failed": outcome.failed,
            "summary": json.loads(summary.to_json(orient="records")),
        }
        click.echo(json.dumps(payload, sort_keys=True))
    elif fmt == "csv":
        click.echo(summary.to_csv(index=False, float_format="%.6g"), nl=False)
    else:
        display.print_summary(summary, outcome)
    frame = outcome.frame
    if len(frame) and (frame["status"] != "ok").all():
        raise PluginError(f"every task of the sweep failed; the first: {frame['error'].iloc[0]}")
    if outcome.failed:
        click.echo(f"v2gctl: {outcome.failed} task(s) failed; see {outcome.table}", err=True)
