"""The SAC controller (phase 2): policy lookup, compatibility errors, shipped policies' days."""

from __future__ import annotations

import numpy as np
import pytest

from v2gctl.errors import ConfigError
from v2gctl.resources import shipped_dir
from v2gctl.rl.env import VoltageRegulationEnv
from v2gctl.rl.policy_files import read_metadata, save_policy
from v2gctl.simulation import DaySimulator, Scenario

FIVE = ("890", "844", "832", "830", "860")
SHIPPED = sorted(shipped_dir("policies").glob("*.json"))


@pytest.fixture(scope="module")
def tiny_policy(tmp_path_factory):
    """An untrained one-hub policy at 890 (tiny net), saved with full metadata."""
    from stable_baselines3 import SAC

    env = VoltageRegulationEnv(hubs="890")
    model = SAC("MlpPolicy", env, policy_kwargs={"net_arch": [8]}, buffer_size=10, seed=0)
    path = tmp_path_factory.mktemp("sac") / "tiny"
    meta = {
        "feeder_master": env.feeder_path.name,
        "hubs": ["890"],
        "observation": "paper",
        "observation_size": int(env.observation_space.shape[0]),
        "node_names": list(env.node_names),
        "hyperparameters": {"net_arch": [8]},
    }
    return save_policy(model, path, meta)[1]


def test_policy_option_is_loaded_and_acts_in_range(tiny_policy):
    sim = DaySimulator(Scenario(hubs=("890",), ev_constraints=False))
    result = sim.run(sim.make_controller("sac", {"policy": str(tiny_policy)}), name="sac")
    active = result.hourly[result.hourly["v2g_active"]]
    assert active["a_p"].between(-1, 1).all() and active["a_q"].between(-1, 1).all()
    assert (active["p_set_kw"].abs() <= 500 + 1e-9).all()


def test_policy_for_other_hubs_is_refused(tiny_policy):
    sim = DaySimulator(Scenario(hubs=("844",), ev_constraints=False))
    with pytest.raises(ConfigError, match="trained for hubs 890, not 844"):
        sim.make_controller("sac", {"policy": str(tiny_policy)})


def test_no_shipped_policy_for_a_hub_set_says_how_to_train_one():
    sim = DaySimulator(Scenario(hubs=("844", "860"), ev_constraints=False))
    with pytest.raises(ConfigError, match=r"no shipped SAC policy .* v2gctl train --phase1"):
        sim.make_controller("sac")


def test_unknown_option_is_refused(tiny_policy):
    sim = DaySimulator(Scenario(hubs=("890",), ev_constraints=False))
    with pytest.raises(ConfigError, match="no option 'temperature'; valid options: policy"):
        sim.make_controller("sac", {"policy": str(tiny_policy), "temperature": "1"})


def test_policies_are_shipped_for_the_paper_hub_sets():
    hub_sets = {tuple(read_metadata(p)["hubs"]) for p in SHIPPED}
    assert {("890",), FIVE} <= hub_sets


@pytest.mark.parametrize("meta_path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_policy_metadata_says_how_to_reproduce_it(meta_path):
    meta = read_metadata(meta_path)
    sited = "hub_siting" in meta  # --hubs auto:N, the buses it chose in "hubs"
    hubs = f"auto:{len(meta['hubs'])}" if sited else ",".join(meta["hubs"])
    assert meta["command"].startswith(f"v2gctl train --phase1 --hubs {hubs} ")
    assert f"--seed {meta['seed']}" in meta["command"]
    assert f"--steps {meta['steps']}" in meta["command"]
    assert meta_path.with_suffix(".pt").stat().st_size < 1_000_000


@pytest.mark.slow
def test_shipped_five_hub_policy_keeps_the_mild_day_in_band():
    sim = DaySimulator(Scenario(hubs=FIVE, profile="mild", ev_constraints=False))
    summary = sim.run(sim.make_controller("sac"), name="sac").summary
    assert summary["violation_hours"] == 0
    assert summary["max"] <= 1.05


@pytest.mark.slow
def test_shipped_policy_day_is_deterministic():
    sim = DaySimulator(Scenario(hubs=("890",), profile="aggressive", ev_constraints=False))
    a = sim.run(sim.make_controller("sac"), name="sac").hourly["a_p"].to_numpy()
    b = sim.run(sim.make_controller("sac"), name="sac").hourly["a_p"].to_numpy()
    assert np.array_equal(a, b)


def _day(hubs: tuple[str, ...], profile: str, controller: str) -> dict:
    sim = DaySimulator(Scenario(hubs=hubs, profile=profile, ev_constraints=False))
    return sim.run(sim.make_controller(controller), name=controller).summary


@pytest.mark.slow
def test_shipped_five_hub_policy_is_no_worse_than_droop_on_the_aggressive_day():
    sac, droop = _day(FIVE, "aggressive", "sac"), _day(FIVE, "aggressive", "droop")
    assert sac["violation_hours"] <= droop["violation_hours"]
    assert sac["min"] >= droop["min"]


@pytest.mark.slow
def test_shipped_one_hub_policy_matches_droop_on_the_aggressive_day():
    sac, droop = _day(("890",), "aggressive", "sac"), _day(("890",), "aggressive", "droop")
    assert sac["mean"] == pytest.approx(droop["mean"], abs=0.005)
    assert sac["min"] == pytest.approx(droop["min"], abs=0.005)


@pytest.mark.slow
def test_shipped_day_policy_beats_the_paper_policy_under_ev_limits():
    """Trained on fleet days, it keeps energy for later hours: fewer violation hours with EVs."""
    sim = DaySimulator(Scenario(hubs=("890",), profile="mild", ev_constraints=True))
    day = sim.run(sim.make_controller("sac", {"policy": "day"}), name="sac").summary
    paper = sim.run(sim.make_controller("sac"), name="sac").summary
    assert day["violation_hours"] < paper["violation_hours"]
    assert day["max"] <= 1.05


def test_the_default_shipped_policy_is_the_papers_phase_one():
    sim = DaySimulator(Scenario(hubs=("890",), ev_constraints=False))
    assert sim.make_controller("sac").policy.metadata.get("episode", "random") == "random"
    assert sim.make_controller("sac", {"policy": "day"}).policy.metadata["episode"] == "day"
