"""Policy files: round trip of the actor, metadata checks that name the mismatch."""

from __future__ import annotations

import json

import numpy as np
import pytest

from v2gctl.errors import ConfigError
from v2gctl.rl.env import VoltageRegulationEnv
from v2gctl.rl.policy_files import check_compatible, load_policy, read_metadata, save_policy


def _metadata(env: VoltageRegulationEnv, observation: str) -> dict:
    return {
        "feeder": "ieee34",
        "feeder_master": env.feeder_path.name,
        "hubs": list(env.hub_buses),
        "observation": observation,
        "observation_size": int(env.observation_space.shape[0]),
        "node_names": list(env.node_names),
        "reward": "paper",
        "hyperparameters": {"net_arch": [16, 16]},
    }


@pytest.fixture(scope="module", params=["paper", "centered"])
def saved(request, tmp_path_factory):
    """An untrained SAC (tiny net) saved as a policy, with the model to compare against."""
    from stable_baselines3 import SAC

    env = VoltageRegulationEnv(hubs="890,844", observation=request.param)
    model = SAC("MlpPolicy", env, policy_kwargs={"net_arch": [16, 16]}, buffer_size=10, seed=1)
    path = tmp_path_factory.mktemp("policy") / "p"
    save_policy(model, path, _metadata(env, request.param))
    return model, env, path


def test_loaded_actor_acts_like_the_model(saved):
    model, env, path = saved
    policy = load_policy(path.with_suffix(".json"))
    obs, info = env.reset(seed=2)
    expected, _ = model.predict(obs, deterministic=True)
    got = policy.act(env._v_idle, info["load_multiplier"])
    assert got.shape == (2, 2)
    assert np.allclose(got.ravel(), expected, atol=1e-6)


def test_policy_file_is_small_and_has_no_replay_buffer(saved):
    _, _, path = saved
    assert path.with_suffix(".pt").stat().st_size < 100_000
    assert "replay" not in json.dumps(read_metadata(path))


def test_other_hub_set_is_refused(saved):
    _, env, path = saved
    meta = read_metadata(path)
    with pytest.raises(ConfigError, match="trained for hubs 890,844, not 890"):
        check_compatible(
            meta, feeder=str(env.feeder_path), hubs=("890",), node_names=env.node_names, where="p"
        )


def test_other_feeder_is_refused(saved, ieee34mod2_master):
    _, env, path = saved
    meta = read_metadata(path)
    with pytest.raises(ConfigError, match=r"trained for feeder ieee34Mod1\.dss, not ieee34Mod2"):
        check_compatible(
            meta, feeder=str(ieee34mod2_master), hubs=env.hub_buses, node_names=(), where="p"
        )


def test_other_node_layout_is_refused(saved):
    _, env, path = saved
    meta = read_metadata(path)
    with pytest.raises(ConfigError, match="nodes in its training order"):
        check_compatible(
            meta,
            feeder=str(env.feeder_path),
            hubs=env.hub_buses,
            node_names=tuple(reversed(env.node_names)),
            where="p",
        )


def test_missing_or_foreign_metadata_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        read_metadata(tmp_path / "absent.json")
    (tmp_path / "x.json").write_text('{"format": "something-else"}')
    with pytest.raises(ConfigError, match="has format 'something-else'"):
        read_metadata(tmp_path / "x.json")


def test_copy_policy_names_its_own_weights(saved, tmp_path):
    from v2gctl.rl.policy_files import copy_policy

    _, env, path = saved
    copied = copy_policy(path.with_suffix(".json"), tmp_path / "shipped-name")
    meta = read_metadata(copied)
    assert meta["weights"] == "shipped-name.pt"
    assert meta["actor_weights"] == "shipped-name.safetensors"
    assert meta["node_names"] == list(env.node_names)
    assert load_policy(copied).path.name == "shipped-name.safetensors"
    assert (tmp_path / "shipped-name.pt").read_bytes() == path.with_suffix(".pt").read_bytes()
