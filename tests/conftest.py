"""Shared fixtures: engines and simulators are cheap (a compile is ~7 ms) but tests reuse them."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, settings

from v2gctl.resources import resolve_feeder

# CI and this machine are shared 2-core boxes: a loaded core makes hypothesis's input
# generation "too slow" and trips its deadline without any test being wrong (seen: 8 inputs of
# a 24x3 float array in 1 s at load 8). The properties are unchanged; only timing checks go.
settings.register_profile(
    "shared-machine", deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile("shared-machine")


@pytest.fixture(scope="session")
def ieee34_master():
    return resolve_feeder("ieee34")


@pytest.fixture(scope="session")
def ieee34mod2_master():
    return resolve_feeder("ieee34mod2")


@pytest.fixture
def plugin_dist(tmp_path, monkeypatch):
    """Write a tiny third-party distribution (modules + dist-info) and put it on sys.path.

    ``make(dist, version, modules, controllers)``: ``modules`` maps module names to source,
    ``controllers`` entry-point names to ``module:Class``. Returns the folder (for PYTHONPATH).
    """
    import sys

    root = tmp_path / "site"
    root.mkdir()
    monkeypatch.syspath_prepend(str(root))

    def make(dist: str, version: str, modules: dict, controllers: dict):
        for name, source in modules.items():
            (root / f"{name}.py").write_text(source)
            monkeypatch.delitem(sys.modules, name, raising=False)
        info = root / f"{dist.replace('-', '_')}-{version}.dist-info"
        info.mkdir()
        (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: {version}\n")
        lines = "".join(f"{k} = {v}\n" for k, v in controllers.items())
        (info / "entry_points.txt").write_text(f"[v2gctl.controllers]\n{lines}")
        return root

    return make


@pytest.fixture(scope="session")
def aggressive_five_hub_compare(tmp_path_factory):
    """``compare --profile aggressive --hubs 890,844,832,830,860`` with every built-in
    controller, saved to a folder: ``(comparison, folder)``. The baseline collapses (a node
    below 0.5 pu), so it also exercises the collapse warning. ~13 s, shared by the figure and
    report tests."""
    from v2gctl.comparison import run_comparison, save_comparison
    from v2gctl.hubs import PAPER_FIVE_HUBS
    from v2gctl.simulation import Scenario

    folder = tmp_path_factory.mktemp("aggressive-five")
    scenario = Scenario(profile="aggressive", hubs=PAPER_FIVE_HUBS)
    comparison = run_comparison(scenario, ["none", "sac", "droop", "droop-coord", "oracle"])
    save_comparison(comparison, folder)
    return comparison, folder


@pytest.fixture(scope="session")
def paper_none_droop_comparisons():
    """``reproduction.run_all(["none", "droop"])``: the paper's four scenarios (hub 890 or five
    hubs, mild or aggressive) with ``none`` and ``droop``, EV constraints off and on. Computed
    once per session: the reproduction record's test renders it three times and the report
    tests save its five-hub mild comparison (the same days, so the same rows)."""
    from v2gctl import reproduction

    return reproduction.run_all(["none", "droop"])


@pytest.fixture
def train_twice(tmp_path):
    """Run ``v2gctl ARGS --output tmp/a`` and ``tmp/b``; return both actors' state dicts (the
    reproducibility tests compare them tensor for tensor)."""
    import torch
    from click.testing import CliRunner

    from v2gctl.cli import main

    def run(args: list[str]) -> list[dict]:
        weights = []
        for name in ("a", "b"):
            result = CliRunner().invoke(main, [*args, "--output", str(tmp_path / name)])
            assert result.exit_code == 0, result.output
            weights.append(torch.load(tmp_path / name / "policy.pt", weights_only=True))
        return weights

    return run


@pytest.fixture
def fresh_planner():
    """``make(sim, **options)``: a DayPlanner of ``sim``'s day on its own, freshly compiled
    engine, with the scenario's fleet at seed 0 (two of them solve alike, bit for bit)."""
    from v2gctl.optimal.forecast import planning_engine
    from v2gctl.optimal.plan import DayPlanner
    from v2gctl.supply import make_supply

    def make(sim, **options):
        ctx = sim.context()
        supply = lambda: make_supply(ctx.hubs, ctx.fleet, seed=0)  # noqa: E731
        return DayPlanner(
            planning_engine(ctx), sim.profile, sim.p_max, sim.q_max, supply, **options
        )

    return make
