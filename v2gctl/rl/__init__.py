"""Reinforcement learning: the Gymnasium environment, rewards, observations, SAC training.

The package registers ``v2gctl/VoltageRegulation-v0`` (the paper's MDP) and
``v2gctl/VoltageRegulationDay-v0`` (day episodes with the EV fleet) with gymnasium when an env
is first asked for: on reading one of the names below (``v2gctl.rl.ENV_ID``), on importing
:mod:`v2gctl.rl.env` or :mod:`v2gctl.rl.day_env`, and on ``import v2gctl.rl`` once gymnasium
is imported. Importing the package alone imports neither gymnasium nor the envs: a deployed
policy (:mod:`v2gctl.rl.policy_files`, :mod:`v2gctl.rl.actor`) runs without them, and
gymnasium's import was a tenth of a second of every ``compare``. Torch and stable-baselines3
are imported only for training (:mod:`v2gctl.rl.training`, and
:func:`v2gctl.rl.policy_files.save_policy`), inside the functions that need them.
"""

from __future__ import annotations

import importlib
import sys
from typing import Any

#: The names this package offers, and the module that defines each (imported when read).
_LAZY = {
    "ENV_ID": "env",
    "VoltageRegulationEnv": "env",
    "DAY_ENV_ID": "day_env",
    "DayFleetEnv": "day_env",
    "env": "env",
    "day_env": "day_env",
}

__all__ = ["DAY_ENV_ID", "ENV_ID", "DayFleetEnv", "VoltageRegulationEnv"]


def register() -> None:
    """Register both envs with gymnasium (idempotent; imports gymnasium and the envs)."""
    for module in ("env", "day_env"):
        importlib.import_module(f"{__name__}.{module}").register()


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    register()
    module = importlib.import_module(f"{__name__}.{_LAZY[name]}")
    return module if name == _LAZY[name] else getattr(module, name)


if "gymnasium" in sys.modules:  # ``import gymnasium; import v2gctl.rl``: as it always did
    register()
