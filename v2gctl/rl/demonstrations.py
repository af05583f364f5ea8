"""Expert days for the fleet-day policy: the oracle's schedules, played on the day env, cached.

SAC alone, on a 17-step day with a sparse ``hours`` reward, learns slowly which hours a fleet's
energy should go to (the one-hub day policy needed 48k steps to tie droop). The clairvoyant
``oracle`` (:mod:`v2gctl.controllers.oracle`) knows the answer for any day it is shown, so its
days are played on :class:`~v2gctl.rl.day_env.DayFleetEnv` itself: each step is the env's own
transition (the observation it builds, the action the oracle asks for, the env's reward), so a
warm start learns exactly what the deployed controller will see.

An oracle day costs seconds (five hubs: 5-12 s on 2 cores), so each day is cached once as a
small ``.npz`` of *raw* per-step values (idle voltages, λ, hour, fleet view, action, reward)
under ``cache_dir``; the observation is rebuilt from them by name, so changing the observation
function does not need new oracle days. Demonstration fleet seeds are drawn from
[:data:`FIRST_DEMO_SEED`, ...): the seeds the tables evaluate on (0-19) are never shown.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from v2gctl.controllers.base import FleetView
from v2gctl.outputs import atomic_write_bytes

#: Fleet seeds below this are the evaluation seeds of the docs' tables; demonstrations skip them.
FIRST_DEMO_SEED = 1000
#: Raw arrays kept per day (one row per V2G hour).
FIELDS = (
    "voltages",
    "lam",
    "hour",
    "plugged_in",
    "mean_soc",
    "p_dis",
    "p_ch",
    "action",
    "reward",
)


@dataclass(frozen=True)
class DemoDay:
    """Which day: the env's profile index, its λ scale, the fleet seed, and the day variation
    (:func:`~v2gctl.rl.day_env.vary_profile`: λ curve shift in hours, midday participation dip)."""

    profile: int
    scale: float
    fleet_seed: int
    shift: int = 0
    dip: float = 0.0

    def key(self, env: Any) -> str:
        name = Path(env.sims[self.profile].scenario.profile).stem
        varied = f"_s{self.shift}_d{self.dip:.4f}" if self.shift or self.dip else ""
        hubs = "-".join(h.bus for h in env.hubs)
        return f"{hubs}_{name}_x{self.scale:.4f}_f{self.fleet_seed}{varied}"


def draw_days(
    n: int, seed: int, n_profiles: int, scale_range: tuple[float, float], varied: float = 0.0
) -> list[DemoDay]:
    """``n`` days: profiles in turn, a λ scale (and for a share ``varied`` of the days a
    shift and a dip) drawn from ``(seed, i)``, fleet seed ``FIRST_DEMO_SEED + i``. Day ``i``
    does not depend on ``n``, so a longer list reuses the cache of a shorter one."""
    from v2gctl.rl.day_env import DIP_RANGE, SHIFT_RANGE

    days = []
    for i in range(n):
        rng = np.random.default_rng([seed, i])
        scale = round(float(rng.uniform(*scale_range)), 4)
        shift, dip = 0, 0.0
        if varied:
            shift = int(rng.integers(SHIFT_RANGE[0], SHIFT_RANGE[1] + 1))
            dip = round(float(rng.uniform(*DIP_RANGE)), 4)
            if rng.uniform() >= varied:
                shift, dip = 0, 0.0
        days.append(DemoDay(i % n_profiles, scale, FIRST_DEMO_SEED + i, shift, dip))
    return days


def play_expert_day(
    env: Any, day: DemoDay, expert: str = "oracle", options: dict[str, str] | None = None
) -> dict[str, np.ndarray]:
    """Play ``day`` on ``env`` with ``expert`` (a registered controller, built with
    ``options``) and return its raw rows."""
    from v2gctl.controllers.registry import build

    for sim in env.sims:  # OpenDSS keeps traces of earlier days: a day must not depend on them
        sim.engine.recompile()
    env.reset(options=vars(day))
    controller = build(expert, env.controller_context(), options or {})
    controller.reset(day.fleet_seed)
    rows: dict[str, list[Any]] = {f: [] for f in FIELDS}
    done = False
    while not done:
        obs = env.controller_observation()
        action = np.clip(np.asarray(controller.act(obs), dtype=np.float64), -1.0, 1.0)
        fleet = obs.fleet
        rows["voltages"].append(obs.node_voltages_pu.copy())
        rows["lam"].append(obs.load_multiplier)
        rows["hour"].append(obs.hour)
        for name, attr in (
            ("plugged_in", "plugged_in"),
            ("mean_soc", "mean_soc"),
            ("p_dis", "p_discharge_avail_kw"),
            ("p_ch", "p_charge_avail_kw"),
        ):
            rows[name].append(np.asarray(getattr(fleet, attr), dtype=float))
        rows["action"].append(action.reshape(-1, 2))
        _, reward, done, _, _ = env.step(action.ravel())
        rows["reward"].append(reward)
    return {f: np.asarray(v) for f, v in rows.items()}


def load_or_play(
    env: Any,
    days: list[DemoDay],
    cache_dir: Path,
    expert: str = "oracle",
    options: dict[str, str] | None = None,
) -> list[tuple[DemoDay, dict[str, np.ndarray]]]:
    """Each day's raw rows, from ``cache_dir`` where cached, else played and cached (the file
    name holds the expert, its options and the day)."""
    import io

    cache_dir.mkdir(parents=True, exist_ok=True)
    out = []
    for day in days:
        tag = "".join(f"_{k}{v}" for k, v in sorted((options or {}).items()))
        path = cache_dir / f"{expert}{tag}_{day.key(env)}.npz"
        if path.is_file():
            with np.load(path) as data:
                rows = {f: data[f] for f in FIELDS}
        else:
            rows = play_expert_day(env, day, expert, options)
            buffer = io.BytesIO()
            np.savez_compressed(buffer, **rows)
            atomic_write_bytes(path, buffer.getvalue())
        out.append((day, rows))
    return out


@dataclass
class Transitions:
    """Expert transitions in the env's observation: what SAC's replay buffer stores."""

    obs: np.ndarray
    action: np.ndarray
    reward: np.ndarray
    next_obs: np.ndarray
    done: np.ndarray

    def __len__(self) -> int:
        return len(self.action)


def transitions(env: Any, played: list[tuple[DemoDay, dict[str, np.ndarray]]]) -> Transitions:
    """Rebuild the env's observations from the raw rows (its observation function and bounds)."""
    from v2gctl.rl.day_env import vary_profile
    from v2gctl.rl.observations import OBSERVATION_BOUNDS

    lo, hi = OBSERVATION_BOUNDS[env.observation_name]
    obs, act, rew, nxt, done = [], [], [], [], []
    for day, rows in played:
        profile = vary_profile(env.sims[day.profile].profile, day.scale, day.shift, day.dip)
        day_obs = []
        for t in range(len(rows["hour"])):
            fleet = FleetView(
                rows["plugged_in"][t], rows["mean_soc"][t], rows["p_dis"][t], rows["p_ch"][t]
            )
            o = env.observation_fn(
                rows["voltages"][t],
                float(rows["lam"][t]),
                hour=int(rows["hour"][t]),
                fleet=fleet,
                p_max_kw=env.p_max,
                profile=profile,
            )
            day_obs.append(np.clip(o, lo, hi).astype(np.float32))
        n = len(day_obs)
        obs += day_obs
        nxt += [*day_obs[1:], np.zeros_like(day_obs[-1])]
        done += [False] * (n - 1) + [True]
        act += list(rows["action"].reshape(n, -1))
        rew += list(rows["reward"])
    return Transitions(
        np.asarray(obs, np.float32),
        np.asarray(act, np.float32),
        np.asarray(rew, np.float32),
        np.asarray(nxt, np.float32),
        np.asarray(done, bool),
    )


#: ``behaviour_clone`` targets: the action itself, or its pre-tanh value (expert actions
#: clipped to ±PRE_TANH_CLIP first), where a hub at full output is a large target, not a
#: vanishing gradient at tanh's flat end.
BC_TARGETS = ("action", "pre-tanh")
PRE_TANH_CLIP = 0.99


def behaviour_clone(
    model: Any,
    demos: Transitions,
    steps: int,
    seed: int,
    lr: float = 1e-3,
    target_space: str = "action",
) -> list[float]:
    """Fit SAC's actor so that its deterministic action (tanh of the mean) is the expert's.

    A mean-squared error on the squashed mean (``action``) or on the mean against the
    expert's ``atanh`` (``pre-tanh``), minibatches of 256 drawn from ``seed``; the actor's own
    optimiser is untouched (SAC's fine-tuning starts from fresh Adam moments). Returns the
    loss every 100 steps (the curve the docs show).
    """
    import torch

    actor = model.actor
    optimiser = torch.optim.Adam(actor.parameters(), lr=lr)
    rng = np.random.default_rng(seed)
    obs = torch.as_tensor(demos.obs)
    pre_tanh = target_space == "pre-tanh"
    clip = PRE_TANH_CLIP if pre_tanh else 1.0
    target = np.clip(demos.action, -clip, clip)
    target = torch.as_tensor(np.arctanh(target) if pre_tanh else target)
    losses = []
    for step in range(steps):
        batch = rng.integers(len(demos), size=min(256, len(demos)))
        mean, _, _ = actor.get_action_dist_params(obs[batch])
        fitted = mean if pre_tanh else torch.tanh(mean)
        loss = torch.nn.functional.mse_loss(fitted, target[batch])
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        if step % 100 == 0 or step == steps - 1:
            losses.append(float(loss.detach()))
    return losses


def add_to_replay_buffer(model: Any, demos: Transitions) -> None:
    """Put the expert transitions in SAC's replay buffer (kept there as it fills)."""
    for i in range(len(demos)):
        model.replay_buffer.add(
            demos.obs[i : i + 1],
            demos.next_obs[i : i + 1],
            demos.action[i : i + 1],
            demos.reward[i : i + 1],
            demos.done[i : i + 1],
            [{}],
        )


def warm_up_critics(model: Any, steps: int) -> None:
    """SAC's own updates on the buffer, the actor restored after each: the critics learn the
    value of the cloned actor before fine-tuning lets them move it."""
    import copy

    from stable_baselines3.common.logger import configure

    if steps <= 0:
        return
    model.set_logger(configure(None, []))
    for _ in range(steps):
        kept = copy.deepcopy(model.actor.state_dict())
        model.train(gradient_steps=1, batch_size=model.batch_size)
        model.actor.load_state_dict(kept)
