"""Find controllers through the entry-point group ``v2gctl.controllers``.

Modelled on pandas' plotting-backend loader: only the controller that is asked for is imported;
``package.module:Class`` is accepted too; an unknown name lists the installed ones with a
did-you-mean; and (as in flake8's plugin finder) a plugin that fails to import is reported with
its distribution and version without taking the other controllers down. Two distributions
registering the same name do not shadow each other silently: the name is refused with both
sources named (``v2gctl controllers`` lists both). A third-party module is first imported in a
child process (:mod:`v2gctl.controllers.trial_import`), so that one whose import crashes the
interpreter is reported as that plugin's failure instead of ending v2gctl.
"""

from __future__ import annotations

import difflib
import importlib
import os
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from typing import TYPE_CHECKING

from v2gctl.controllers.trial_import import crash_on_import
from v2gctl.errors import ConfigError, PluginError, V2GError

if TYPE_CHECKING:
    from v2gctl.controllers.base import Controller, ControllerContext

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


#: (name, version) per installed distribution folder: each lookup parses the METADATA file
#: (an email-format parse), and a ``compare`` asks about a hundred times.
_ORIGINS: dict[str, tuple[str, str]] = {}


def _origin(ep: EntryPoint) -> tuple[str, str]:
    """(distribution name, version) of an entry point, ``("unknown", "?")`` if not known."""
    dist = getattr(ep, "dist", None)
    if dist is None:
        return "unknown", "?"
    folder = getattr(dist, "_path", None)  # a dist-info folder is named after its version
    key = None if folder is None else str(folder)
    if key in _ORIGINS:
        return _ORIGINS[key]
    metadata = dist.metadata
    origin = metadata["Name"] or "unknown", metadata["Version"] or "?"
    if key is not None:
        _ORIGINS[key] = origin
    return origin


#: (``sys.path`` state, entry points by name) of the last :func:`_grouped` scan.
_GROUPED: tuple[tuple[tuple[str, int | None], ...], dict[str, list[EntryPoint]]] | None = None


#: A folder changed this recently (ns) is scanned again whatever its mtime says: file times
#: tick coarsely, so two changes inside one tick can leave the same mtime.
_SETTLED_NS = 2_000_000_000


def _path_state() -> tuple[tuple[str, int | None], ...] | None:
    """Each ``sys.path`` entry with its modification time: a distribution installed into a
    folder (or a folder added to the path) changes it. importlib.metadata caches a folder's
    listing on the same mtime, so a scan with the same state would find the same entries.
    ``None`` when a folder changed within :data:`_SETTLED_NS` (no state to trust)."""
    state = []
    recent = time.time_ns() - _SETTLED_NS
    for entry in sys.path:
        try:
            mtime = os.stat(entry or ".").st_mtime_ns
        except (OSError, TypeError, ValueError):
            state.append((str(entry), None))
            continue
        if mtime > recent:
            return None
        state.append((entry, mtime))
    return tuple(state)


def _grouped() -> dict[str, list[EntryPoint]]:
    """Entry points by name; the same (name, target, distribution) found twice counts once.

    Scanned once per ``sys.path`` state (:func:`_path_state`): a scan reads every installed
    distribution's entry points (~10 ms here), and a ``compare`` asks once per row."""
    global _GROUPED
    state = _path_state()
    if state is not None and _GROUPED is not None and _GROUPED[0] == state:
        return {name: list(eps) for name, eps in _GROUPED[1].items()}
    found = _scan()
    _GROUPED = None if state is None else (state, found)
    return {name: list(eps) for name, eps in found.items()}


def _scan() -> dict[str, list[EntryPoint]]:
    """:func:`_grouped`'s scan of the installed distributions."""
    found: dict[str, list[EntryPoint]] = {}
    seen: set[tuple[str, str, str]] = set()
    for ep in entry_points(group=GROUP):
        key = (ep.name, ep.value, _origin(ep)[0])
        if key not in seen:
            seen.add(key)
            found.setdefault(ep.name, []).append(ep)
    return found


def available() -> list[str]:
    """Names of every registered controller (nothing is imported)."""
    return sorted(_grouped())


def _check(cls: object, where: str) -> type:
    if not isinstance(cls, type) or not callable(getattr(cls, "act", None)):
        raise PluginError(f"controller {where} is not a class with an act(observation) method")
    return cls


def _load_dotted(name: str) -> type:
    module_name, _, attr = name.partition(":")
    if not module_name or not attr:
        raise ConfigError(f"controller {name!r} is not package.module:Class")
    crash = crash_on_import(module_name)
    if crash:
        raise PluginError(f"controller {name!r}: {crash}")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name and module_name.startswith(exc.name):
            raise ConfigError(
                f"controller {name!r}: no module named {exc.name!r} (is its package installed?)"
            ) from None
        raise PluginError(f"controller {name!r}: cannot import {module_name} ({exc})") from None
    except (Exception, SystemExit) as exc:
        raise PluginError(
            f"controller {name!r}: importing {module_name} failed: {type(exc).__name__}: {exc}"
        ) from None
    if not hasattr(module, attr):
        raise ConfigError(f"controller {name!r}: module {module_name} has no {attr!r}")
    return _check(getattr(module, attr), repr(name))


def _load_entry_point(name: str, ep: EntryPoint) -> type:
    crash = crash_on_import(ep.module)
    if crash:
        raise PluginError(
            "controller {!r} from {} {} failed to load: ".format(name, *_origin(ep)) + crash
        )
    try:
        cls = ep.load()
    except (Exception, SystemExit) as exc:  # a plugin's import must not take the host down
        dist, version = _origin(ep)
        raise PluginError(
            f"controller {name!r} from {dist} {version} failed to load: {type(exc).__name__}: {exc}"
        ) from None
    dist, version = _origin(ep)
    return _check(cls, f"{name!r} ({ep.value} from {dist} {version})")


def _conflict(name: str, eps: list[EntryPoint]) -> ConfigError:
    sources = "; ".join("{} {}".format(*_origin(ep)) + f" ({ep.value})" for ep in eps)
    return ConfigError(
        f"controller name {name!r} is registered by more than one distribution: {sources}; "
        "uninstall one or give package.module:Class"
    )


def load(name: str) -> type:
    """The controller class registered as ``name``, or given as ``package.module:Class``."""
    if ":" in name:
        return _load_dotted(name)
    eps = _grouped()
    if name not in eps:
        names = sorted(eps)
        close = difflib.get_close_matches(name.lower(), names, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ConfigError(
            f"unknown controller {name!r}{hint}; installed: {', '.join(names) or 'none'}"
            " (or give package.module:Class)"
        )
    if len(eps[name]) > 1:
        raise _conflict(name, eps[name])
    return _load_entry_point(name, eps[name][0])


def build(name: str, context: ControllerContext, options: Mapping[str, str]) -> Controller:
    """Load ``name`` and construct it; a plugin's own crash becomes a :class:`PluginError`."""
    cls = load(name)
    try:
        return cls(context, **dict(options))
    except V2GError:
        raise
    except Exception as exc:
        raise PluginError(
            f"controller {name!r} could not be built: {type(exc).__name__}: {exc}"
        ) from None


def describe_controller(controller: object, name: str = "") -> str:
    """``controller 'mine' (my_pkg.mod:Mine from my-dist 1.0)``: whom a failure is about."""
    cls = type(controller)
    target = f"{cls.__module__}:{cls.__qualname__}"
    origin = next(
        ("{} {}".format(*_origin(ep)) for ep in entry_points(group=GROUP) if ep.value == target),
        _distribution_of(cls.__module__),
    )
    source = f"{target} from {origin}" if origin else target
    return f"controller {name or cls.__name__!r} ({source})"


def _distribution_of(module: str) -> str:
    """``dist version`` of the installed distribution holding ``module`` ("" if none)."""
    from importlib.metadata import packages_distributions, version

    dists = packages_distributions().get(module.partition(".")[0], [])
    return f"{dists[0]} {version(dists[0])}" if dists else ""


def describe_all() -> list[ControllerInfo]:
    """Every registered controller with its source and whether it loads."""
    infos = []
    for name, eps in sorted(_grouped().items()):
        for ep in eps:
            dist, version = _origin(ep)
            try:
                if len(eps) > 1:
                    raise _conflict(name, eps)
                cls = _load_entry_point(name, ep)
                loads, error, description = True, "", getattr(cls, "description", "") or ""
            except (PluginError, ConfigError) as exc:
                loads, error, description = False, str(exc), ""
            infos.append(ControllerInfo(name, ep.value, dist, version, loads, error, description))
    return infos
