"""Ctrl-C during `v2gctl train` leaves a checkpoint that `--resume` continues from."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from v2gctl.cli import main

TINY = ["train", "--phase1", "--seed", "2", "--net-arch", "16,16", "--batch-size", "16",
        "--learning-starts", "40", "--checkpoint-every", "100", "--no-progress",
        "--format", "json"]  # fmt: skip


@pytest.mark.slow
def test_ctrl_c_saves_a_checkpoint_and_resume_finishes(tmp_path, monkeypatch):
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList

    import v2gctl.rl.training as training

    class CtrlC(BaseCallback):
        """Stands in for the user's Ctrl-C (SIGINT raises KeyboardInterrupt the same way)."""

        def _on_step(self) -> bool:
            if self.model.num_timesteps >= 130:
                raise KeyboardInterrupt
            return True

    progress = training._progress_callback
    monkeypatch.setattr(
        training, "_progress_callback", lambda *a: CallbackList([progress(*a), CtrlC()])
    )
    run = tmp_path / "run"
    stopped = CliRunner().invoke(main, [*TINY, "--steps", "250", "--output", str(run)])
    assert stopped.exit_code == 130, stopped.output
    checkpoint = run / "checkpoints" / "sac_130_steps.zip"
    assert f"interrupted at step 130; checkpoint {checkpoint}" in stopped.stderr
    assert "continue with: v2gctl train --phase1 --resume --output" in stopped.stderr
    assert (
        checkpoint.is_file() and (run / "checkpoints" / "sac_replay_buffer_130_steps.pkl").is_file()
    )
    assert not (run / "policy.pt").exists()
    assert not list(run.rglob("*.tmp"))  # every file was written whole

    monkeypatch.undo()
    resumed = CliRunner().invoke(main, [*TINY, "--steps", "250", "--output", str(run), "--resume"])
    assert resumed.exit_code == 0, resumed.output
    assert json.loads(resumed.stdout)["steps"] == 250
    meta = json.loads((run / "policy.json").read_text())
    assert meta["resumed"] is True and meta["steps"] == 250
    assert (run / "checkpoints" / "sac_200_steps.zip").is_file()  # counted from step 130 on
    log = (run / "command.txt").read_text()
    assert log.count("typed:") == 2 and "--resume" in log
