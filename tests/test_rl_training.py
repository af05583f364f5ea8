"""Phase 1 end to end through the CLI: a tiny run, its folder, --resume, reproducibility."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from v2gctl.cli import main
from v2gctl.rl.training import TrainConfig

TINY = [
    "train", "--phase1", "--hubs", "890", "--seed", "4", "--net-arch", "32,32",
    "--batch-size", "32", "--learning-starts", "50", "--checkpoint-every", "100",
    "--no-progress", "--format", "json",
]  # fmt: skip


def _train(tmp, *extra: str) -> dict:
    result = CliRunner().invoke(main, [*TINY, *extra], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return json.loads(result.output.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A 200-step run; its first policy is kept aside before --resume overwrites it."""
    import shutil

    folder = tmp_path_factory.mktemp("run") / "r"
    summary = _train(folder, "--steps", "200", "--output", str(folder))
    shutil.copy(folder / "policy.pt", folder.parent / "first_policy.pt")
    return folder, summary


@pytest.mark.slow
def test_run_folder_keeps_what_repeats_the_run(run):
    folder, summary = run
    assert summary["steps"] == 200
    for name in ("config.json", "command.txt", "versions.json", "monitor.csv", "model.zip",
                 "policy.pt", "policy.json", "training_curve.png"):  # fmt: skip
        assert (folder / name).is_file(), name
    config = json.loads((folder / "config.json").read_text())
    assert config["seed"] == 4 and config["hubs"] == ["890"] and config["gamma"] == 0.99
    meta = json.loads((folder / "policy.json").read_text())
    assert meta["command"] == TrainConfig.from_dict(config).command()
    assert meta["versions"]["torch"] and meta["hyperparameters"]["torch_threads"] == 1
    assert len(meta["node_names"]) == meta["observation_size"]
    monitor = (folder / "monitor.csv").read_text().splitlines()
    assert monitor[1].startswith("r,l,t,violation_rate") and len(monitor) == 2 + 2  # 2 episodes


@pytest.mark.slow
def test_same_command_same_weights(tmp_path, run):
    import torch

    folder, _ = run
    again = tmp_path / "again"
    _train(again, "--steps", "200", "--output", str(again))
    a = torch.load(again / "policy.pt", weights_only=True)
    b = torch.load(folder.parent / "first_policy.pt", weights_only=True)
    assert a.keys() == b.keys()
    assert all(torch.equal(a[k], b[k]) for k in a)


@pytest.mark.slow
def test_resume_continues_from_the_last_checkpoint(run):
    folder, _ = run
    summary = _train(folder, "--steps", "300", "--output", str(folder), "--resume")
    assert summary["steps"] == 300
    assert "--resume" in (folder / "command.txt").read_text()
    assert (folder / "checkpoints" / "sac_300_steps.zip").is_file()
    assert len((folder / "monitor.csv").read_text().splitlines()) == 2 + 3


@pytest.mark.slow
def test_trained_policy_runs_a_day_through_simulate(run, tmp_path):
    folder, _ = run
    args = ["simulate", "--controller", "sac", "--option", f"policy={folder / 'policy.json'}",
            "--hubs", "890", "--no-ev-constraints", "--format", "json",
            "--output", str(tmp_path / "day")]  # fmt: skip
    result = CliRunner().invoke(main, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output)["summary"]
    assert 0.5 < summary["min"] <= summary["mean"] <= summary["max"] < 1.2


def test_resume_without_a_run_folder_is_a_config_error(tmp_path):
    result = CliRunner().invoke(main, [*TINY, "--resume", "--output", str(tmp_path)])
    assert result.exit_code == 2
    assert "config.json is missing" in result.output
