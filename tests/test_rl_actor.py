"""The numpy actor: the torch actor's actions, safetensors weights, and no torch at deployment."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys

import numpy as np
import pytest

from v2gctl.errors import ConfigError
from v2gctl.resources import shipped_dir
from v2gctl.rl.actor import read_weights
from v2gctl.rl.policy_files import load_policy, read_metadata
from v2gctl.simulation import DaySimulator, Scenario

SHIPPED = sorted(shipped_dir("policies").glob("*.json"))
#: The paper-MDP and day policies (the shared one's days: tests/test_rl_shared_policy.py).
WHOLE_FEEDER = [p for p in SHIPPED if read_metadata(p).get("actor") != "shared"]


def _torch_actor(meta_path):
    """SB3's actor of a shipped policy, built as v2gctl loaded it before the numpy actor."""
    import gymnasium as gym
    import torch
    from stable_baselines3.sac.policies import SACPolicy

    from v2gctl.rl.observations import OBSERVATION_BOUNDS

    meta = read_metadata(meta_path)
    lo, hi = OBSERVATION_BOUNDS[meta["observation"]]
    obs = gym.spaces.Box(lo, hi, shape=(meta["observation_size"],), dtype=np.float32)
    act = gym.spaces.Box(-1.0, 1.0, shape=(2 * len(meta["hubs"]),), dtype=np.float32)
    arch = meta["hyperparameters"]["net_arch"]
    policy = SACPolicy(obs, act, lr_schedule=lambda _: 0.0, net_arch=arch)
    policy.actor.load_state_dict(torch.load(meta_path.with_suffix(".pt"), weights_only=True))
    return policy.actor.eval()


@pytest.mark.parametrize("meta_path", SHIPPED, ids=lambda p: p.stem)
def test_safetensors_hold_the_pt_weights_bit_for_bit(meta_path):
    pt, st = (
        read_weights(meta_path.with_suffix(".pt")),
        read_weights(meta_path.with_suffix(".safetensors")),
    )
    assert sorted(pt) == sorted(st)
    assert all(st[k].dtype == pt[k].dtype and np.array_equal(st[k], pt[k]) for k in pt)
    assert read_metadata(meta_path)["actor_weights"] == meta_path.with_suffix(".safetensors").name


@pytest.mark.parametrize("meta_path", WHOLE_FEEDER, ids=lambda p: p.stem)
def test_numpy_actor_acts_as_the_torch_actor_on_the_shipped_days(meta_path):
    """Every observation a shipped policy sees in the paper's days: actions within 1e-6."""
    import torch

    meta = read_metadata(meta_path)
    actor, policy = _torch_actor(meta_path), load_policy(meta_path)
    seen = []
    for profile in ("mild", "aggressive"):
        for ev in (True, False):
            sim = DaySimulator(
                Scenario(hubs=tuple(meta["hubs"]), profile=profile, ev_constraints=ev)
            )
            controller = sim.make_controller("sac", {"policy": str(meta_path)})
            act = controller.act
            day = sim.profile  # the forecast a day-forecast policy sees
            controller.act = lambda obs, act=act, day=day: seen.append((obs, day)) or act(obs)
            sim.run(controller)
    worst = 0.0
    for obs, day in seen:
        where = {"hour": obs.hour, "fleet": obs.fleet, "profile": day}
        x = policy.observation(obs.node_voltages_pu, obs.load_multiplier, **where)
        with torch.no_grad():
            want = actor(torch.as_tensor(x[None]), deterministic=True).numpy()[0]
        got = policy.act(obs.node_voltages_pu, obs.load_multiplier, **where)
        worst = max(worst, float(np.abs(got.ravel() - want).max()))
    assert len(seen) >= 4 * 17 and worst <= 1e-6


def test_a_run_with_only_its_pt_still_loads(tmp_path):
    """Run folders written before the .safetensors copy: the .pt is read (through torch)."""
    source = shipped_dir("policies") / "ieee34-890-844-832-830-860.json"
    shutil.copy(source, tmp_path / "old.json")
    shutil.copy(source.with_suffix(".pt"), tmp_path / "old.pt")
    old, shipped = load_policy(tmp_path / "old.json"), load_policy(source)
    assert old.path.name == "old.pt"
    v = np.linspace(0.8, 1.05, len(shipped.metadata["node_names"]))
    assert np.array_equal(old.act(v, 1.5), shipped.act(v, 1.5))


def test_broken_weights_are_config_errors_naming_the_file(tmp_path):
    source = shipped_dir("policies") / "ieee34-890.json"
    shutil.copy(source, tmp_path / "cut.json")
    (tmp_path / "cut.safetensors").write_bytes(
        source.with_suffix(".safetensors").read_bytes()[:500]
    )
    with pytest.raises(ConfigError, match=r"cut\.safetensors cannot be read"):
        load_policy(tmp_path / "cut.json")
    five = shipped_dir("policies") / "ieee34-890-844-832-830-860.json"  # same observation
    shutil.copy(five.with_suffix(".safetensors"), tmp_path / "cut.safetensors")
    with pytest.raises(ConfigError, match=r"layer mu is \(10, 256\).*expected \(2, 256\)"):
        load_policy(tmp_path / "cut.json")


HEAVY = ("torch", "stable_baselines3", "gymnasium")


@pytest.mark.parametrize(
    "args",
    [
        ["simulate", "--controller", "sac", "--no-ev-constraints"],
        ["compare", "--controllers", "none,sac"],
        [
            "simulate",
            "--controller",
            "sac",
            "--option",
            "policy=shared",
            "--hubs",
            "890,844,832,830,860",
            "--no-ev-constraints",
        ],
        [
            "sweep",
            "--controllers",
            "sac",
            "--ev-constraints",
            "off",
            "--seeds",
            "0",
            "--workers",
            "1",
        ],
    ],
    ids=lambda a: a[0],
)
def test_deploying_sac_imports_no_torch_and_no_gymnasium(args, tmp_path):
    code = (
        "import sys\nfrom click.testing import CliRunner\nfrom v2gctl.cli import main\n"
        f"r = CliRunner().invoke(main, {[*args, '--output', str(tmp_path / 'out')]!r})\n"
        "assert r.exit_code == 0, r.output\n"
        f"print([m for m in {HEAVY!r} if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    assert ast.literal_eval(out.stdout.strip().splitlines()[-1]) == []
