"""Day episodes with the fleet in the loop, their observation and reward, and deployment."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from v2gctl.cli import main
from v2gctl.controllers.base import FleetView
from v2gctl.rl.day_env import DayFleetEnv
from v2gctl.rl.observations import CAPABILITY_CAP, day_fleet_observation
from v2gctl.rl.rewards import hours_reward
from v2gctl.simulation import DaySimulator, Scenario


@pytest.fixture(scope="module")
def env():
    return DayFleetEnv(hubs="890")


def play(env, policy=None, **options):
    """One day with ``policy(obs) -> action`` (default idle); the hours stepped."""
    obs, _ = env.reset(seed=1, options=options)
    hours, done = [], False
    while not done:
        action = np.zeros(2) if policy is None else policy(obs)
        obs, reward, done, truncated, info = env.step(action)
        assert not truncated and np.isfinite(reward)
        hours.append(info["hour"])
    return hours


def test_an_episode_is_the_days_v2g_window(env):
    hours = play(env, profile=0, scale=1.0, fleet_seed=0)
    active = np.flatnonzero(env.sim.profile.v2g_active).tolist()
    assert hours == active and len(env.hourly_means) == len(active)
    assert env.observation_space.shape == (len(env.node_names) + 1 + 2,)


def test_idle_days_are_the_simulators_none_days(env):
    """Same hours, fleet and λ: the env's feeder means are the day simulation's, exactly."""
    for profile, name in enumerate(("mild", "aggressive")):
        play(env, profile=profile, scale=1.0, fleet_seed=0)
        sim = DaySimulator(Scenario(profile=name))
        result = sim.run(sim.make_controller("none"))
        active = np.asarray(sim.profile.v2g_active, dtype=bool)
        assert np.array_equal(np.array(env.hourly_means), result.voltage_matrix[active].mean(1))


def test_reset_draws_profile_scale_and_fleet_from_the_seed(env):
    first = env.reset(seed=3)[0], env.scale
    again = env.reset(seed=3)[0], env.scale
    other = env.reset(seed=4)[0], env.scale
    assert np.array_equal(first[0], again[0]) and first[1] == again[1]
    assert first[1] != other[1]
    assert 0.85 <= first[1] <= 1.15


def test_day_fleet_observation_reads_the_fleet_or_a_full_one():
    v = np.full(5, 0.97)
    view = FleetView(np.array([80]), np.array([0.4]), np.array([2500.0]), np.array([100.0]))
    obs = day_fleet_observation(v, 1.0, hour=23, fleet=view, p_max_kw=np.array([500.0]))
    assert obs.tolist() == pytest.approx([-0.6] * 5 + [1.0, 0.4, CAPABILITY_CAP], abs=1e-6)
    rated = day_fleet_observation(v, 1.0, hour=0, fleet=None, p_max_kw=np.array([500.0]))
    assert rated[-2:].tolist() == [1.0, CAPABILITY_CAP]


def test_hours_reward_pays_for_a_fixed_hour_and_charges_for_power():
    assert hours_reward(np.full(4, 0.96)) == 10.0
    assert hours_reward(np.full(4, 0.96), np.array([[0.6, 0.8]])) == pytest.approx(0.0)
    assert hours_reward(np.full(4, 0.94)) == pytest.approx(-1.0)


@pytest.mark.slow
def test_a_day_policy_acts_the_same_in_training_and_in_simulate(tmp_path, env):
    """Train a few hundred steps, then replay the mild day: env and simulate agree hour by hour."""
    from v2gctl.rl.policy_files import load_policy

    run = tmp_path / "run"
    args = ["train", "--phase1", "--episode", "day", "--reward", "hours", "--observation",
            "day-fleet", "--steps", "150", "--learning-starts", "50", "--no-progress",
            "--format", "json", "--output", str(run)]  # fmt: skip
    trained = CliRunner().invoke(main, args)
    assert trained.exit_code == 0, trained.output
    meta = json.loads((run / "policy.json").read_text())
    assert meta["episode"] == "day" and meta["observation"] == "day-fleet"
    assert "--episode day" in meta["command"]
    policy = load_policy(run / "policy.json")

    def act(obs):  # the same (numpy) actor on the env's own observation
        return policy.actor(obs)

    play(env, act, profile=0, scale=1.0, fleet_seed=0)
    out = tmp_path / "sim"
    sim = CliRunner().invoke(main, ["simulate", "--controller", "sac", "--option",
                                    f"policy={run / 'policy.json'}", "--output", str(out),
                                    "--format", "json"])  # fmt: skip
    assert sim.exit_code == 0, sim.output
    hourly = json.loads(sim.stdout)
    assert hourly["summary"]["violation_hours"] >= 0
    import pandas as pd

    frame = pd.read_csv(out / "hourly.csv")
    means = frame.loc[frame["v2g_active"].astype(bool), "feeder_mean_pu"].to_numpy()
    assert np.allclose(means, env.hourly_means, rtol=0, atol=1e-5)


def test_the_day_policy_is_named_when_none_is_shipped_for_the_hubs():
    result = CliRunner().invoke(
        main, ["simulate", "--controller", "sac", "--option", "policy=day", "--hubs", "844"]
    )
    assert result.exit_code == 2
    assert "no shipped fleet-day SAC policy" in result.output and "--episode day" in result.output


@pytest.mark.slow
def test_day_training_is_reproducible(train_twice):
    import torch

    args = ["train", "--phase1", "--episode", "day", "--reward", "hours", "--observation",
            "day-fleet", "--steps", "120", "--learning-starts", "40", "--net-arch", "32,32",
            "--batch-size", "32", "--no-progress", "--format", "json"]  # fmt: skip
    weights = train_twice(args)
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])
