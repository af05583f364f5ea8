"""Locate the data that ships with v2gctl (feeders, profiles, fleets, policies).

The top-level folders ``feeders/``, ``profiles/``, ``fleets/`` and ``policies/`` are linked
into the package as ``v2gctl/_shipped/*`` so that they are found through
:mod:`importlib.resources` from a checkout, an editable install and a wheel alike.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from v2gctl.errors import ConfigError

DEFAULT_FEEDER = "ieee34"
_FEEDER_MASTERS = {
    "ieee34": "ieee34/ieee34Mod1.dss",
    "ieee34mod2": "ieee34/ieee34Mod2.dss",
    "ieee123": "ieee123/IEEE123Master.dss",
    "ieee8500": "ieee8500/Master.dss",
}
#: Names ``--feeder`` takes for the shipped feeders.
SHIPPED_FEEDERS = tuple(_FEEDER_MASTERS)


def user_path(text: str | Path) -> Path:
    """A path the user typed, ``~`` and ``~user`` expanded; a ``~name`` that names no user is
    a one-line ConfigError (``Path.expanduser`` raises a bare RuntimeError there)."""
    try:
        return Path(text).expanduser()
    except RuntimeError:
        raise ConfigError(
            f"path {str(text)!r}: {str(text).split('/')[0]!r} names no user's home folder"
        ) from None


def shipped_dir(kind: str) -> Path:
    """Folder of one kind of shipped data: ``feeders``, ``profiles``, ``fleets`` or ``policies``."""
    root = resources.files("v2gctl._shipped") / kind
    return Path(str(root))


def shipped_names(kind: str, suffix: str) -> list[str]:
    """Names (file stems) of the shipped files of a kind with the given suffix."""
    return sorted(p.stem for p in shipped_dir(kind).glob(f"*{suffix}"))


def resolve_feeder(name_or_path: str | Path | None) -> Path:
    """A shipped feeder name (``ieee34``, ``ieee34mod2``, ``ieee123``, ``ieee8500``) or a path
    to an OpenDSS master file."""
    if name_or_path is None:
        name_or_path = DEFAULT_FEEDER
    key = str(name_or_path)
    if key.lower() in _FEEDER_MASTERS:
        return (shipped_dir("feeders") / _FEEDER_MASTERS[key.lower()]).resolve()
    path = user_path(key)
    if not path.is_file():
        valid = ", ".join(sorted(_FEEDER_MASTERS))
        raise ConfigError(
            f"feeder {key!r} is neither a shipped feeder ({valid}) nor an existing OpenDSS file"
        )
    return path.resolve()


def resolve_data_file(kind: str, name_or_path: str | Path, suffix: str) -> Path:
    """A shipped file of ``kind`` named without suffix (``mild``) or a path to a user's file."""
    key = str(name_or_path)
    shipped = shipped_dir(kind) / f"{key}{suffix}"
    if "/" not in key and shipped.is_file():
        return shipped.resolve()
    path = user_path(key)
    if path.is_file():
        return path.resolve()
    valid = ", ".join(shipped_names(kind, suffix)) or "none shipped"
    raise ConfigError(
        f"{kind[:-1]} {key!r} is neither a shipped name ({valid}) nor an existing file"
    )
