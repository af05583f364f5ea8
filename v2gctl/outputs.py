"""Writing results: atomic files, output folders that are never silently clobbered."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import pandas as pd

from v2gctl.errors import ConfigError

DEFAULT_ROOT = Path("v2gctl-runs")


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8, newlines as given) through a temporary file and a rename."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in its folder and a rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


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
    """The folder to write into.

    The default location (under ``v2gctl-runs/``) is reused on every rerun. A folder the user
    names must be new or empty unless ``force`` is given, so no earlier run is overwritten.
    """
    if requested is None:
        default.mkdir(parents=True, exist_ok=True)
        return default
    path = Path(requested).expanduser()
    if path.exists() and not path.is_dir():
        raise ConfigError(f"output {path} exists and is not a folder")
    if path.is_dir() and any(path.iterdir()) and not force:
        raise ConfigError(f"output folder {path} is not empty; pass --force to overwrite it")
    path.mkdir(parents=True, exist_ok=True)
    return path


def slug(*parts: object) -> str:
    """A file-system-safe name from scenario parts (``droop-mild-890``)."""
    text = "-".join(str(p) for p in parts if p not in (None, ""))
    keep = [c if c.isalnum() or c in "-_." else "_" for c in text]
    return "".join(keep)[:120]
