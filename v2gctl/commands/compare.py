"""`v2gctl compare`: every controller with and without EV constraints, in the paper's form."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import click

from v2gctl.cli_options import (
    build_scenario,
    collapse_message,
    common_options,
    day_options,
    output_help,
    scenario_options,
    warn_if_collapsed,
)


def _scenario_options_but_ev(func: Callable[..., Any]) -> Callable[..., Any]:
    """The shared scenario options without --ev-constraints: compare runs both settings."""
    func = scenario_options(func)
    func.__click_params__ = [  # type: ignore[attr-defined]
        p
        for p in func.__click_params__  # type: ignore[attr-defined]
        if p.name != "ev_constraints"
    ]
    return func


@click.command()
@_scenario_options_but_ev
@day_options
@click.option(
    "--controllers",
    metavar="A,B",
    help="Controllers to compare (default: every registered controller that loads).",
)
@click.option(
    "--fail-on-violation",
    is_flag=True,
    help="Exit 1 when a controller other than the baseline `none` leaves a violation hour.",
)
@click.option(
    "--output", type=click.Path(), help=output_help("Output folder.", "v2gctl-runs/compare/...")
)
@click.option("--force", is_flag=True, help="Overwrite a non-empty --output folder.")
@common_options
def compare(
    controllers: str | None,
    fail_on_violation: bool,
    output: str | None,
    force: bool,
    fmt: str,
    **kw: Any,
) -> None:
    """Run controllers with and without EV constraints on one scenario, beside the paper.

    Prints a table shaped like the paper's Tables I and II (Mean, Min, Max of the hourly feeder
    mean voltage and the hours below 0.95 pu) with the published row and the difference
    wherever the scenario is the paper's, then battery and node-level figures. Every run is
    saved to the output folder for `v2gctl report`. A controller that fails is shown as an
    error row; the exit status is 4 only when no run succeeded.
    """
    from v2gctl.comparison import comparison_frame, parse_controllers, run_comparison
    from v2gctl.comparison import save_comparison as save
    from v2gctl.errors import PluginError
    from v2gctl.fleet import load_fleet
    from v2gctl.outputs import default_folder, staged_output

    kw["ev_constraints"] = False
    from v2gctl.simulation import day_profile, site_scenario_hubs

    scenario = build_scenario(kw)
    profile = day_profile(scenario)  # a bad profile or load scale fails before any run
    scenario, siting = site_scenario_hubs(scenario, profile)
    if siting is not None:
        click.echo(f"v2gctl: {siting.describe()}", err=True)
    names = parse_controllers(controllers)
    load_fleet(scenario.fleet)  # a bad fleet file is a config error, not a failed row each
    default = default_folder(
        "compare",
        (scenario.profile.split("/")[-1], *scenario.hubs),
        {"scenario": scenario.as_dict(), "controllers": names},
    )
    with staged_output(output, default, force=force) as out:
        comparison = run_comparison(scenario, names, progress=_progress)
        save(comparison, out.staging)
    folder = out.path
    warn_if_collapsed(
        *((r.label, collapse_message(r.result)) for r in comparison.rows if r.result is not None)
    )
    if fmt == "json":
        click.echo(json.dumps([r.as_dict() for r in comparison.rows], sort_keys=True))
    elif fmt == "csv":
        frame = comparison_frame(comparison)
        click.echo(frame.to_csv(index=False, float_format="%.6g"), nl=False)
    else:
        from v2gctl.comparison_table import print_comparison

        print_comparison(comparison, folder)
    if not any(r.ok for r in comparison.rows):
        raise PluginError("no run of the comparison succeeded: " + comparison.rows[0].error)
    violated = [
        r.label
        for r in comparison.rows
        if r.ok and r.controller != "none" and r.summary["violation_hours"] > 0
    ]
    if fail_on_violation and violated:
        click.echo(f"v2gctl: violation hours in: {', '.join(violated)}", err=True)
        raise SystemExit(1)


def _progress(row: Any) -> None:
    status = f"{row.seconds:.1f} s" if row.ok else f"failed: {row.error}"
    click.echo(f"  {row.label}: {status}", err=True)
