import os

import numpy as np
import pytest

import v2gctl.engine as engine_module
from v2gctl.engine import RECOVERY_RAMP, FeederEngine, HubModel
from v2gctl.errors import ConfigError, SolveError
from v2gctl.hubs import PAPER_FIVE_HUBS as PAPER_FIVE


def test_compile_keeps_working_directory_and_reads_circuit(ieee34_master):
    cwd = os.getcwd()
    engine = FeederEngine(ieee34_master)
    assert os.getcwd() == cwd
    assert len(engine.node_names) == 95
    assert len(engine.bus_names) == 37
    assert engine.bus_kv_ll("890") == pytest.approx(4.16, rel=1e-3)
    assert engine.bus_kv_ll("844") == pytest.approx(24.9, rel=1e-3)
    assert set(PAPER_FIVE) <= set(engine.three_phase_buses())
    assert "810" not in engine.three_phase_buses()  # single-phase lateral


def test_baseline_mean_voltage_matches_facts(ieee34_master):
    engine = FeederEngine(ieee34_master)
    measured = {}
    for lam in (1.0, 1.5, 3.0):
        engine.set_load_multiplier(lam)
        measured[lam] = engine.solve()
    assert measured[1.0].mean() == pytest.approx(0.9589, abs=5e-4)
    assert measured[1.5].mean() == pytest.approx(0.9077, abs=5e-4)
    assert measured[3.0].mean() == pytest.approx(0.8079, abs=5e-4)
    assert measured[1.5].min() == pytest.approx(0.684, abs=1e-3)


def test_regulators_option_changes_the_answer(ieee34_master):
    neutral = FeederEngine(ieee34_master)
    active = FeederEngine(ieee34_master, regulators=True)
    for e in (neutral, active):
        e.set_load_multiplier(1.5)
    assert active.solve().mean() > neutral.solve().mean() + 0.05


def test_hub_delivers_setpoint_and_raises_voltage(ieee34_master):
    engine = FeederEngine(ieee34_master)
    engine.add_hubs(["890"], HubModel(vminpu=0.5))
    engine.set_load_multiplier(1.5)
    idle = engine.solve()
    engine.set_hub_setpoints([500.0], [400.0])
    supported = engine.solve()
    assert supported.mean() == pytest.approx(0.9462, abs=1e-3)
    np.testing.assert_allclose(engine.hub_output()[0], [500.0, 400.0], rtol=1e-3)
    assert supported.mean() > idle.mean()


def test_default_vminpu_hub_falls_back_to_impedance_at_deep_sag(ieee34_master):
    engine = FeederEngine(ieee34_master)
    engine.add_hubs(["890"])  # OpenDSS default vminpu 0.9
    engine.set_load_multiplier(3.0)
    engine.set_hub_setpoints([500.0], [400.0])
    engine.solve()
    delivered = engine.hub_output()[0, 0]
    assert 150 < delivered < 400  # FACTS.md: about 248 kW instead of 500


def test_diverged_solve_is_recovered_by_ramping(ieee34_master):
    # Swinging the hub at 890 from full injection to full absorption under heavy load
    # diverges when warm-started from the injecting state (seen in FACTS.md).
    engine = FeederEngine(ieee34_master)
    engine.add_hubs(["890"])
    engine.set_load_multiplier(1.5)
    engine.set_hub_setpoints([500.0], [400.0])
    engine.solve()
    engine.set_hub_setpoints([-500.0], [-400.0])
    v = engine.solve()
    assert engine.recoveries == 1
    assert np.all(np.isfinite(v)) and 0.5 < v.mean() < 0.95
    # The engine is healthy afterwards: the next answer equals a fresh engine's.
    engine.set_hub_setpoints([300.0], [200.0])
    fresh = FeederEngine(ieee34_master)
    fresh.add_hubs(["890"])
    fresh.set_load_multiplier(1.5)
    fresh.set_hub_setpoints([300.0], [200.0])
    # Equal to within the power-flow tolerance (warm and cold starts differ ~1e-6 pu).
    np.testing.assert_allclose(engine.solve(), fresh.solve(), atol=1e-5)


def test_unsolvable_case_reports_load_multiplier_and_setpoints(ieee34_master):
    engine = FeederEngine(ieee34_master, max_iterations=1)
    engine.add_hubs(["890"])
    engine.set_load_multiplier(2.5)
    engine.set_hub_setpoints([123.0], [45.0])
    with pytest.raises(SolveError) as info:
        engine.solve()
    message = str(info.value)
    assert "2.5" in message and "123.0 kW" in message and "45.0 kvar" in message


def test_unchanged_state_is_not_solved_twice(ieee34_master):
    engine = FeederEngine(ieee34_master)
    engine.set_load_multiplier(1.2)
    first = engine.solve()
    first[:] = 0.0  # the caller's copy; the cache must not be shared
    again = engine.solve()
    assert again.mean() > 0.9


def test_bad_inputs(ieee34_master, tmp_path):
    with pytest.raises(ConfigError, match="not in feeder"):
        FeederEngine(ieee34_master).bus_kv_ll("nowhere")
    broken = tmp_path / "broken.dss"
    broken.write_text("New Line.x bus1=a bus2=b\n")
    with pytest.raises(ConfigError):
        FeederEngine(broken)
    with pytest.raises(ConfigError, match="vminpu"):
        HubModel(vminpu=1.2)


def test_second_feeder_compiles_with_hubs(ieee34mod2_master):
    engine = FeederEngine(ieee34mod2_master)
    assert len(engine.node_names) == 138
    engine.add_hubs(list(PAPER_FIVE))
    engine.set_load_multiplier(1.5)
    idle = engine.solve().mean()
    engine.set_hub_setpoints([500.0] * 5, [400.0] * 5)
    assert engine.solve().mean() > idle + 0.05


def _solve_at(engine, lam, p, q):
    engine.set_load_multiplier(lam)
    engine.set_hub_setpoints([0.0] * len(p), [0.0] * len(p))
    idle = engine.solve()
    engine.set_hub_setpoints(p, q)
    return idle, engine.solve()


def test_flat_start_is_bit_identical_to_a_fresh_compile(ieee34_master):
    """After solves at other λ and setpoints: OpenDSS keeps the system matrix it built at an
    earlier λ unless told to rebuild it (a plain ``init`` differed by ~4e-7 pu)."""
    rng = np.random.default_rng(7)
    used = FeederEngine(ieee34_master)
    used.add_hubs(["890", "844"])
    for lam in (1.25, *rng.uniform(0.1, 4.0, 3).tolist(), 1.25):  # the first λ again last
        lam = float(lam)
        p, q = rng.uniform(-300, 300, 2).tolist(), rng.uniform(-300, 300, 2).tolist()
        _solve_at(used, float(rng.uniform(0.1, 4.0)), [400.0, 100.0], [-300.0, 50.0])
        used.flat_start()
        fresh = FeederEngine(ieee34_master)
        fresh.add_hubs(["890", "844"])
        for got, want in zip(_solve_at(used, lam, p, q), _solve_at(fresh, lam, p, q), strict=True):
            assert np.array_equal(got, want)


def test_one_context_for_the_engines_life(ieee34_master, monkeypatch):
    """A context per compile is never freed (RSS grew ~2 MB per env reset): hubs added to a
    fresh engine need no second compile, and recompiles and recoveries reuse the context."""
    import opendssdirect

    made = []
    real = opendssdirect.NewContext
    monkeypatch.setattr(opendssdirect, "NewContext", lambda: made.append(1) or real())
    monkeypatch.setattr(engine_module, "_FREE_CONTEXTS", {})  # no pooled context to reuse
    engine = FeederEngine(ieee34_master)
    context = engine._dss
    engine.add_hubs(["890"])
    assert engine.compiles == 1
    engine.set_load_multiplier(1.5)
    engine.set_hub_setpoints([500.0], [400.0])
    engine.solve()
    engine.set_hub_setpoints([-500.0], [-400.0])
    engine.solve()  # diverges warm: recovered from the flat start, no compile
    assert engine.recoveries == 1 and engine.compiles == 1
    engine.add_hubs(["890", "844"])  # a new hub set on a solved engine recompiles
    engine.recompile()
    assert engine.compiles == 3 and engine._dss is context and len(made) == 1
    assert len(engine.node_names) == 95 and engine.solve().mean() > 0.85


def test_hubs_added_in_place_equal_a_recompiled_engine(ieee34_master):
    in_place = FeederEngine(ieee34_master)
    in_place.add_hubs(list(PAPER_FIVE))
    rebuilt = FeederEngine(ieee34_master)
    rebuilt.add_hubs(["890"])
    rebuilt.add_hubs(list(PAPER_FIVE))  # hubs already present: a real recompile
    assert (in_place.compiles, rebuilt.compiles) == (1, 2)
    for lam in (1.5, 3.0):
        got = _solve_at(in_place, lam, [500.0] * 5, [400.0] * 5)
        want = _solve_at(rebuilt, lam, [500.0] * 5, [400.0] * 5)
        assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True))


def test_recovery_from_the_flat_start_equals_one_from_a_recompile(ieee34_master):
    """The diverged case above, recovered without compiling, bit for bit as a fresh engine
    ramping to the same setpoints (what the recovery did by recompiling)."""
    engine = FeederEngine(ieee34_master)
    engine.add_hubs(["890"])
    engine.set_load_multiplier(1.5)
    engine.set_hub_setpoints([500.0], [400.0])
    engine.solve()
    engine.set_hub_setpoints([-500.0], [-400.0])
    recovered = engine.solve()
    assert (engine.recoveries, engine.compiles) == (1, 1)
    fresh = FeederEngine(ieee34_master)
    fresh.add_hubs(["890"])
    fresh.set_load_multiplier(1.5)
    for fraction in (0.0, *RECOVERY_RAMP):
        fresh.set_hub_setpoints([-500.0 * fraction], [-400.0 * fraction])
        ramped = fresh.solve()
    assert fresh.recoveries == 0 and np.array_equal(recovered, ramped)


def test_voltages_read_from_the_buffer_equal_the_public_call(ieee34_master):
    engine = FeederEngine(ieee34_master)
    engine.set_load_multiplier(2.0)
    v = engine.solve()
    assert v.dtype == np.float64
    assert np.array_equal(v, np.asarray(engine._dss.Circuit.AllBusMagPu(), dtype=float))


def test_each_read_of_the_kept_buffer_view_is_its_own_current_copy(ieee34_master):
    """The reader keeps a view of the library's result buffer while its address and length
    stay: every read must still be the voltages of that solve (after other solves, hubs
    added, a recompile, another engine's reads), and a copy the caller may keep."""
    engine, other = FeederEngine(ieee34_master), FeederEngine(ieee34_master)
    public = engine._dss.Circuit.AllBusMagPu
    reads = []
    for step, lam in enumerate((0.5, 2.0, 3.5)):
        engine.set_load_multiplier(lam)
        other.set_load_multiplier(4.0 - lam)
        other.solve()
        if step == 1:
            engine.add_hubs(["890"])
        if step == 2:
            engine.recompile()
            engine.set_load_multiplier(lam)
        v = engine.solve()
        assert np.array_equal(v, np.asarray(public(), dtype=float)), lam
        reads.append((v, v.copy()))
        v[:] = -1.0  # the caller's copy: the next read must not see it
    for kept, at_read in reads[:-1]:
        assert kept.min() == -1.0 and at_read.min() > 0.0


def test_a_collected_engines_context_is_reused_with_identical_answers(
    ieee34_master, ieee34mod2_master, monkeypatch
):
    """OpenDSS never returns a disposed context's memory (IEEE 8500: ~32 MB a simulator built
    in a loop): a collected engine's context goes to the next engine, cleared, and that
    engine answers exactly as one in a new context."""
    import gc

    monkeypatch.setattr(engine_module, "_FREE_CONTEXTS", {})
    fresh = FeederEngine(ieee34_master)
    fresh.add_hubs(list(PAPER_FIVE))
    want = _solve_at(fresh, 2.5, [400.0] * 5, [100.0] * 5)
    other = FeederEngine(ieee34mod2_master, regulators=True)  # another circuit and settings
    other.add_hubs(["890"])
    _solve_at(other, 3.0, [500.0], [-400.0])
    context = other._dss
    del other
    gc.collect()
    reused = FeederEngine(ieee34_master)
    assert reused._dss is context
    reused.add_hubs(list(PAPER_FIVE))
    for got, exp in zip(_solve_at(reused, 2.5, [400.0] * 5, [100.0] * 5), want, strict=True):
        assert np.array_equal(got, exp)
    assert reused.node_names == fresh.node_names


def test_one_hub_setpoint_keeps_idle_state_and_kept_lists_true(ieee34_master):
    """``set_hub_setpoint`` (the sensitivity probes) must update what ``hubs_idle`` and the
    unchanged-setpoint check read, or idling the hubs afterwards would be skipped."""
    engine = FeederEngine(ieee34_master)
    engine.add_hubs(["890", "844"], HubModel(vminpu=0.5))
    engine.set_load_multiplier(1.5)
    idle = engine.solve()
    assert engine.hubs_idle
    engine.set_hub_setpoint(1, 300.0, 0.0)
    assert not engine.hubs_idle
    supported = engine.solve()
    assert supported.mean() > idle.mean()
    np.testing.assert_allclose(engine.hub_output()[1], [300.0, 0.0], rtol=1e-3, atol=1e-3)
    engine.set_hub_setpoints(np.zeros(2), np.zeros(2))  # must not be taken as unchanged
    assert engine.hubs_idle
    # Idled again (the supported voltages are ~1e-2 pu higher; a re-solve from the last
    # state lands within the solver's tolerance of the first).
    np.testing.assert_allclose(engine.solve(), idle, atol=1e-9)
