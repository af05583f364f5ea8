"""Expert days (the oracle's, on the day env), behaviour cloning, the forecast observation, and
the shipped five-hub and one-hub fleet-day policies on days they were and were not trained on."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from v2gctl.cli import main
from v2gctl.controllers.base import FleetView
from v2gctl.errors import ConfigError
from v2gctl.profiles import load_profile
from v2gctl.rl import demonstrations as demo
from v2gctl.rl.day_env import DIP_RANGE, LAM_SCALE_RANGE, SHIFT_RANGE, DayFleetEnv, vary_profile
from v2gctl.rl.observations import FORECAST_HOURS, LAM_NORM, day_forecast_observation
from v2gctl.rl.training import TrainConfig
from v2gctl.simulation import DaySimulator, Scenario

FIVE = ("890", "844", "832", "830", "860")
#: A day shape and fleet schedule no shipped profile has: evening residential peak, commuters
#: away at midday. The five-hub day policy never saw it in training.
UNSEEN = Path(__file__).parent / "data" / "evening-commuters.csv"


def test_day_forecast_reads_the_coming_hours_of_the_profile():
    profile = load_profile("mild")
    view = FleetView(np.array([80]), np.array([0.4]), np.array([250.0]), np.array([100.0]))
    v, p_max = np.full(5, 0.97), np.array([500.0])
    obs = day_forecast_observation(v, 1.2, hour=20, fleet=view, p_max_kw=p_max, profile=profile)
    assert obs.size == 5 + 1 + 2 + 2 + 2 * FORECAST_HOURS
    lam_ahead = obs[10 : 10 + FORECAST_HOURS]
    share_ahead = obs[10 + FORECAST_HOURS :]
    assert obs[8:10].tolist() == pytest.approx([1.2 / LAM_NORM, profile.participation[20]])
    # hours 21, 22, 23 exist; the rest of the window lies past the day's end
    assert lam_ahead[:3] == pytest.approx(profile.load_multiplier[21:24] / LAM_NORM)
    assert share_ahead[:3] == pytest.approx(profile.participation[21:24])
    assert not lam_ahead[3:].any() and not share_ahead[3:].any()
    with pytest.raises(ConfigError, match="profile"):
        day_forecast_observation(v, 1.2, hour=20, fleet=view, p_max_kw=p_max)


def test_demonstration_days_are_stable_and_skip_the_evaluation_seeds():
    short = demo.draw_days(4, 0, 2, LAM_SCALE_RANGE)
    long = demo.draw_days(9, 0, 2, LAM_SCALE_RANGE)
    assert long[:4] == short
    assert [d.profile for d in long] == [0, 1] * 4 + [0]
    assert all(d.fleet_seed >= demo.FIRST_DEMO_SEED for d in long)
    assert all(LAM_SCALE_RANGE[0] <= d.scale <= LAM_SCALE_RANGE[1] for d in long)
    assert demo.draw_days(4, 1, 2, LAM_SCALE_RANGE) != short


def same_day(a, b) -> bool:
    return all(
        np.array_equal(getattr(a, f), getattr(b, f))
        for f in ("load_multiplier", "participation", "v2g_active")
    )


def test_a_varied_day_shifts_the_load_and_dips_midday_participation():
    base = load_profile("mild")
    assert same_day(vary_profile(base, 1.1), base.scaled(1.1))
    late = vary_profile(base, 1.0, shift=5, dip=0.6)
    assert int(np.argmax(late.load_multiplier)) == int(np.argmax(base.load_multiplier)) + 5
    assert sorted(late.load_multiplier) == pytest.approx(sorted(base.load_multiplier))
    ratio = late.participation[6:23] / base.participation[6:23]
    assert (
        ratio.min() == pytest.approx(1 - 0.6 * np.exp(-0.04))
        and 11 <= 6 + int(np.argmin(ratio)) <= 14
    )
    assert np.array_equal(late.v2g_active, base.v2g_active)


def test_day_variation_draws_shift_and_dip_and_the_plain_env_does_not():
    varied = DayFleetEnv(hubs="890", observation="day-forecast", day_variation=1.0)
    shifts = set()
    for seed in range(12):
        varied.reset(seed=seed)
        peak = int(np.argmax(varied.day_profile.load_multiplier))
        shifts.add(peak - int(np.argmax(varied.sim.profile.load_multiplier)))
    assert len(shifts) > 2 and shifts <= set(range(SHIFT_RANGE[0], SHIFT_RANGE[1] + 1))
    days = demo.draw_days(20, 0, 2, LAM_SCALE_RANGE, varied=1.0)
    assert all(DIP_RANGE[0] <= d.dip <= DIP_RANGE[1] for d in days)
    assert len({d.shift for d in days}) > 2
    half = demo.draw_days(20, 0, 2, LAM_SCALE_RANGE, varied=0.5)
    assert 4 <= sum(d.shift == 0 and d.dip == 0 for d in half) <= 16
    assert all(h == d or (h.shift, h.dip) == (0, 0) for h, d in zip(half, days, strict=True))
    plain = DayFleetEnv(hubs="890", observation="day-forecast")
    plain.reset(seed=3)
    assert same_day(plain.day_profile, plain.sim.profile.scaled(plain.scale))


@pytest.fixture(scope="module")
def oracle_day(tmp_path_factory):
    """One cached oracle day on one hub (mild, λ as shipped, fleet seed 3)."""
    env = DayFleetEnv(hubs="890", observation="day-forecast")
    cache = tmp_path_factory.mktemp("demos")
    day = demo.DemoDay(profile=0, scale=1.0, fleet_seed=3)
    played = demo.load_or_play(env, [day], cache)
    return env, day, played, cache


def test_an_expert_day_is_the_oracles_day_in_the_simulator(oracle_day):
    """The env's transitions under the oracle give the day the simulator gives the oracle."""
    env, day, played, _ = oracle_day
    rows = played[0][1]
    sim = DaySimulator(Scenario(hubs=("890",), profile="mild", seed=day.fleet_seed))
    result = sim.run(sim.make_controller("oracle"), name="oracle")
    active = np.asarray(sim.profile.v2g_active, dtype=bool)
    assert rows["hour"].tolist() == np.flatnonzero(active).tolist()
    actions = result.hourly.groupby("hour")[["a_p", "a_q"]].first().to_numpy()[active]
    assert np.allclose(rows["action"].reshape(-1, 2), actions, atol=1e-9)
    means = result.voltage_matrix[active].mean(1)
    assert np.allclose(env.hourly_means, means, atol=1e-6)


def test_an_expert_day_does_not_depend_on_the_days_played_before_it():
    """OpenDSS warm-starts from its history; a cached day must be the same in any process."""
    day = demo.DemoDay(profile=1, scale=1.05, fleet_seed=1234, shift=3, dip=0.3)
    fresh = demo.play_expert_day(DayFleetEnv(hubs=FIVE), day, "droop")
    used = DayFleetEnv(hubs=FIVE)
    demo.play_expert_day(used, demo.DemoDay(1, 0.9, 99), "droop")  # the same engine
    again = demo.play_expert_day(used, day, "droop")
    assert all(np.array_equal(fresh[f], again[f]) for f in demo.FIELDS)


def test_cached_days_rebuild_the_envs_own_observations(oracle_day):
    env, day, played, cache = oracle_day
    again = demo.load_or_play(env, [day], cache)  # from the cache: no oracle run
    assert all(np.array_equal(again[0][1][f], played[0][1][f]) for f in demo.FIELDS)
    expert = demo.transitions(env, again)
    seen = [env.reset(options=vars(day))[0]]
    for action in expert.action[:-1]:
        seen.append(env.step(action)[0])
    # float32 actions replayed: the same observations to solver precision
    assert np.allclose(np.array(seen), expert.obs, rtol=0, atol=1e-4)
    assert np.array_equal(expert.next_obs[:-1], expert.obs[1:])
    assert expert.done.tolist() == [False] * (len(expert) - 1) + [True]
    assert expert.reward.sum() == pytest.approx(played[0][1]["reward"].sum())


def test_behaviour_cloning_makes_the_actor_act_like_the_expert():
    import gymnasium as gym
    from stable_baselines3 import SAC

    rng = np.random.default_rng(0)
    obs = rng.normal(size=(64, 6)).astype(np.float32)
    action = np.tanh(obs[:, :2] @ np.array([[0.8, -0.5], [0.3, 0.9]])).astype(np.float32)
    expert = demo.Transitions(obs, action, np.zeros(64), obs, np.zeros(64, bool))

    class Box(gym.Env):
        observation_space = gym.spaces.Box(-10, 10, (6,), np.float32)
        action_space = gym.spaces.Box(-1, 1, (2,), np.float32)

    model = SAC("MlpPolicy", Box(), policy_kwargs={"net_arch": [32, 32]}, seed=0, device="cpu")
    before = np.abs(model.actor.predict(obs, deterministic=True)[0] - action).mean()
    losses = demo.behaviour_clone(model, expert, 600, seed=0)
    after = np.abs(model.actor.predict(obs, deterministic=True)[0] - action).mean()
    assert losses[-1] < losses[0] / 10 and after < before / 4 and after < 0.05


def test_demonstrations_need_day_episodes():
    with pytest.raises(ConfigError, match="demonstrations"):
        TrainConfig(demonstrations=4)
    result = CliRunner().invoke(main, ["train", "--phase1", "--demonstrations", "4"])
    assert result.exit_code == 2 and "demonstrations=4" in result.output
    assert "Traceback" not in result.output


def violation_hours(profile, controller, options, seed, hubs=FIVE):
    sim = DaySimulator(Scenario(hubs=hubs, profile=str(profile), seed=seed))
    return sim.run(sim.make_controller(controller, options)).summary["violation_hours"]


def test_policy_day_picks_the_five_hub_day_policy():
    sim = DaySimulator(Scenario(hubs=FIVE))
    sac = sim.make_controller("sac", {"policy": "day"})
    assert sac.policy.metadata["episode"] == "day" and tuple(sac.policy.metadata["hubs"]) == FIVE
    assert sac.policy.metadata["observation"] == "day-forecast"


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_five_hub_day_policy_on_a_day_shape_it_never_saw(seed):
    """Evening peak, commuters away at midday: no worse than droop + 1 h."""
    day = violation_hours(UNSEEN, "sac", {"policy": "day"}, seed)
    droop = violation_hours(UNSEEN, "droop", {}, seed)
    assert day <= droop + 1, (day, droop)


@pytest.mark.slow
@pytest.mark.parametrize("profile", ["mild", "aggressive"])
def test_five_hub_day_policy_beats_the_paper_mdp_sac(profile):
    day = violation_hours(profile, "sac", {"policy": "day"}, 0)
    assert day <= violation_hours(profile, "sac", {}, 0)
    assert day <= violation_hours(profile, "droop", {}, 0)


def test_policy_day_picks_the_one_hub_day_forecast_policy():
    sac = DaySimulator(Scenario(hubs=("890",))).make_controller("sac", {"policy": "day"})
    meta = sac.policy.metadata
    assert meta["episode"] == "day" and meta["observation"] == "day-forecast"
    assert meta["demonstrations"] == 40 and meta["steps"] == 0


@pytest.mark.slow
@pytest.mark.parametrize(("profile", "slack"), [("mild", 0), (UNSEEN, 1)])
def test_one_hub_day_policy_against_droop_over_fleet_seeds(profile, slack):
    """Hub 890, EV constraints, fleet seeds 0-4: mild no more hours than droop (issue 14), the
    day shape it never saw no worse than droop + 1 h."""
    seeds = range(5)
    day = [violation_hours(profile, "sac", {"policy": "day"}, s, hubs=("890",)) for s in seeds]
    droop = [violation_hours(profile, "droop", {}, s, hubs=("890",)) for s in seeds]
    assert np.mean(day) <= np.mean(droop) + slack, (day, droop)


@pytest.mark.slow
def test_a_warm_started_run_is_reproducible_and_records_its_recipe(tmp_path, train_twice):
    import json

    import torch

    args = ["train", "--phase1", "--episode", "day", "--reward", "hours", "--observation",
            "day-forecast", "--steps", "0", "--demonstrations", "1", "--bc-steps", "50",
            "--net-arch", "32,32", "--demo-cache", str(tmp_path / "cache"), "--no-progress",
            "--format", "json"]  # fmt: skip
    weights = train_twice(args)
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])
    assert len(list((tmp_path / "cache").glob("oracle_890_mild_*.npz"))) == 1
    meta = json.loads((tmp_path / "a" / "policy.json").read_text())
    assert meta["demonstrations"] == 1 and "--demonstrations 1" in meta["command"]
    warm = json.loads((tmp_path / "a" / "warm_start.json").read_text())
    assert warm["transitions"] == 17 and warm["days"][0]["fleet_seed"] >= demo.FIRST_DEMO_SEED
