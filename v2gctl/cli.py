"""The ``v2gctl`` command line: parses options and calls the library, nothing more.

Heavy modules (OpenDSS, pandas, torch, stable-baselines3) are imported inside the commands,
so ``v2gctl --help`` and shell completion start instantly. Data goes to stdout; progress and
decoration to stderr. Errors are one line on stderr with a documented exit code
(see :mod:`v2gctl.errors`); ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import sys
from typing import Any, NoReturn

import click

from v2gctl import __version__
from v2gctl.errors import V2GError


class V2GGroup(click.Group):
    """A click group that turns :class:`V2GError` into a one-line message and an exit code."""

    def make_context(self, *args: Any, **kwargs: Any) -> click.Context:
        try:
            return super().make_context(*args, **kwargs)
        except click.UsageError as exc:
            _usage_error(exc)

    def invoke(self, ctx: click.Context) -> Any:
        debug = "--debug" in sys.argv[1:]
        try:
            return super().invoke(ctx)
        except V2GError as exc:
            if debug:
                raise
            click.echo(f"v2gctl: error: {one_line(str(exc))}", err=True)
            ctx.exit(exc.exit_code)
        except click.UsageError as exc:
            # click's own form is three lines (usage, hint, error); ours is one, like the rest.
            where = exc.ctx.command_path if exc.ctx is not None else "v2gctl"
            click.echo(
                f"v2gctl: error: {one_line(exc.format_message())} (see {where} --help)", err=True
            )
            ctx.exit(exc.exit_code)
        except KeyboardInterrupt:
            if debug:
                raise
            click.echo("v2gctl: interrupted", err=True)
            ctx.exit(130)


def one_line(message: str) -> str:
    """The message on one line: OpenDSS and other libraries put newlines in theirs."""
    return " ".join(part.strip() for part in message.splitlines() if part.strip())


def _usage_error(exc: click.UsageError) -> NoReturn:
    """click's form is three lines (usage, hint, error); ours is one, like every other error."""
    if isinstance(exc, click.exceptions.NoArgsIsHelpError):
        raise exc  # no arguments at all: click prints the help
    where = exc.ctx.command_path if exc.ctx is not None else "v2gctl"
    click.echo(f"v2gctl: error: {one_line(exc.format_message())} (see {where} --help)", err=True)
    sys.exit(exc.exit_code)


@click.group(cls=V2GGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="v2gctl")
def main() -> None:
    """V2G voltage regulation on OpenDSS feeders: simulate, compare, train, report."""


#: Command modules in ``v2gctl.commands``, each defining a click command of the same name.
#: They are imported at start-up but import nothing heavy until they run.
COMMANDS = ("simulate", "controllers", "train", "compare", "report", "sweep")


def _register() -> None:
    import importlib

    for name in COMMANDS:
        module = importlib.import_module(f"v2gctl.commands.{name}")
        main.add_command(getattr(module, name))


_register()


if __name__ == "__main__":  # pragma: no cover
    main()
