"""Reading the users' configuration files, with errors that name the file."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from v2gctl.errors import ConfigError


def read_toml(path: Path, kind: str) -> dict[str, Any]:
    """Parse a TOML file; a missing, unreadable or malformed file is a one-line ConfigError."""
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{kind} {path}: cannot be read ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{kind} {path}: not valid TOML ({exc})") from None
