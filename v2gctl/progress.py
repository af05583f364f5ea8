"""A progress bar on stderr for people at a terminal, and nothing at all when piped.

Long commands (``report``, ``simulate --days N``) show how far they are; scripts reading
their output, logs and CI get no control characters.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any


@contextmanager
def progress_bar(
    total: int, description: str, console: Any = None
) -> Iterator[Callable[[str], None]]:
    """Yield ``advance(what)``, one call per finished item; a bar only on a terminal.

    ``console`` is a :class:`rich.console.Console` (default: stderr's).
    """
    from rich.console import Console

    console = console if console is not None else Console(stderr=True)
    if not console.is_terminal:
        yield lambda what="": None
        return
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        TextColumn("{task.fields[what]}", style="dim"),
    )
    with Progress(*columns, console=console) as progress:
        task = progress.add_task(description, total=total, what="")
        yield lambda what="": progress.update(task, advance=1, what=what)
