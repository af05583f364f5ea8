"""Reinforcement learning: the Gymnasium environment, rewards, observations, SAC training.

The package registers ``v2gctl/VoltageRegulation-v0`` (the paper's MDP) and
``v2gctl/VoltageRegulationDay-v0`` (day episodes with the EV fleet) with gymnasium when an env
is first asked for: on reading one of the names below (``v2gctl.rl.ENV_ID``), on importing
:mod:`v2gctl.rl.env` or :mod:`v2gctl.rl.day_env`, on ``import v2gctl.rl`` once gymnasium is
imported, and on ``import gymnasium`` after ``import v2gctl.rl`` (so ``gym.make`` finds them
in any import order). Importing the package alone imports neither gymnasium nor the envs: a deployed
policy (:mod:`v2gctl.rl.policy_files`, :mod:`v2gctl.rl.actor`) runs without them, and
gymnasium's import was a tenth of a second of every ``compare``. Torch and stable-baselines3
are imported only for training (:mod:`v2gctl.rl.training`, and
:func:`v2gctl.rl.policy_files.save_policy`), inside the functions that need them.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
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

#: The modules that define the envs (each registers both at the end of its import).
ENV_MODULES = ("env", "day_env")

__all__ = ["DAY_ENV_ID", "ENV_ID", "DayFleetEnv", "VoltageRegulationEnv"]


def register() -> None:
    """Register both envs with gymnasium (idempotent; imports gymnasium and the envs)."""
    for module in ENV_MODULES:
        importlib.import_module(f"{__name__}.{module}").register()


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    register()
    module = importlib.import_module(f"{__name__}.{_LAZY[name]}")
    return module if name == _LAZY[name] else getattr(module, name)


class _RegisterAfterGymnasium(importlib.abc.MetaPathFinder):
    """Registers the envs right after gymnasium's own import, where that comes after this
    package's: ``import v2gctl.rl`` then ``import gymnasium`` then ``gym.make("v2gctl/...")``
    works as it did when the package imported gymnasium itself. One shot: it leaves
    ``sys.meta_path`` on the first look-up of gymnasium and hands the import to the finders
    that would have done it."""

    def find_spec(self, name: str, path: Any = None, target: Any = None) -> Any:
        if name != "gymnasium":
            return None
        if self in sys.meta_path:
            sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        exec_module = spec.loader.exec_module

        def exec_then_register(module: Any) -> None:
            exec_module(module)
            # An env module being imported is what imported gymnasium: it registers both
            # envs when it ends.
            if not any(f"{__package__}.{m}" in sys.modules for m in ENV_MODULES):
                register()

        spec.loader.exec_module = exec_then_register  # this spec's own loader instance
        return spec


if "gymnasium" in sys.modules:  # ``import gymnasium; import v2gctl.rl``: register now
    register()
elif not any(isinstance(f, _RegisterAfterGymnasium) for f in sys.meta_path):
    sys.meta_path.insert(0, _RegisterAfterGymnasium())
