"""Writing results: atomic files, output folders that are never silently clobbered."""

from __future__ import annotations

import contextlib
import glob
import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from v2gctl.errors import ConfigError
from v2gctl.resources import user_path

DEFAULT_ROOT = Path("v2gctl-runs")


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8, newlines as given) through a temporary file and a rename."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in its folder and a rename.

    The file gets the mode a plain ``open`` would give (0666 less the umask), not
    ``mkstemp``'s 0600. A failed write (disk full, read-only folder) is a one-line
    ConfigError and leaves ``path`` as it was.
    """
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            os.fchmod(fh.fileno(), _umask_mode(0o666))
            fh.write(data)
        os.replace(tmp, path)
    except OSError as exc:
        raise ConfigError(f"cannot write {path}: {exc.strerror or exc}") from None
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)


def _umask_mode(mode: int) -> int:
    """``mode`` less the process umask (read without changing it for good)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mode & ~mask


def write_json(path: Path, data: Any) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, sort_keys=True, default=_jsonable) + "\n")


def write_csv(path: Path, frame: pd.DataFrame, *, index: bool = False) -> None:
    from v2gctl.csv_text import frame_to_csv  # pandas' bytes, a row at a time

    atomic_write_text(path, frame_to_csv(frame, index=index, float_format="%.10g"))


def _jsonable(value: Any) -> Any:
    if hasattr(value, "item"):
        return value.item()
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def prepare_output_dir(requested: str | Path | None, default: Path, *, force: bool) -> Path:
    """The folder to write into, file by file (train, report and sweep; simulate and compare
    replace their folder whole through :func:`staged_output`).

    The default location (under ``v2gctl-runs/``) is reused on every rerun. A folder the user
    names must be new or empty unless ``force`` is given, so no earlier run is overwritten.
    """
    if requested is None:
        _make_folders(default)
        return default
    path = user_path(requested)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"output {path} exists and is not a folder")
    if path.is_dir() and any(path.iterdir()) and not force:
        raise ConfigError(f"output folder {path} is not empty; pass --force to overwrite it")
    _make_folders(path)
    return path


def _make_folders(path: Path) -> list[Path]:
    """Create ``path`` and its missing parents (umask modes); the folders created, outermost
    first. A path under a file or in a read-only place is a one-line ConfigError."""
    missing = [p for p in (path, *path.parents) if not p.exists()][::-1]
    blocker = next((p for p in (path, *path.parents) if p.exists() and not p.is_dir()), None)
    if blocker is not None:
        raise ConfigError(f"output {path}: {blocker} is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"output {path} cannot be created: {exc.strerror or exc}") from None
    return missing


# -- whole run folders ------------------------------------------------------------------------
#: Files that mark a folder as a v2gctl run (a --force rerun may replace it whole).
RUN_MARKERS = ("summary.json", "compare.json", "report.html")


@dataclass(frozen=True)
class StagedFolder:
    """Where a run ends up (``path``) and where it is written meanwhile (``staging``)."""

    path: Path
    staging: Path


@contextlib.contextmanager
def staged_output(
    requested: str | Path | None, default: Path, *, force: bool
) -> Iterator[StagedFolder]:
    """A run folder written as a whole: files go to a hidden sibling, which replaces ``path``
    only when the block succeeds, so an earlier run is never mixed with a new one.

    Checked before any work: the folder can be created (not under a file, not read-only), a
    named non-empty folder needs ``force`` and must be a v2gctl run (it is replaced whole,
    files the new run does not write included), and no other live run is writing it (a lock
    file with its pid; a dead run's lock and leftovers are cleared). On failure nothing is
    left behind: not the staging folder, nor parent folders this call created.
    """
    path = default if requested is None else user_path(requested)
    _check_target(path, named=requested is not None, force=force)
    created = _make_folders(path.parent)
    try:
        with output_lock(path):
            _clear_leftovers(path)
            staging = path.parent / f".{path.name}.partial-{os.getpid()}"
            try:
                staging.mkdir()
            except OSError as exc:
                raise ConfigError(f"output {path} cannot be written: {exc.strerror}") from None
            try:
                yield StagedFolder(path, staging)
                _swap_in(staging, path)
            finally:
                shutil.rmtree(staging, ignore_errors=True)
    except BaseException:
        for folder in reversed(created):
            with contextlib.suppress(OSError):
                folder.rmdir()  # only if still empty
        raise


def _check_target(path: Path, *, named: bool, force: bool) -> None:
    if path.exists() and not path.is_dir():
        raise ConfigError(f"output {path} exists and is not a folder")
    if not path.is_dir():
        return
    here = Path.cwd().resolve()
    if path.resolve() == here or path.resolve() in here.parents:
        raise ConfigError(f"output folder {path} holds the current folder; name a new folder")
    entries = sorted(p.name for p in path.iterdir())
    if not named or not entries:
        return
    if not force:
        raise ConfigError(f"output folder {path} is not empty; pass --force to overwrite it")
    if not any((path / marker).is_file() for marker in RUN_MARKERS):
        raise ConfigError(
            f"output folder {path} holds {entries[0]!r} and no v2gctl run; --force replaces a "
            "run folder whole, so name a new folder"
        )


@contextlib.contextmanager
def output_lock(path: Path) -> Iterator[None]:
    """Hold ``.<name>.lock`` beside ``path`` (our pid in it) while a run writes the folder; a
    live other holder is a ConfigError, a dead one's lock is taken over."""
    lock = path.parent / f".{path.name}.lock"
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, _umask_mode(0o666))
        except FileExistsError:
            owner = _lock_owner(lock)
            if owner is not None:
                raise ConfigError(
                    f"output folder {path} is being written by another v2gctl run (pid "
                    f"{owner}); wait for it to finish or give another --output"
                ) from None
            lock.unlink(missing_ok=True)  # a dead run's lock
            continue
        except OSError as exc:
            raise ConfigError(f"output {path} cannot be written: {exc.strerror}") from None
        with os.fdopen(fd, "w") as fh:
            fh.write(f"{os.getpid()}\n")
        break
    try:
        yield
    finally:
        lock.unlink(missing_ok=True)


def _lock_owner(lock: Path) -> int | None:
    """The pid of the live process holding ``lock`` (``None``: stale or unreadable)."""
    try:
        pid = int(lock.read_text().strip() or "0")
    except (OSError, ValueError):
        return None
    return pid if pid > 0 and pid != os.getpid() and _alive(pid) else None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # someone else's process
    return True


def _clear_leftovers(path: Path) -> None:
    """Remove staging and replaced folders that killed runs left beside ``path``."""
    for kind in ("partial", "old"):
        for left in path.parent.glob(f".{glob.escape(path.name)}.{kind}-*"):
            pid = left.name.rpartition("-")[2]
            if not (pid.isdigit() and int(pid) != os.getpid() and _alive(int(pid))):
                shutil.rmtree(left, ignore_errors=True)


def _swap_in(staging: Path, path: Path) -> None:
    """Put ``staging`` in ``path``'s place (the old folder is removed after the rename)."""
    old = path.parent / f".{path.name}.old-{os.getpid()}"
    try:
        if path.exists():
            os.rename(path, old)
        try:
            os.rename(staging, path)
        except OSError:
            if old.exists():
                os.rename(old, path)
            raise
    except OSError as exc:
        raise ConfigError(f"output {path} cannot be replaced: {exc.strerror or exc}") from None
    shutil.rmtree(old, ignore_errors=True)


def default_folder(command: str, readable: Sequence[object], identity: Mapping[str, Any]) -> Path:
    """``v2gctl-runs/<command>/<slug>-<hash>``: the slug for people, a short hash of
    ``identity`` (the whole scenario, the controller and its options) so that runs that differ
    in anything (seed, feeder, ratings, fleet...) never share a folder."""
    text = json.dumps(identity, sort_keys=True, default=str)
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()[:10]
    return DEFAULT_ROOT / command / f"{slug(*readable)[:100]}-{digest}"


def slug(*parts: object) -> str:
    """A file-system-safe name from scenario parts (``droop-mild-890``)."""
    text = "-".join(str(p) for p in parts if p not in (None, ""))
    keep = [c if c.isalnum() or c in "-_." else "_" for c in text]
    return "".join(keep)[:120]
