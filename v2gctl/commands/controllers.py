"""`v2gctl controllers`: what is installed and whether it loads."""

from __future__ import annotations

import json
import sys

import click

from v2gctl.cli_options import common_options


@click.command()
@common_options
def controllers(fmt: str) -> None:
    """List the installed controllers, where they come from and whether they load."""
    from v2gctl.controllers.registry import describe_all

    infos = describe_all()
    if fmt == "json":
        click.echo(json.dumps([i.as_dict() for i in infos], sort_keys=True))
    elif fmt == "csv":
        import csv

        writer = csv.DictWriter(sys.stdout, fieldnames=list(infos[0].as_dict()) if infos else [])
        writer.writeheader()
        for info in infos:
            writer.writerow(info.as_dict())
    else:
        from rich.console import Console
        from rich.table import Table

        table = Table(title="v2gctl controllers")
        for col in ("name", "source", "loads", "description / error"):
            table.add_column(col)
        for i in infos:
            table.add_row(
                i.name,
                f"{i.distribution} {i.version} ({i.target})",
                "yes" if i.loads else "[red]no[/red]",
                i.description if i.loads else i.error,
            )
        Console().print(table)
