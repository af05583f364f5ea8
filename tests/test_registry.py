"""The controller registry: entry points, dotted names, did-you-mean, broken plugins."""

from __future__ import annotations

import sys

import pytest

from v2gctl.controllers import registry
from v2gctl.controllers.droop import CoordinatedDroop, Droop
from v2gctl.controllers.none import NoControl
from v2gctl.errors import ConfigError, PluginError

GOOD = """
import numpy as np
from v2gctl.controllers.base import Controller

class Half(Controller):
    description = "every hub at half output"

    def act(self, observation):
        return np.full((self.context.n_hubs, 2), 0.5)
"""


def test_built_ins_are_entry_points_like_any_plugin():
    assert {"none", "droop", "droop-coord"} <= set(registry.available())
    assert registry.load("none") is NoControl
    assert registry.load("droop") is Droop
    assert registry.load("droop-coord") is CoordinatedDroop
    infos = {i.name: i for i in registry.describe_all()}
    assert infos["droop"].loads and infos["droop"].distribution == "v2gctl"
    assert infos["droop"].target == "v2gctl.controllers.droop:Droop"
    assert infos["droop"].description == Droop.description


def test_dotted_names():
    assert registry.load("v2gctl.controllers.droop:Droop") is Droop
    with pytest.raises(
        ConfigError, match=r"no module named 'nosuchpkg' \(is its package installed"
    ):
        registry.load("nosuchpkg.mod:Thing")
    with pytest.raises(ConfigError, match="has no 'Missing'"):
        registry.load("v2gctl.controllers.droop:Missing")
    with pytest.raises(PluginError, match="not a class with an act"):
        registry.load("v2gctl.controllers.droop:PAPER")
    with pytest.raises(ConfigError, match=r"not package\.module:Class"):
        registry.load(":Droop")


@pytest.mark.parametrize(
    ("typo", "meant"), [("drop", "droop"), ("Droop", "droop"), ("non", "none")]
)
def test_unknown_name_lists_installed_with_did_you_mean(typo, meant):
    with pytest.raises(ConfigError) as info:
        registry.load(typo)
    message = str(info.value)
    assert f"unknown controller {typo!r} (did you mean {meant!r}?)" in message
    assert "installed: " in message and "droop-coord" in message


def test_no_did_you_mean_for_a_name_far_from_all():
    with pytest.raises(ConfigError) as info:
        registry.load("quantum-annealer")
    assert "did you mean" not in str(info.value)


def test_third_party_plugin_loads_and_only_what_is_asked_for_is_imported(plugin_dist):
    plugin_dist(
        "acme-v2g",
        "1.2.3",
        {"acme_half": GOOD, "acme_other": "raise RuntimeError('must not be imported')\n"},
        {"half": "acme_half:Half", "other": "acme_other:Other"},
    )
    cls = registry.load("half")
    assert cls.__name__ == "Half" and "acme_other" not in sys.modules
    info = {i.name: i for i in registry.describe_all()}["half"]
    assert (info.distribution, info.version, info.loads) == ("acme-v2g", "1.2.3", True)


@pytest.mark.parametrize(
    ("source", "error"),
    [
        ("raise ImportError('needs libfoo')\n", "ImportError: needs libfoo"),
        ("import sys\nsys.exit(3)\n", "SystemExit: 3"),
        ("Broken = 42\n", "not a class with an act"),
    ],
)
def test_broken_plugin_is_reported_with_distribution_and_the_rest_still_work(
    plugin_dist, source, error
):
    module = f"broken_{abs(hash(source))}"
    plugin_dist("broken-ctl", "0.0.1", {module: source}, {"broken": f"{module}:Broken"})
    with pytest.raises(PluginError) as info:
        registry.load("broken")
    assert error in str(info.value)
    infos = {i.name: i for i in registry.describe_all()}
    assert not infos["broken"].loads
    assert "broken-ctl 0.0.1" in infos["broken"].error and error in infos["broken"].error
    assert infos["droop"].loads and infos["none"].loads
    assert registry.load("droop") is Droop


def test_a_name_registered_twice_is_refused_with_both_sources(plugin_dist):
    plugin_dist("squatter", "9.9", {"squat": GOOD}, {"none": "squat:Half"})
    with pytest.raises(ConfigError) as info:
        registry.load("none")
    assert "squatter 9.9" in str(info.value) and "v2gctl" in str(info.value)
    rows = [i for i in registry.describe_all() if i.name == "none"]
    assert {r.distribution for r in rows} == {"v2gctl", "squatter"}
    assert not any(r.loads for r in rows)


def test_build_turns_a_plugin_crash_into_a_plugin_error(plugin_dist):
    source = GOOD + "\nclass Crash(Half):\n    def __init__(self, context, **o):\n        1 / 0\n"
    plugin_dist("crashy", "1.0", {"crashy_mod": source}, {"crash": "crashy_mod:Crash"})
    with pytest.raises(PluginError, match="'crash' could not be built: ZeroDivisionError"):
        registry.build("crash", None, {})
    with pytest.raises(ConfigError, match="curve='x'"):  # a ConfigError passes through as is
        registry.build("droop", None, {"curve": "x"})


def test_an_upgraded_plugin_reports_its_new_version_in_the_same_process(plugin_dist):
    """The registry keeps each distribution's name and version once read (a ``compare`` asks
    about a hundred times); an upgrade in place installs a new dist-info folder, so it is seen."""
    import shutil

    root = plugin_dist("acme-up", "1.0", {"acme_up": GOOD}, {"up": "acme_up:Half"})
    assert {i.name: i for i in registry.describe_all()}["up"].version == "1.0"
    shutil.rmtree(root / "acme_up-1.0.dist-info")
    plugin_dist("acme-up", "2.0", {}, {"up": "acme_up:Half"})
    assert {i.name: i for i in registry.describe_all()}["up"].version == "2.0"


def test_entry_points_are_scanned_once_per_path_state(plugin_dist, monkeypatch):
    """A ``compare`` looks a controller up per row: one scan serves them while no folder on
    ``sys.path`` changes; a distribution installed into one (its mtime moves) is seen."""
    import os

    root = plugin_dist("acme-once", "1.0", {"acme_once": GOOD}, {"once": "acme_once:Half"})
    assert registry._path_state() is None  # a folder on the path changed just now: no cache
    # From here on only the mtimes decide (another path folder touched meanwhile, such as
    # the working directory, must not turn the cache off in this test).
    monkeypatch.setattr(registry, "_SETTLED_NS", 0)
    scans = []
    scan = registry._scan
    monkeypatch.setattr(registry, "_scan", lambda: scans.append(1) or scan())
    os.utime(root, ns=(1_000_000_000, 1_000_000_000))  # long settled
    assert "once" in registry.available()
    assert registry.load("once").__name__ == "Half"
    assert "once" in registry.available()
    assert len(scans) == 1
    plugin_dist("acme-twice", "1.0", {"acme_twice": GOOD}, {"twice": "acme_twice:Half"})
    assert registry.load("twice").__name__ == "Half"  # the folder's mtime moved: rescanned
    assert len(scans) == 2
    os.utime(root, ns=(2_000_000_000, 2_000_000_000))
    assert {"once", "twice"} <= set(registry.available())
    assert registry.available() == registry.available()
    assert len(scans) == 3  # the new mtime once, then the cache
