"""The shared-weights policy (``--option policy=shared``): one actor for any hub set and feeder."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from v2gctl.cli import main
from v2gctl.controllers.sac import find_shared_policy
from v2gctl.errors import ConfigError
from v2gctl.rl.observations import HUB_FEATURES, hub_local_observation
from v2gctl.rl.policy_files import load_policy, read_metadata
from v2gctl.simulation import DaySimulator, Scenario

SHARED = find_shared_policy()
FIVE = ("890", "844", "832", "830", "860")
K = len(HUB_FEATURES)


def _torch_actor(meta_path):
    """SB3's shared actor of the policy, as training built it, with the shipped weights."""
    import gymnasium as gym
    import torch

    from v2gctl.rl.shared_actor import SharedSACPolicy, policy_kwargs
    from v2gctl.rl.training import SHARED_CRITIC_ARCH

    meta = read_metadata(meta_path)
    n = len(meta["hubs"])
    obs = gym.spaces.Box(-20.0, 20.0, shape=(n * K,), dtype=np.float32)
    act = gym.spaces.Box(-1.0, 1.0, shape=(2 * n,), dtype=np.float32)
    arch = tuple(meta["hyperparameters"]["net_arch"])
    policy = SharedSACPolicy(
        obs, act, lr_schedule=lambda _: 0.0, **policy_kwargs(arch, SHARED_CRITIC_ARCH)
    )
    policy.actor.load_state_dict(torch.load(meta_path.with_suffix(".pt"), weights_only=True))
    return policy.actor.eval()


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 6), st.floats(0.1, 4.0))
def test_hub_rows_do_not_depend_on_the_node_order(seed, n_hubs, lam):
    """Shuffling the node list (and each hub's node positions with it) changes nothing; every
    row carries the same feeder-wide features and its own bus's mean voltage."""
    rng = np.random.default_rng(seed)
    v = rng.uniform(0.8, 1.1, 30)
    hubs = [rng.choice(30, 3, replace=False) for _ in range(n_hubs)]
    p_max = np.full(n_hubs, 500.0)
    rows = hub_local_observation(v, lam, hour=7, p_max_kw=p_max, hub_nodes=hubs).reshape(-1, K)
    order = rng.permutation(30)
    where = np.argsort(order)  # old position -> new position
    shuffled = hub_local_observation(
        v[order], lam, hour=7, p_max_kw=p_max, hub_nodes=[where[h] for h in hubs]
    )
    assert np.array_equal(rows.ravel(), shuffled)
    assert np.allclose(rows[:, 0], [(v[h].mean() - 1) / 0.05 for h in hubs], atol=1e-5)
    assert (rows[:, 1:] == rows[0, 1:]).all()


def test_actions_follow_the_hubs_when_they_are_listed_in_another_order():
    policy = load_policy(SHARED)
    rng = np.random.default_rng(0)
    v = rng.uniform(0.85, 1.02, 95)
    hubs = [np.array([i, i + 1, i + 2]) for i in (0, 10, 20, 30, 40)]
    a = policy.act(v, 2.0, hour=15, hub_nodes=hubs)
    b = policy.act(v, 2.0, hour=15, hub_nodes=hubs[::-1])
    # equal to rounding: a row's place in the matrix product may change its last bit
    assert a.shape == (5, 2) and np.allclose(a[::-1], b, rtol=0, atol=1e-12)
    assert np.ptp(a[:, 0]) > 1e-3  # the hubs' rows differ, so the order is really tested


@pytest.mark.parametrize(
    ("feeder", "hubs"),
    [("ieee34", ("890",)), ("ieee34", FIVE), ("ieee123", ("auto:8",))],
    ids=["ieee34-1hub", "ieee34-5hubs", "ieee123-8hubs"],
)
def test_one_policy_runs_on_1_5_and_8_hubs_as_the_torch_actor(feeder, hubs):
    """The same weights on three hub sets and two feeders; the numpy actor's actions are the
    torch actor's (SB3's, as trained) within 1e-6 on every hour of both days."""
    import torch

    actor, policy = _torch_actor(SHARED), load_policy(SHARED)
    seen, worst = 0, 0.0
    for profile in ("mild", "aggressive"):
        scenario = Scenario(feeder=feeder, hubs=hubs, profile=profile, ev_constraints=False)
        sim = DaySimulator(scenario)
        controller = sim.make_controller("sac", {"policy": "shared"})
        result = sim.run(controller, name="sac")
        n = len(sim.hubs)
        active = result.hourly[result.hourly["v2g_active"]]
        assert len(active) == n * int(np.sum(sim.profile.v2g_active)) > 0
        assert active["a_p"].between(-1, 1).all() and active["a_q"].between(-1, 1).all()
        for hour in np.flatnonzero(sim.profile.v2g_active):
            v = result.voltage_matrix[hour]  # any voltages of this feeder will do
            where = {"hour": int(hour), "hub_nodes": sim.hub_nodes, "p_max_kw": sim.p_max}
            lam = float(sim.profile.load_multiplier[hour])
            x = policy.observation(v, lam, **where)
            assert x.shape == (n * K,)
            with torch.no_grad():
                want = actor(torch.as_tensor(x[None]), deterministic=True).numpy()[0]
            got = policy.act(v, lam, **where)
            worst = max(worst, float(np.abs(got.ravel() - want).max()))
            seen += 1
    assert seen >= 2 * 17 and worst <= 1e-6


def test_on_ieee123_it_leaves_no_more_violation_hours_than_droop():
    """Issue 16's bar, on the training feeder (no EV, auto:8 hubs sited per day)."""
    for profile in ("mild", "aggressive"):
        scenario = Scenario(
            feeder="ieee123", hubs=("auto:8",), profile=profile, ev_constraints=False
        )
        sim = DaySimulator(scenario)
        shared = sim.run(sim.make_controller("sac", {"policy": "shared"}), name="sac").summary
        droop = sim.run(sim.make_controller("droop"), name="droop").summary
        assert shared["violation_hours"] <= droop["violation_hours"], profile


def test_the_default_sac_never_picks_the_shared_policy():
    """Even on the shared policy's own training hubs, ``policy=paper`` looks for a paper-MDP one."""
    hubs = tuple(read_metadata(SHARED)["hubs"])
    sim = DaySimulator(Scenario(feeder="ieee123", hubs=hubs, ev_constraints=False))
    with pytest.raises(ConfigError, match=r"no shipped SAC policy for feeder IEEE123Master\.dss"):
        sim.make_controller("sac")


def test_shipped_metadata_says_how_it_was_made():
    meta = read_metadata(SHARED)
    assert meta["actor"] == "shared" and meta["hub_features"] == list(HUB_FEATURES)
    assert meta["observation"] == "hub-local" and meta["feeder"] == "ieee123"
    # The command names the buses it was trained on (today's auto:8 sites others).
    assert f"--hubs {','.join(meta['hubs'])} " in meta["command"]
    assert "--policy shared" in meta["command"] and len(meta["hubs"]) == 8
    assert meta["train_wall_s"] > 0 and SHARED.with_name(f"{SHARED.stem}-training.png").is_file()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--policy", "shared"], "observation='paper' is out of range; valid: hub-local"),
        (["--observation", "hub-local"], "observation='hub-local' is out of range"),
        (["--policy", "shared", "--observation", "hub-local", "--hubs", "auto:0"], "N >= 1"),
    ],
)
def test_train_refuses_a_shared_policy_without_its_observation(args, message, tmp_path):
    result = CliRunner().invoke(
        main, ["train", "--phase1", "--steps", "1", *args, "--output", str(tmp_path / "r")]
    )
    assert result.exit_code == 2, result.output
    assert message in result.output and "Traceback" not in result.output
    assert len(result.output.strip().splitlines()) == 1


def test_retraining_a_shared_policy_gives_the_same_weights(train_twice):
    """A tiny run (two hubs, 120 steps, 70 updates) twice: the same actor, tensor for tensor."""
    import torch

    args = [
        "train",
        "--phase1",
        "--hubs",
        "890,844",
        "--policy",
        "shared",
        "--observation",
        "hub-local",
        "--steps",
        "120",
        "--learning-starts",
        "50",
        "--batch-size",
        "16",
        "--net-arch",
        "8,8",
        "--gamma",
        "0",
        "--no-progress",
    ]
    a, b = train_twice(args)
    assert sorted(a) == sorted(b) and a["mu.weight"].shape == (2, 8)
    assert all(torch.equal(a[k], b[k]) for k in a)
