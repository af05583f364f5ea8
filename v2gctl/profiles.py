"""Day profiles: the hourly load multiplier and fleet participation rate.

A profile is a CSV file with one row per hour and these columns:

``hour``
    0 to 23, in order.
``load_multiplier``
    λ, the factor applied to every load's nominal P and Q (``>= 0``).
``participation``
    share of each hub's EVs plugged in and available for V2G, 0 to 1.
``v2g_active``
    1 where the hubs may act (the paper's window 06:00-23:00), 0 where they stay idle.

Lines starting with ``#`` are comments. A UTF-8 byte-order mark (as spreadsheet programs
write) is ignored; a column named twice is refused, and numbers are plain decimals (``1_0``,
which Python's ``float`` reads as 10, is not a number here).
"""

from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from v2gctl.errors import ConfigError
from v2gctl.resources import resolve_data_file

COLUMNS = ("hour", "load_multiplier", "participation", "v2g_active")
HOURS = 24
#: A plain decimal number (ASCII digits, no ``_``); inf and nan are read to be refused as such.
_NUMBER = re.compile(
    r"[+-]?(?:\d+\.?\d*|\.\d+)(?:e[+-]?\d+)?|[+-]?(?:inf|infinity|nan)", re.I | re.A
)


def read_only(values: object) -> np.ndarray:
    """A read-only view of ``values``: arrays shared with controllers cannot be edited in place
    (the owner keeps its own writable array)."""
    view = np.asarray(values).view()
    view.setflags(write=False)  # flags.writeable = False, without building a flags object
    return view


@dataclass(frozen=True)
class DayProfile:
    """A validated 24-hour profile (arrays indexed by hour, read-only: every controller of a
    comparison or sweep reads the same profile)."""

    name: str
    load_multiplier: np.ndarray
    participation: np.ndarray
    v2g_active: np.ndarray
    source: str = ""

    def __post_init__(self) -> None:
        for name in ("load_multiplier", "participation", "v2g_active"):
            object.__setattr__(self, name, read_only(getattr(self, name)))

    @property
    def hours(self) -> range:
        return range(len(self.load_multiplier))

    def scaled(self, factor: float) -> DayProfile:
        """The same day with every load multiplier times ``factor``."""
        return DayProfile(
            f"{self.name}x{factor:g}",
            self.load_multiplier * factor,
            self.participation,
            self.v2g_active,
            self.source,
        )


def load_profile(name_or_path: str | Path) -> DayProfile:
    """Read and validate a profile: a shipped name (``mild``, ``aggressive``) or a CSV path."""
    path = resolve_data_file("profiles", name_or_path, ".csv")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"profile {path}: cannot be read ({exc})") from None
    name = path.stem if path.parent.name == "profiles" else str(name_or_path)
    return parse_profile(text, source=str(path), name=name)


def parse_profile(text: str, *, source: str = "<profile>", name: str = "custom") -> DayProfile:
    """Validate profile CSV text; every error names the file, the row and the column."""
    text = text.removeprefix("\ufeff")
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    reader = csv.reader(io.StringIO("\n".join(lines)))
    rows = list(reader)
    if not rows:
        raise ConfigError(f"profile {source}: empty; expected a header {','.join(COLUMNS)}")
    header = [h.strip().lower() for h in rows[0]]
    twice = sorted({h for h in header if header.count(h) > 1})
    if twice:
        raise ConfigError(f"profile {source}: column {twice[0]!r} appears more than once")
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise ConfigError(
            f"profile {source}: missing column(s) {', '.join(missing)}; "
            f"expected {','.join(COLUMNS)}"
        )
    body = rows[1:]
    if len(body) != HOURS:
        raise ConfigError(f"profile {source}: {len(body)} data rows, expected {HOURS} (hours 0-23)")
    values = {c: np.zeros(HOURS) for c in COLUMNS}
    for r, row in enumerate(body, start=2):
        if len(row) != len(header):
            raise ConfigError(
                f"profile {source}, row {r}: {len(row)} fields, expected {len(header)}"
            )
        for col in COLUMNS:
            raw = row[header.index(col)].strip()
            where = f"profile {source}, row {r}, column {col}"
            if raw == "":
                raise ConfigError(f"{where}: missing value")
            if not _NUMBER.fullmatch(raw):
                raise ConfigError(f"{where}: {raw!r} is not a number")
            value = float(raw)
            if not math.isfinite(value):
                raise ConfigError(f"{where}: {raw!r} is not a finite number")
            _check_range(col, value, where, r - 2)
            values[col][r - 2] = value
    return DayProfile(
        name,
        values["load_multiplier"],
        values["participation"],
        values["v2g_active"].astype(bool),
        source,
    )


def _check_range(col: str, value: float, where: str, index: int) -> None:
    if col == "hour" and value != index:
        raise ConfigError(f"{where}: hour {value:g} out of order, expected {index}")
    if col == "load_multiplier" and not 0 <= value <= 20:
        raise ConfigError(f"{where}: {value:g} is outside the valid range [0, 20]")
    if col == "participation" and not 0 <= value <= 1:
        raise ConfigError(f"{where}: {value:g} is outside the valid range [0, 1]")
    if col == "v2g_active" and value not in (0, 1):
        raise ConfigError(f"{where}: {value:g} must be 0 or 1")
