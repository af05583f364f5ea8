"""`v2gctl report`: figures, one self-contained HTML file and metrics.json for a run folder."""

from __future__ import annotations

import click


@click.command()
@click.argument("run_dir", type=click.Path(file_okay=False))
@click.option("--output", type=click.Path(file_okay=False), help="Folder (default: RUN_DIR).")
@click.option(
    "--fig-format",
    type=click.Choice(("png", "svg", "pdf")),
    default="png",
    show_default=True,
    help="File format of the figures (the HTML embeds PNG or SVG).",
)
@click.option(
    "--training",
    type=click.Path(),
    help="A training run folder (or its monitor CSV): adds the training curve.",
)
@click.option("--force", is_flag=True, help="Write into a non-empty --output folder.")
@click.option("--debug", is_flag=True, help="Show the Python traceback on errors.")
def report(
    run_dir: str,
    output: str | None,
    fig_format: str,
    training: str | None,
    force: bool,
    debug: bool,
) -> None:
    """Write figures, report.html and metrics.json for a `compare` (or `simulate`) folder."""
    from pathlib import Path

    from v2gctl.outputs import prepare_output_dir
    from v2gctl.report import build_report, load_runs
    from v2gctl.resources import user_path

    folder = None
    if output and user_path(output).resolve() != user_path(run_dir).resolve():
        load_runs(Path(run_dir))  # a folder that is not a run is refused before --output exists
        folder = prepare_output_dir(output, Path(run_dir), force=force)
    result = build_report(
        Path(run_dir),
        folder,
        fig_format,
        Path(training) if training else None,
        show_progress=True,
    )
    for path in result.figures:
        click.echo(f"  {path}", err=True)
    click.echo(str(result.html))
