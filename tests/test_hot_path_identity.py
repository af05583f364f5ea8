"""The hot path's shortcuts give the very bits of the plain computation they replace.

Each shortcut (day metrics in one pass, idle requests, the calendar step reused while SOC
holds, a day without V2G energy) is compared, byte for byte, with the formula it skips.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from v2gctl.fleet import ageing
from v2gctl.fleet.config import load_fleet
from v2gctl.fleet.supply import FleetSupply
from v2gctl.hubs import Hub
from v2gctl.metrics import COLLAPSE_PU, V_MAX, V_MIN, day_metrics
from v2gctl.supply import Dispatch, RatedSupply, is_idle

# Voltages on a coarse grid, so that ties (two nodes or hours equally bad) are common.
_VOLTS = hnp.arrays(
    float,
    st.tuples(st.integers(1, 6), st.integers(1, 7)),
    elements=st.sampled_from([0.4, 0.9, 0.95, 0.97, 1.0, 1.05, 1.06]),
)


def _plain_summary(v: np.ndarray, names: list[str]) -> dict:
    """The summary as it was computed before it shared the hourly reductions."""
    hourly_mean = v.mean(axis=1)
    hour, node = np.unravel_index(np.argmax(np.maximum(V_MIN - v, v - V_MAX)), v.shape)
    outside = (v < V_MIN) | (v > V_MAX)
    return {
        "mean": round(float(hourly_mean.mean()), 6),
        "min": round(float(hourly_mean.min()), 6),
        "max": round(float(hourly_mean.max()), 6),
        "violation_hours": int((hourly_mean < V_MIN).sum()),
        "node_min_pu": round(float(v.min()), 6),
        "node_max_pu": round(float(v.max()), 6),
        "node_hours_outside": int(outside.sum()),
        "hours_with_node_outside": int(outside.any(axis=1).sum()),
        "worst_node": names[node],
        "worst_bus": names[node].split(".")[0],
        "worst_hour": int(hour),
        "worst_node_pu": round(float(v[hour, node]), 6),
        "collapse_hours": int((v < COLLAPSE_PU).any(axis=1).sum()),
    }


@settings(max_examples=200, deadline=None)
@given(_VOLTS)
def test_day_metrics_match_the_plain_formulas(v):
    names = [f"b{i // 3}.{i % 3 + 1}" for i in range(v.shape[1])]
    hourly, summary = day_metrics(v, names)
    plain = _plain_summary(v, names)
    assert summary == plain
    assert [type(x) for x in summary.values()] == [type(x) for x in plain.values()]
    worst = np.argmax(np.maximum(V_MIN - v, v - V_MAX), axis=1)
    assert list(hourly["worst_node"]) == [names[i] for i in worst]
    assert hourly["feeder_mean_pu"].tobytes() == v.mean(axis=1).tobytes()


def test_is_idle_agrees_with_any():
    for p, q, idle in [
        ([0.0], [-0.0], True),
        ([-0.0, 0.0], [0.0, 0.0], True),
        ([0.0], [np.nan], False),
        ([1e-300], [0.0], False),
        (0.0, 0.0, True),
    ]:
        assert is_idle(np.asarray(p), np.asarray(q)) is idle
        assert idle is not (np.any(p) or np.any(q))


def test_rated_idle_request_keeps_its_signed_zeros_and_owns_them():
    supply = RatedSupply((Hub("890", 500.0, 400.0),))
    p, q = np.array([-0.0]), np.array([0.0])
    d = supply.limit(p, q)
    clipped = np.minimum(np.maximum(p, -500.0), 500.0)
    assert d.p_kw.tobytes() == clipped.tobytes() and d.q_kvar.tobytes() == q.tobytes()
    assert d.p_kw is not p and d.q_kvar is not q


@settings(max_examples=50, deadline=None)
@given(st.integers(1, 5), st.integers(0, 2**32 - 1))
def test_reused_calendar_step_is_the_recomputed_one(hours, seed):
    rng = np.random.default_rng(seed)
    soc = rng.uniform(0.1, 0.9, (2, 7))
    start = rng.uniform(0.0, 0.05, (2, 2, 7)) ** 2
    cached, fresh = ageing.AgeingState(*start), ageing.AgeingState(*start)
    for _ in range(hours):  # the same SOC array hour after hour: the cached step is reused
        cached.advance(soc, None, None, capacity_kwh=60.0, dt_h=1.0, t_c=25.0)
        fresh.advance(soc.copy(), None, None, capacity_kwh=60.0, dt_h=1.0, t_c=25.0)
    assert cached.u_cal.tobytes() == fresh.u_cal.tobytes()
    # Another step length is another step, with the same SOC array.
    cached.advance(soc, None, None, capacity_kwh=60.0, dt_h=0.5, t_c=25.0)
    fresh.advance(soc.copy(), None, None, capacity_kwh=60.0, dt_h=0.5, t_c=25.0)
    assert cached.soh().tobytes() == fresh.soh().tobytes()


def test_a_day_without_v2g_energy_sums_to_the_stacked_zeros():
    hubs = (Hub("890", 500.0, 400.0), Hub("844", 500.0, 400.0))
    supply = FleetSupply(load_fleet("default"), hubs, seed=3)
    idle = Dispatch(np.zeros(2), np.zeros(2), np.ones(2))
    for hour, participation in enumerate([0.0, 0.8, 0.5, 0.0]):
        supply.start_hour(hour, participation, 1.0)
        supply.commit(idle, 1.0)
    out, into, drive = supply._hourly_energy()
    zero = np.zeros((4, *supply.shape))
    assert out.tobytes() == np.maximum(zero, 0.0).sum(axis=2).tobytes()
    assert into.tobytes() == np.maximum(-zero, 0.0).sum(axis=2).tobytes()
    assert drive.any()  # the absent EVs drove: the shortcut is only for V2G energy


@settings(max_examples=50, deadline=None)
@given(st.integers(1, 6), st.floats(0.0, 1.0), st.integers(0, 2**32 - 1))
def test_calendar_step_of_the_moved_packs_is_the_recomputed_one(hours, share, seed):
    """Only the packs whose mean SOC moved get a new calendar step: the others' is the last."""
    rng = np.random.default_rng(seed)
    start = rng.uniform(0.0, 0.05, (2, 3, 9)) ** 2
    cached, fresh = ageing.AgeingState(*start), ageing.AgeingState(*start)
    soc = rng.uniform(0.1, 0.9, (3, 9))
    for _ in range(hours):
        soc = np.where(rng.random(soc.shape) < share, soc - rng.uniform(0, 0.05, soc.shape), soc)
        cached.advance(soc, None, None, capacity_kwh=60.0, dt_h=1.0, t_c=25.0)
        fresh._calendar_for = (None, (None, None))  # nothing to reuse: the whole formula
        fresh.advance(soc, None, None, capacity_kwh=60.0, dt_h=1.0, t_c=25.0)
        assert cached.u_cal.tobytes() == fresh.u_cal.tobytes()


def _fleet_day(look: bool) -> tuple[dict, list]:
    """A fleet day with V2G in some hours; ``look``: read the capability every hour."""
    hubs = (Hub("890", 500.0, 400.0), Hub("844", 500.0, 400.0))
    supply = FleetSupply(load_fleet("default"), hubs, seed=5)
    seen = []
    for hour, participation in enumerate([0.0, 0.85, 0.6, 0.45, 0.7, 0.0]):
        supply.start_hour(hour, participation, 1.0)
        if look:
            seen.append(supply.view().p_discharge_avail_kw.tobytes())
        p = np.array([300.0, -200.0]) if hour in (2, 4) else np.zeros(2)
        supply.commit(supply.limit(p, np.zeros(2)), 1.0)
    return supply.hourly_columns(), seen


def test_capability_computed_late_is_the_one_computed_each_hour():
    eager, seen = _fleet_day(look=True)
    late, _ = _fleet_day(look=False)
    assert eager.keys() == late.keys()
    for key in eager:
        assert np.asarray(eager[key]).tobytes() == np.asarray(late[key]).tobytes(), key
    assert [eager["p_avail_kw"][h].tobytes() for h in range(6)] == seen


def test_a_deferred_fleet_view_is_a_fleet_view():
    import copy
    import dataclasses
    import pickle

    from v2gctl.controllers.base import FleetView

    hubs = (Hub("890", 500.0, 400.0),)
    supply = FleetSupply(load_fleet("default"), hubs, seed=1)
    supply.start_hour(7, 0.6, 1.0)
    view = supply.view()
    plain = FleetView(
        supply._plugged_in.copy(),
        supply.soc.sum(axis=1) / supply.cfg.evs_per_hub,
        supply.p_dis_avail.copy(),
        supply.p_ch_avail.copy(),
    )
    supply.commit(supply.limit(np.array([400.0]), np.zeros(1)), 1.0)
    supply.start_hour(8, 0.3, 1.0)  # read after its hour has gone: still that hour's
    assert isinstance(view, FleetView)
    for name in ("plugged_in", "mean_soc", "p_discharge_avail_kw", "p_charge_avail_kw"):
        assert getattr(view, name).tobytes() == getattr(plain, name).tobytes()
        assert not getattr(view, name).flags.writeable
    for other in (copy.deepcopy(view), pickle.loads(pickle.dumps(view))):
        assert type(other) is FleetView and other.mean_soc.tobytes() == plain.mean_soc.tobytes()
    changed = dataclasses.replace(view, mean_soc=np.array([0.3]))
    assert changed.mean_soc.tolist() == [0.3]
    assert changed.plugged_in.tobytes() == plain.plugged_in.tobytes()


@settings(max_examples=200, deadline=None)
@given(
    st.integers(1, 3),
    st.lists(
        st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([-0.0, 1.0])),
        min_size=6,
        max_size=6,
    ),
)
def test_the_fast_path_of_checked_action_is_the_full_check(n_hubs, values):
    """A float array is checked and clipped as any other action would be (nan and inf
    refused wherever they are, -0.0 kept), into a new array."""
    from v2gctl.actions import ActionError, checked_action

    action = np.array(values[: 2 * n_hubs]).reshape(n_hubs, 2)
    try:
        slow = checked_action(action.tolist(), n_hubs)  # a list takes the full path
    except ActionError:
        slow = None
    if slow is None:
        try:
            checked_action(action, n_hubs)
        except ActionError:
            return
        raise AssertionError("the fast path accepted what the full check refuses")
    fast = checked_action(action, n_hubs)
    assert fast.tobytes() == slow.tobytes() and fast is not action
    assert not np.shares_memory(fast, action)


class _AlwaysMoving(FleetSupply):
    """A fleet that never takes the shortcut of a driving hour in which nothing moves."""

    @staticmethod
    def _moves_nothing(drive, after, soc) -> bool:
        return False


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.sampled_from([0.0, 0.2, 0.4, 0.6, 0.9]), min_size=4, max_size=12),
    st.sampled_from([8.0, 30.0, 60.0]),
    st.integers(0, 2**32 - 1),
)
def test_a_driving_hour_that_moves_nothing_is_the_full_step(participation, driving_kw, seed):
    """Once every absent EV sits at its driving floor, the hour commits as one that moves
    nothing: the day is byte for byte the one the full driving step gives (V2G in between)."""
    import dataclasses

    cfg = dataclasses.replace(load_fleet("default"), driving_kw=driving_kw, evs_per_hub=20)
    hubs = (Hub("890", 500.0, 400.0), Hub("844", 500.0, 400.0))
    days = []
    for kind in (FleetSupply, _AlwaysMoving):
        supply = kind(cfg, hubs, seed=seed % 1000)
        for hour, share in enumerate(participation * 2):
            supply.start_hour(hour, share, 1.0)
            p = np.array([150.0, -90.0]) if hour % 7 == 3 else np.zeros(2)
            supply.commit(supply.limit(p, np.zeros(2)), 1.0)
        days.append(supply)
    fast, full = days
    for key, values in full.hourly_columns().items():
        assert fast.hourly_columns()[key].tobytes() == values.tobytes(), key
    assert fast.summary() == full.summary()
    for name in ("soc", "soh", "soc_lo", "soc_hi"):
        assert getattr(fast, name).tobytes() == getattr(full, name).tobytes(), name
    assert fast.wear.u_cal.tobytes() == full.wear.u_cal.tobytes()
    assert fast.wear.u_cyc.tobytes() == full.wear.u_cyc.tobytes()


def test_the_afternoon_of_a_default_fleet_moves_nothing():
    """The shortcut above is taken where it was made for (mild day, every EV still away at
    its floor from hour 17): the test before compares it, this one shows it is used."""
    from v2gctl.profiles import load_profile

    hubs = (Hub("890", 500.0, 400.0),)
    supply = FleetSupply(load_fleet("default"), hubs, seed=0)
    idle = supply.limit(np.zeros(1), np.zeros(1))
    kept = []
    for hour, share in enumerate(load_profile("mild").participation):
        supply.start_hour(hour, float(share), 1.0)
        soc = supply.soc
        supply.commit(idle, 1.0)
        kept.append(supply.soc is soc)
    assert kept[17:23] == [True] * 6 and not any(kept[6:12])
