"""Reinforcement learning: the Gymnasium environment, rewards, observations, SAC training.

Importing :mod:`v2gctl.rl` registers ``v2gctl/VoltageRegulation-v0`` (the paper's MDP) and
``v2gctl/VoltageRegulationDay-v0`` (day episodes with the EV fleet) with gymnasium. Torch and
stable-baselines3 are imported only for training (:mod:`v2gctl.rl.training`, and
:func:`v2gctl.rl.policy_files.save_policy`), inside the functions that need them: a deployed
policy runs in numpy (:mod:`v2gctl.rl.actor`).
"""

from v2gctl.rl import day_env
from v2gctl.rl.day_env import DAY_ENV_ID, DayFleetEnv
from v2gctl.rl.env import ENV_ID, VoltageRegulationEnv, register

register()
day_env.register()

__all__ = ["DAY_ENV_ID", "ENV_ID", "DayFleetEnv", "VoltageRegulationEnv"]
