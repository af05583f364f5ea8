"""The planner's solver layer: the lazy HiGHS LP is the full LP, caches change nothing."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from v2gctl.engine import FeederEngine, HubModel
from v2gctl.optimal import sensitivity
from v2gctl.optimal.sensitivity import SecantJacobian, SensitivityCache, jacobian, solve_at
from v2gctl.optimal.slp import EQUAL_TOL, POLYGON, HourLimits, HourLP, solve_hour


@pytest.fixture(scope="module")
def engine(ieee34_master):
    eng = FeederEngine(ieee34_master)
    eng.add_hubs(["890", "844", "860"], HubModel(vminpu=0.9))
    return eng


def _full_lp_violation(jac, v, x, target, cap, lo, hi, s_cap) -> float:
    """Stage 1 over every row at once (scipy, dense): the least linearised violation."""
    n_nodes, m = jac.shape
    n = m // 2
    # Variables: y (m), s, o (one per node).
    c = np.concatenate([np.zeros(m), [1.0], np.ones(n_nodes)])
    rows = [np.concatenate([-jac.mean(axis=0), [-1.0], np.zeros(n_nodes)])]
    rhs = [v.mean() - target - jac.mean(axis=0) @ x]
    for i in range(n_nodes):
        r = np.concatenate([jac[i], [0.0], -np.eye(n_nodes)[i]])
        rows.append(r)
        rhs.append(cap[i] - v[i] + jac[i] @ x)
    angles = np.linspace(0.0, 2.0 * np.pi, POLYGON, endpoint=False)
    for h in range(n):
        for a in angles:
            r = np.zeros(m + 1 + n_nodes)
            r[h], r[n + h] = np.cos(a), np.sin(a)
            rows.append(r)
            rhs.append(s_cap[h] * np.cos(np.pi / POLYGON))
    bounds = [(float(a), float(b)) for a, b in zip(lo, hi, strict=True)]
    bounds += [(0.0, None)] * (1 + n_nodes)
    res = linprog(c, A_ub=np.array(rows), b_ub=np.array(rhs), bounds=bounds, method="highs")
    assert res.status == 0
    return float(res.fun)


@settings(
    max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(lam=st.floats(0.3, 3.0), share=st.floats(0.05, 1.0), target=st.floats(0.9, 1.0))
def test_lazy_lp_reaches_the_full_lps_optimum(engine, lam, share, target):
    engine.set_load_multiplier(lam)
    n = 3
    x = np.array([100.0, 50.0, 0.0, 30.0, -20.0, 0.0])
    v = solve_at(engine, x)
    s_cap = np.full(n, 600.0 * share)
    limits = HourLimits(
        np.zeros(n), np.full(n, 500.0), np.full(n, 400.0), s_cap=s_cap, eta=0.95, apparent=True
    )
    lo, hi = limits.box()
    jac = jacobian(engine, x, v, lo, hi)
    cap = np.maximum(1.05, v - 0.01)  # some nodes start above their cap
    y = HourLP(limits).step(jac, v, x, target, cap, lo, hi)
    assert y is not None
    best = _full_lp_violation(jac, v, x, target, cap, lo, hi, s_cap)
    # y is feasible for every row (polygon included) and as good as the full LP's optimum.
    assert (np.hypot(y[:n], y[n:]) <= s_cap + 1e-6).all()
    model = v + jac @ (y - x)
    got = max(0.0, target - model.mean()) + np.clip(model - cap, 0.0, None).sum()
    # HiGHS meets each row to its feasibility tolerance (1e-7), so the sum over the nodes
    # may exceed by that per node: far below the SLP's own tolerance.
    assert got <= best + 1e-7 * len(v)


def test_sensitivity_cache_measures_each_point_once(engine):
    engine.set_load_multiplier(1.4)
    x = np.array([200.0, 0.0, 100.0, 0.0, 50.0, 0.0])
    v = solve_at(engine, x)
    lo, hi = HourLimits(np.zeros(3), np.full(3, 500.0), np.full(3, 400.0)).box()
    cache = SensitivityCache()
    first = cache.jacobian(engine, x, v, lo, hi)
    assert cache.jacobian(engine, x, v, lo, hi) is first
    assert (cache.hits, cache.misses) == (1, 1)
    assert first == pytest.approx(jacobian(engine, x, v, lo, hi), abs=1e-6)
    engine.set_load_multiplier(1.5)  # another λ is another point
    cache.jacobian(engine, x, solve_at(engine, x), lo, hi)
    assert cache.misses == 2


@settings(max_examples=6, deadline=None)
@given(lam=st.floats(0.3, 3.0), hub=st.integers(0, 2), dp=st.floats(-50.0, 50.0))
def test_probe_solve_is_the_set_solve_restore_path_to_the_bit(ieee34_master, lam, hub, dp):
    """A Jacobian's probe (one hub moved for one solve, then back) gives the bits of setting
    it, solving and setting it back, and leaves the engine where that path leaves it."""
    engines = []
    for _ in range(2):
        eng = FeederEngine(ieee34_master)
        eng.add_hubs(["890", "844", "860"], HubModel(vminpu=0.9))
        eng.set_load_multiplier(lam)
        solve_at(eng, np.array([100.0, 50.0, 0.0, 30.0, -20.0, 0.0]))
        engines.append(eng)
    fast, slow = engines
    x = np.array([100.0, 50.0, 0.0, 30.0, -20.0, 0.0])
    p0, q0 = x[hub], x[3 + hub]
    got = fast.solve_probe(hub, p0 + dp, q0 + 4.0)
    slow.set_hub_setpoint(hub, p0 + dp, q0 + 4.0)
    want = slow.solve()
    slow.set_hub_setpoint(hub, p0, q0)
    assert got.tobytes() == want.tobytes()
    # Back at x, and the next solve starts from the same state on both.
    assert fast.solve().tobytes() == slow.solve().tobytes()
    assert fast.solve().tobytes() == solve_at(fast, x).tobytes()


def test_one_hub_setpoint_equals_setting_all(engine):
    engine.set_load_multiplier(1.0)
    x = np.array([120.0, 80.0, 0.0, 10.0, 0.0, 40.0])
    solve_at(engine, np.zeros(6))
    engine.set_hub_setpoint(0, 120.0, 10.0)
    engine.set_hub_setpoint(1, 80.0, 0.0)
    engine.set_hub_setpoint(2, 0.0, 40.0)
    one = engine.solve()
    assert solve_at(engine, x) == pytest.approx(one, abs=1e-9)


def test_fleet_copy_is_independent_and_equal():
    from v2gctl.simulation import DaySimulator, Scenario
    from v2gctl.supply import make_supply

    ctx = DaySimulator(Scenario(hubs=("890", "844"))).make_controller("none").context
    supply = make_supply(ctx.hubs, ctx.fleet, seed=3)

    def hour(s, h, p):
        s.start_hour(h, 0.6, 1.0)
        s.commit(s.limit(np.full(2, p), np.zeros(2)), 1.0)

    for h in range(8):
        hour(supply, h, 150.0)
    twin = copy.deepcopy(supply)
    before = supply.summary()
    for h in range(8, 16):
        hour(twin, h, 200.0)
    assert supply.summary() == before  # the original did not move
    replay = copy.deepcopy(supply)
    for h in range(8, 16):
        hour(replay, h, 200.0)
    assert replay.summary() == twin.summary()


@pytest.fixture(scope="module")
def five_hubs(ieee34_master):
    eng = FeederEngine(ieee34_master)
    eng.add_hubs(["890", "844", "832", "830", "860"], HubModel(vminpu=0.9))
    return eng


def _five_hub_limits(ev: bool) -> HourLimits:
    p, q = np.full(5, 500.0), np.full(5, 400.0)
    if not ev:  # rated hubs: they may charge as well as discharge
        return HourLimits(-p, p, q)
    s_cap = np.array([1400.0, 400.0, 900.0, 1600.0, 900.0])  # a fleet's share per hub
    return HourLimits(np.zeros(5), p, q, s_cap=s_cap, eta=0.96, apparent=True)


@pytest.mark.parametrize("ev", [False, True], ids=["grid", "ev"])
@pytest.mark.parametrize("lam", [1.35, 1.65, 1.8, 2.1, 2.28, 2.46])
def test_hour_slp_converges_before_its_cap(five_hubs, lam, ev):
    """The five-hub aggressive day's hours (before, several stopped at the 25-iteration cap,
    zigzagging on the target mean, up to 5 % above their 500-iteration cost): the SLP stops
    by itself, and its default run ends where a 500-iteration run ends (cost within 0.1 %,
    violation within EQUAL_TOL)."""
    five_hubs.set_load_multiplier(lam)
    cap = np.maximum(1.05, solve_at(five_hubs, np.zeros(10)))
    limits = _five_hub_limits(ev)
    sol = solve_hour(five_hubs, limits, 0.9503, cap)
    ref = solve_hour(five_hubs, limits, 0.9503, cap, max_iterations=500)
    assert ref.iterations < 50
    assert sol.violation <= ref.violation + EQUAL_TOL
    assert sol.violation <= 3 * EQUAL_TOL  # each of these hours can reach the target
    assert sol.cost <= ref.cost * 1.001 + 1e-3


def test_carried_jacobian_reproduces_its_step_and_predicts_the_next(five_hubs):
    """Broyden's update of a measured Jacobian along an accepted step reproduces that step's
    OpenDSS change exactly and predicts the next step within 5 % of its change (largest
    node): nearer the measured Jacobian there than the one it was carried from."""
    five_hubs.set_load_multiplier(2.8)
    lo, hi = _five_hub_limits(False).box()
    x0 = np.array([100.0, 50.0, 80.0, 0.0, 120.0, 40.0, 0.0, 60.0, 20.0, 30.0])
    v0 = solve_at(five_hubs, x0)
    secant = SecantJacobian(SensitivityCache())
    j0 = secant.at(five_hubs, x0, v0, lo, hi).copy()
    x1 = x0 + np.array([60.0, 40.0, 50.0, 30.0, 40.0, 30.0, 20.0, 30.0, 10.0, 20.0])
    v1 = solve_at(five_hubs, x1)
    secant.moved(x1 - x0, v1 - v0, violation=0.5)  # far from its target
    j1 = secant.at(five_hubs, x1, v1, lo, hi)
    assert not secant.measured and secant.carried == 1
    assert j1 @ (x1 - x0) == pytest.approx(v1 - v0, abs=1e-12)
    dx = np.array([40.0, 30.0, 20.0, 40.0, 30.0, 10.0, 30.0, 20.0, 30.0, 10.0])
    dv = solve_at(five_hubs, x1 + dx) - v1
    assert np.max(np.abs(j1 @ dx - dv)) <= 0.05 * np.max(np.abs(dv))
    measured = jacobian(five_hubs, x1, v1, lo, hi)
    assert np.abs(j1 - measured).max() < np.abs(j0 - measured).max()
    # On the target (violation below SECANT_VIOLATION) the next point measures its own.
    secant.moved(dx, dv, violation=0.0)
    assert secant.jac is None
    misses = secant.cache.misses
    secant.at(five_hubs, x1 + dx, v1 + dv, lo, hi)
    assert secant.measured and secant.cache.misses == misses + 1
    assert not secant.remeasure()  # a stop on it stands


def test_carried_jacobians_reach_the_measured_answer(five_hubs, monkeypatch):
    """The planner's maximised-mean hours (target 2 pu: never reached, the hour climbs all
    the way) on carried Jacobians end where measuring at every point ends (violation within
    EQUAL_TOL, cost within 0.1 %). (Not always in fewer solves: from idle here they take
    306 against 254; in the day planner, from its points, 1815 -> 1647 a day.)"""
    limits = _five_hub_limits(False)
    solves = {}
    for carry in (True, False):
        if not carry:
            monkeypatch.setattr(sensitivity, "SECANT_VIOLATION", np.inf)  # never carried
        for lam in (1.35, 1.8, 2.1):
            five_hubs.set_load_multiplier(lam)
            cap = np.maximum(1.05, solve_at(five_hubs, np.zeros(10)))
            solves[carry, lam] = solve_hour(five_hubs, limits, 2.0, cap)
    for lam in (1.35, 1.8, 2.1):
        sol, ref = solves[True, lam], solves[False, lam]
        assert sol.violation <= ref.violation + EQUAL_TOL
        assert sol.cost <= ref.cost * 1.001 + 1e-3


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), scale=st.floats(1e-3, 1e3))
def test_broyden_update_is_the_least_change_that_fits_the_step(seed, scale):
    """The carried Jacobian reproduces the step's voltage change and is unchanged on every
    direction orthogonal to the step (Broyden's least-change secant update)."""
    rng = np.random.default_rng(seed)
    jac = rng.normal(size=(12, 6)) * 1e-4
    dx, dv = rng.normal(size=6) * scale, rng.normal(size=12) * 1e-4 * scale
    secant = SecantJacobian(SensitivityCache(), tolerance=np.inf)
    secant.jac = jac.copy()
    secant.moved(dx, dv, violation=1.0)
    assert secant.carried == 1 and not secant.measured
    assert secant.jac @ dx == pytest.approx(dv, rel=1e-9, abs=1e-12 * scale)
    w = rng.normal(size=6)
    w -= (w @ dx) / (dx @ dx) * dx  # orthogonal to the step
    assert secant.jac @ w == pytest.approx(jac @ w, rel=1e-9, abs=1e-15)
