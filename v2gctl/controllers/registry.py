"""Find controllers through the entry-point group ``v2gctl.controllers``.

Modelled on pandas' plotting-backend loader: only the controller that is asked for is imported;
``package.module:Class`` is accepted too; an unknown name lists the installed ones with a
did-you-mean; and (as in flake8's plugin finder) a plugin that fails to import is reported with
its distribution and version without taking the other controllers down.
"""

from __future__ import annotations

import difflib
import importlib
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points

from v2gctl.errors import ConfigError, PluginError

GROUP = "v2gctl.controllers"


@dataclass(frozen=True)
class ControllerInfo:
    """One installed controller as ``v2gctl controllers`` lists it."""

    name: str
    target: str
    distribution: str
    version: str
    loads: bool
    error: str
    description: str

    def as_dict(self) -> dict[str, object]:
        return dict(self.__dict__)


def _entry_points() -> dict[str, EntryPoint]:
    found: dict[str, EntryPoint] = {}
    for ep in entry_points(group=GROUP):
        found.setdefault(ep.name, ep)
    return found


def available() -> list[str]:
    """Names of every registered controller (nothing is imported)."""
    return sorted(_entry_points())


def _origin(ep: EntryPoint) -> tuple[str, str]:
    dist = getattr(ep, "dist", None)
    if dist is None:
        return "unknown", "?"
    return dist.metadata["Name"] or "unknown", dist.version or "?"


def _check(cls: object, where: str) -> type:
    if not isinstance(cls, type) or not callable(getattr(cls, "act", None)):
        raise PluginError(f"controller {where} is not a class with an act(observation) method")
    return cls


def load(name: str) -> type:
    """The controller class registered as ``name``, or given as ``package.module:Class``."""
    if ":" in name:
        module_name, _, attr = name.partition(":")
        try:
            module = importlib.import_module(module_name)
        except Exception as exc:
            raise PluginError(f"controller {name!r}: cannot import {module_name} ({exc})") from None
        if not hasattr(module, attr):
            raise ConfigError(f"controller {name!r}: module {module_name} has no {attr!r}")
        return _check(getattr(module, attr), repr(name))
    eps = _entry_points()
    if name not in eps:
        names = sorted(eps)
        close = difflib.get_close_matches(name, names, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ConfigError(
            f"unknown controller {name!r}{hint}; installed: {', '.join(names) or 'none'}"
            " (or give package.module:Class)"
        )
    ep = eps[name]
    try:
        cls = ep.load()
    except Exception as exc:
        dist, version = _origin(ep)
        raise PluginError(
            f"controller {name!r} from {dist} {version} failed to load: {type(exc).__name__}: {exc}"
        ) from None
    return _check(cls, repr(name))


def describe_all() -> list[ControllerInfo]:
    """Every registered controller with its source and whether it loads."""
    infos = []
    for name, ep in sorted(_entry_points().items()):
        dist, version = _origin(ep)
        try:
            cls = load(name)
            loads, error, description = True, "", getattr(cls, "description", "") or ""
        except (PluginError, ConfigError) as exc:
            loads, error, description = False, str(exc), ""
        infos.append(ControllerInfo(name, ep.value, dist, version, loads, error, description))
    return infos
