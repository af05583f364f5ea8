"""Reinforcement learning: the Gymnasium environment, rewards, observations, SAC training.

Importing :mod:`v2gctl.rl` registers ``v2gctl/VoltageRegulation-v0`` with gymnasium. Torch and
stable-baselines3 are imported only by :mod:`v2gctl.rl.training` and
:mod:`v2gctl.rl.policy_files`, inside the functions that need them.
"""

from v2gctl.rl.env import ENV_ID, VoltageRegulationEnv, register

register()

__all__ = ["ENV_ID", "VoltageRegulationEnv"]
