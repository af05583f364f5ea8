"""The Gymnasium environment: checkers, spaces, the MDP's step semantics, determinism."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import v2gctl.rl
from v2gctl.errors import ConfigError
from v2gctl.rl.env import VoltageRegulationEnv
from v2gctl.rl.rewards import paper_reward

FIVE = "890,844,832,830,860"


@pytest.fixture(scope="module")
def env_one():
    return VoltageRegulationEnv(hubs="890", episode_length=5)


def test_registered_on_import():
    env = gym.make(v2gctl.rl.ENV_ID, hubs="890")
    assert isinstance(env.unwrapped, VoltageRegulationEnv)


@pytest.mark.parametrize(
    ("imports", "gymnasium_after"),
    [
        ("import gymnasium, v2gctl.rl", True),  # gymnasium first: the package registers
        ("import v2gctl.rl.day_env", True),  # either env module registers both
        ("import v2gctl.rl; v2gctl.rl.ENV_ID", True),  # reading a name registers
        # Deployment imports no gymnasium; importing it afterwards registers the envs.
        ("import v2gctl.rl, v2gctl.rl.policy_files", False),
        ("import v2gctl.rl", False),
    ],
)
def test_envs_are_registered_whenever_gymnasium_is_there(imports, gymnasium_after):
    import subprocess
    import sys

    code = (
        f"{imports}\nimport sys\nloaded = 'gymnasium' in sys.modules\nimport gymnasium as gym\n"
        "print(loaded, [i in gym.registry for i in ('v2gctl/VoltageRegulation-v0',"
        " 'v2gctl/VoltageRegulationDay-v0')])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == f"{gymnasium_after} [True, True]"


@pytest.mark.parametrize("observation", ["paper", "centered"])
def test_gymnasium_and_sb3_checkers_pass(observation):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = VoltageRegulationEnv(hubs=FIVE, observation=observation, episode_length=10)
    check_env(env, skip_render_check=True)
    sb3_check_env(env, warn=True)


def test_spaces_follow_the_paper(env_one):
    assert env_one.observation_space.dtype == np.float32
    assert env_one.observation_space.shape == (len(env_one.node_names),)
    assert env_one.action_space.shape == (2,)
    assert np.all(env_one.action_space.low == -1) and np.all(env_one.action_space.high == 1)


def test_observation_is_the_idle_solve_and_the_reward_scores_the_action(env_one):
    obs, info = env_one.reset(seed=3)
    lam = info["load_multiplier"]
    assert 0.1 <= lam <= 4.0
    engine = env_one.engine
    engine.set_load_multiplier(lam)
    engine.set_hub_setpoints([0.0], [0.0])
    assert np.allclose(obs, engine.solve().astype(np.float32))
    full = np.array([1.0, 1.0], dtype=np.float32)
    _, reward, terminated, truncated, step_info = env_one.step(full)
    engine.set_load_multiplier(lam)
    engine.set_hub_setpoints([500.0], [400.0])
    v = engine.solve()
    assert reward == pytest.approx(paper_reward(v), abs=1e-3)  # warm-start last bits
    assert step_info["feeder_mean_pu"] == pytest.approx(v.mean(), abs=1e-6)
    assert not terminated and not truncated


def test_injection_raises_the_reward_at_heavy_load():
    env = VoltageRegulationEnv(hubs="890", load_multiplier_range=(2.0, 2.0))
    env.reset(seed=0)
    idle = env.step(np.zeros(2, dtype=np.float32))[1]
    full = env.step(np.ones(2, dtype=np.float32))[1]
    assert full > idle


def test_episode_truncates_after_its_length(env_one):
    env_one.reset(seed=0)
    flags = [env_one.step(env_one.action_space.sample())[3] for _ in range(5)]
    assert flags == [False] * 4 + [True]


def test_same_seed_same_episode():
    def rollout() -> list[float]:
        env = VoltageRegulationEnv(hubs="890", episode_length=8)
        env.reset(seed=11)
        env.action_space.seed(11)
        return [env.step(env.action_space.sample())[1] for _ in range(8)]

    assert rollout() == rollout()


def test_rated_hubs_deliver_the_request_up_to_their_rating(env_one):
    env_one.reset(seed=5)
    info = env_one.step(np.array([0.5, -0.25], dtype=np.float32))[4]
    assert np.allclose(info["p_set_kw"], [250.0]) and np.allclose(info["q_set_kvar"], [-100.0])


def test_fleet_limits_what_the_hubs_deliver():
    """With a fleet, discharging at full request for hours empties it: delivery falls short."""
    env = VoltageRegulationEnv(hubs="890", fleet="default", episode_length=40)
    env.reset(seed=0)
    delivered = [env.step(np.ones(2, dtype=np.float32))[4]["p_set_kw"][0] for _ in range(40)]
    assert all(0.0 <= p <= 500.0 + 1e-9 for p in delivered)
    assert delivered[-1] < delivered[0]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"load_multiplier_range": (0.0, 4.0)}, "load multiplier range"),
        ({"episode_length": 0}, "episode length"),
        ({"reward": "bogus"}, "unknown reward"),
        ({"observation": "bogus"}, "unknown observation"),
        ({"hubs": "nosuchbus"}, "not a three-phase bus"),
    ],
)
def test_bad_options_are_config_errors(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        VoltageRegulationEnv(**kwargs)


def test_reset_is_bit_identical_to_a_fresh_environment():
    """``reset`` starts flat (no recompile): an episode does not depend on earlier ones."""

    def episode(env, seed):
        obs, _ = env.reset(seed=seed)
        out, rng = [obs], np.random.default_rng(seed)
        for _ in range(env.episode_length):
            obs, reward, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape))
            out += [obs, np.float32(reward)]
        return np.concatenate([np.atleast_1d(x) for x in out])

    used = VoltageRegulationEnv(hubs=FIVE, episode_length=8)
    for seed in (11, 12):
        episode(used, seed)
    assert np.array_equal(
        episode(used, 5), episode(VoltageRegulationEnv(hubs=FIVE, episode_length=8), 5)
    )
    assert used.engine.compiles == 1
