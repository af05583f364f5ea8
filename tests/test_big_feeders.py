"""IEEE 123 and IEEE 8500 as shipped feeders: found, solvable, with the engine's solver settings."""

import numpy as np
import pytest

from v2gctl.engine import MAX_CONTROL_ITERATIONS, FeederEngine
from v2gctl.errors import ConfigError, SolveError
from v2gctl.metrics import day_summary, metric_node_indices
from v2gctl.resources import resolve_feeder, shipped_dir
from v2gctl.simulation import DaySimulator, Scenario

#: One hub per feeder, and the load scale its docs recommend for the shipped days.
FEEDERS = {"ieee34": ("890", 1.0), "ieee123": ("60", 1.0), "ieee8500": ("m1026891", 0.4)}


@pytest.mark.parametrize(
    "name, master", [("ieee123", "IEEE123Master.dss"), ("IEEE8500", "Master.dss")]
)
def test_shipped_feeders_are_found_with_their_licence(name, master):
    path = resolve_feeder(name)
    assert path.name == master and path.is_file()
    assert (path.parent / "LICENSE-electricdss-tst.txt").is_file()
    assert "electricdss-tst" in (path.parent / "README.md").read_text()
    assert path.parent.parent == shipped_dir("feeders").resolve()


def test_ieee123_compiles_with_its_circuit():
    engine = FeederEngine(resolve_feeder("ieee123"))
    assert (len(engine.bus_names), len(engine.node_names)) == (132, 278)
    assert engine.bus_kv_ll("60") == pytest.approx(4.16, rel=1e-3)


def test_solver_settings_reach_opendss():
    engine = FeederEngine(resolve_feeder("ieee123"), regulators=True, max_tap_change=1)
    assert engine._dss.Solution.MaxControlIterations() == MAX_CONTROL_ITERATIONS
    regs = engine._dss.RegControls
    for i in range(1, regs.Count() + 1):
        regs.Idx(i)
        assert regs.MaxTapChange() == 1
    own = FeederEngine(resolve_feeder("ieee123"), regulators=True, max_control_iterations=30)
    assert own._dss.Solution.MaxControlIterations() == 30
    own._dss.RegControls.First()
    assert own._dss.RegControls.MaxTapChange() == 16  # the feeder's (OpenDSS's) own


@pytest.mark.parametrize(
    "kw, message",
    [
        ({"max_control_iterations": 0}, "max_control_iterations 0 must be in [1, 10000]"),
        ({"max_tap_change": 40}, "max_tap_change 40 must be in [1, 32]"),
    ],
)
def test_bad_solver_settings_are_config_errors(ieee34_master, kw, message):
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        FeederEngine(ieee34_master, **kw)


@pytest.mark.slow
def test_8500_regulators_need_more_than_the_default_control_iterations():
    """The bug: OpenDSS's 10 control iterations fail on the first hour; the default converges."""
    master = resolve_feeder("ieee8500")
    bare = FeederEngine(master, regulators=True, max_control_iterations=10)
    bare.set_load_multiplier(0.18)  # the mild day's hour 0 at the documented scale 0.4
    with pytest.raises(SolveError, match=r"load multiplier 0\.18 .*max_control_iterations=10"):
        bare.solve()
    engine = FeederEngine(master, regulators=True)
    engine.set_load_multiplier(0.18)
    assert 0.95 < engine.solve().mean() < 1.1


@pytest.mark.slow
@pytest.mark.parametrize("feeder", sorted(FEEDERS))
def test_every_feeder_runs_both_days_with_and_without_regulators(feeder):
    hub, scale = FEEDERS[feeder]
    for profile in ("mild", "aggressive"):
        for regulators in (False, True):
            scenario = Scenario(
                feeder=feeder,
                profile=profile,
                hubs=(hub,),
                regulators=regulators,
                ev_constraints=False,
                load_scale=scale,
            )
            sim = DaySimulator(scenario)
            result = sim.run(sim.make_controller("droop"), name="droop")
            v = result.voltage_matrix
            assert np.isfinite(v).all() and 0.5 < v.mean() < 1.1, (profile, regulators)
    if feeder == "ieee8500":  # the secondaries hold the worst node unless left out
        kv = sim.engine.node_base_kv_ll()
        everything = day_summary(v, result.node_names)
        primary = metric_node_indices("primary", kv)
        assert kv[result.node_names.index(everything["worst_node"])] < 1.0
        chosen = day_summary(v[:, primary], [result.node_names[i] for i in primary])
        assert kv[result.node_names.index(chosen["worst_node"])] >= 1.0


@pytest.mark.slow
def test_recovery_path_on_the_8500_node_feeder():
    """Taps held, the unscaled aggressive day diverges once; recompiling and ramping recovers."""
    sim = DaySimulator(
        Scenario(feeder="ieee8500", profile="aggressive", hubs=("m1026891",), ev_constraints=False)
    )
    result = sim.run(sim.make_controller("none"), name="none")
    assert sim.engine.recoveries >= 1
    assert np.isfinite(result.voltage_matrix).all()
    assert result.summary["violation_hours"] >= 17
