"""Phase 1: train SAC on :class:`~v2gctl.rl.env.VoltageRegulationEnv`, in a reproducible run folder.

A run folder (in the style of rl-baselines3-zoo) keeps everything needed to repeat a run::

    RUN/config.json          the full TrainConfig (env options and SAC hyperparameters)
    RUN/command.txt          the command line as typed, and the canonical command
    RUN/versions.json        python, torch, stable-baselines3, gymnasium, numpy, opendssdirect
    RUN/monitor.csv          one row per episode: reward, length, time, violation rate
    RUN/checkpoints/         sac_<N>_steps.zip + replay buffer, for --resume (also on Ctrl-C)
    RUN/model.zip            the final SAC model (no replay buffer)
    RUN/policy.pt/.json      the deployable actor and its metadata (v2gctl.rl.policy_files)
    RUN/training_curve.png   episode reward and violation rate against env steps

The same seed, config and torch thread count give bit-identical weights; the thread count is
fixed (``torch_threads``) and recorded because 1 and 2 threads give different weights.
"""

from __future__ import annotations

import io
import json
import shlex
import sys
import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

from v2gctl.errors import ConfigError
from v2gctl.hubs import DEFAULT_P_MAX_KW, DEFAULT_Q_MAX_KVAR
from v2gctl.outputs import atomic_write_bytes, atomic_write_text, write_json
from v2gctl.rl.env import PAPER_EPISODE_LENGTH, PAPER_LOAD_RANGE
from v2gctl.rl.observations import HUB_FEATURES

#: Episode kinds of :class:`TrainConfig` (``random``: the paper's; ``day``: fleet days).
EPISODES = ("random", "day")
#: Actor kinds: ``mlp`` (the paper's, over the whole observation) or ``shared`` (one network
#: for every hub's row of local features, :mod:`v2gctl.rl.shared_actor`).
POLICIES = ("mlp", "shared")
#: ``shared``: the critics' hidden layers (the paper's); they see all training hubs at once.
SHARED_CRITIC_ARCH = (256, 256)


@dataclass(frozen=True)
class TrainConfig:
    """Everything that decides a phase-1 run. Defaults are the paper's settings."""

    hubs: tuple[str, ...] = ("890",)
    feeder: str = "ieee34"
    steps: int = 20_000
    seed: int = 0
    reward: str = "paper"
    observation: str = "paper"
    lam_min: float = PAPER_LOAD_RANGE[0]
    lam_max: float = PAPER_LOAD_RANGE[1]
    episode_length: int = PAPER_EPISODE_LENGTH
    p_max_kw: float = DEFAULT_P_MAX_KW
    q_max_kvar: float = DEFAULT_Q_MAX_KVAR
    hub_vminpu: float = 0.9
    #: ``random``: the paper's env (a new λ every step); ``day``: day episodes with the EV
    #: fleet ``fleet`` in the loop (:mod:`v2gctl.rl.day_env`; λ range and episode length unused).
    episode: str = "random"
    fleet: str = "default"
    #: Warm start from expert days (:mod:`v2gctl.rl.demonstrations`; ``day`` episodes only):
    #: how many oracle days, behaviour-cloning steps of the actor, and SAC updates of the
    #: critics with the cloned actor held; ``steps`` may then be 0 (the cloned actor alone).
    demonstrations: int = 0
    bc_steps: int = 3000
    bc_target: str = "action"
    critic_warmup: int = 0
    #: The oracle's margin above 0.95 pu in the demonstrations (its own default 3e-4): a
    #: cloned actor is off by a few 1e-3 pu, so it must be shown hours fixed with room to spare.
    demo_margin: float = 3e-4
    #: Profiles the day episodes are drawn from (shipped names or CSV paths), and whether
    #: the share of days whose shape is varied (:func:`v2gctl.rl.day_env.vary_profile`;
    #: demonstrations too).
    profiles: tuple[str, ...] = ("mild", "aggressive")
    day_variation: float = 0.0
    #: ``shared``: the per-hub shared actor (needs ``observation`` ``hub-local``; ``net_arch``
    #: is then the per-hub actor's, the critics keep 2x256).
    policy: str = "mlp"
    #: SAC (paper): actor and critics 2x256 ReLU, lr 3e-4, batch 256, gamma 0.99, buffer 1e6.
    learning_rate: float = 3e-4
    batch_size: int = 256
    gamma: float = 0.99
    buffer_size: int = 1_000_000
    net_arch: tuple[int, ...] = (256, 256)
    tau: float = 0.005
    learning_starts: int = 100
    train_freq: int = 1
    gradient_steps: int = 1
    torch_threads: int = 1
    checkpoint_every: int = 5_000
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        checks = {
            "steps": (self.steps >= (0 if self.demonstrations else 1), ">= 1 (>= 0 with demos)"),
            "demonstrations": (
                self.demonstrations == 0 or (self.demonstrations > 0 and self.episode == "day"),
                "0, or a positive day count with --episode day",
            ),
            "bc_steps": (self.bc_steps >= 0, ">= 0"),
            "bc_target": (self.bc_target in ("action", "pre-tanh"), "action or pre-tanh"),
            "critic_warmup": (self.critic_warmup >= 0, ">= 0"),
            "demo_margin": (0.0 <= self.demo_margin <= 0.05, "in [0, 0.05] pu"),
            "day_variation": (0.0 <= self.day_variation <= 1.0, "a share in [0, 1]"),
            "seed": (0 <= self.seed < 2**32, "0 .. 2**32 - 1"),
            "batch_size": (self.batch_size >= 1, ">= 1"),
            "buffer_size": (self.buffer_size >= 1, ">= 1"),
            "torch_threads": (1 <= self.torch_threads <= 64, "1 .. 64"),
            "checkpoint_every": (self.checkpoint_every >= 1, ">= 1"),
            "episode": (self.episode in EPISODES, " or ".join(EPISODES)),
            "policy": (self.policy in POLICIES, " or ".join(POLICIES)),
            "observation": (
                (self.policy == "shared") == (self.observation == "hub-local"),
                "hub-local with --policy shared, and only with it",
            ),
            "learning_rate": (0 < self.learning_rate < 1, "in (0, 1)"),
            "gamma": (0.0 <= self.gamma <= 1.0, "in [0, 1]"),
            "tau": (0.0 < self.tau <= 1.0, "in (0, 1]"),
            "learning_starts": (self.learning_starts >= 0, ">= 0"),
            "train_freq": (self.train_freq >= 1, ">= 1"),
            "gradient_steps": (self.gradient_steps >= 1, ">= 1"),
            "net_arch": (
                len(self.net_arch) >= 1 and all(1 <= n <= 65536 for n in self.net_arch),
                "one or more layer sizes in 1 .. 65536, e.g. 256,256",
            ),
        }
        for name, (ok, valid) in checks.items():
            if not ok:
                value = getattr(self, name)
                if name == "net_arch":
                    value = ",".join(str(n) for n in value)
                raise ConfigError(
                    f"training option {name}={value!r} is out of range; valid: {valid}"
                )

    @property
    def effective_buffer_size(self) -> int:
        """The buffer holds every transition of the run: a larger one only costs memory."""
        return min(self.buffer_size, self.steps + self.demonstrations * 24)

    def env_kwargs(self) -> dict[str, Any]:
        """The environment's keyword arguments (those of its episode kind only)."""
        common = {
            "feeder": self.feeder,
            "hubs": self.hubs,
            "reward": self.reward,
            "observation": self.observation,
            "p_max_kw": self.p_max_kw,
            "q_max_kvar": self.q_max_kvar,
            "hub_vminpu": self.hub_vminpu,
        }
        if self.episode == "day":
            return {
                **common,
                "fleet": self.fleet,
                "profiles": self.profiles,
                "day_variation": self.day_variation,
            }
        return {
            **common,
            "load_multiplier_range": (self.lam_min, self.lam_max),
            "episode_length": self.episode_length,
        }

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["hubs"], d["net_arch"] = list(self.hubs), list(self.net_arch)
        d["profiles"] = list(self.profiles)
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        known = {f.name for f in fields(cls)}
        kw = {k: v for k, v in data.items() if k in known}
        kw["hubs"] = tuple(kw.get("hubs", cls.hubs))
        kw["net_arch"] = tuple(kw.get("net_arch", cls.net_arch))
        kw["profiles"] = tuple(kw.get("profiles", cls.profiles))
        return cls(**kw)

    def command(self) -> str:
        """The canonical ``v2gctl train`` command that reproduces this config."""
        default = TrainConfig()
        parts = ["v2gctl", "train", "--phase1", "--hubs", ",".join(self.hubs)]
        for f in fields(self):
            if f.name in ("hubs", "extra", "net_arch", "profiles"):
                continue
            value = getattr(self, f.name)
            if f.name in ("steps", "seed", "torch_threads") or value != getattr(default, f.name):
                parts += [f"--{f.name.replace('_', '-')}", str(value)]
        if self.net_arch != default.net_arch:
            parts += ["--net-arch", ",".join(str(n) for n in self.net_arch)]
        if self.profiles != default.profiles:
            parts += ["--profiles", ",".join(self.profiles)]
        return shlex.join(parts)


#: Where oracle days are cached (their content depends only on the day, not on the run).
DEMO_CACHE = Path("v2gctl-runs") / "demonstrations"


def warm_start(model: Any, config: TrainConfig, cache: Path) -> dict[str, Any]:
    """Clone the oracle's days into the actor, keep them in the replay buffer, warm the critics."""
    from v2gctl.rl import demonstrations as demo
    from v2gctl.rl.day_env import LAM_SCALE_RANGE, DayFleetEnv

    env = DayFleetEnv(**config.env_kwargs())
    days = demo.draw_days(
        config.demonstrations, config.seed, len(env.sims), LAM_SCALE_RANGE, config.day_variation
    )
    start = time.perf_counter()
    options = {} if config.demo_margin == 3e-4 else {"margin": f"{config.demo_margin:g}"}
    played = demo.load_or_play(env, days, cache, options=options)
    collect_s = time.perf_counter() - start
    expert = demo.transitions(env, played)
    losses = demo.behaviour_clone(
        model, expert, config.bc_steps, config.seed, target_space=config.bc_target
    )
    demo.add_to_replay_buffer(model, expert)
    demo.warm_up_critics(model, config.critic_warmup)
    return {
        "expert": "oracle",
        "expert_options": options,
        "days": [vars(d) for d in days],
        "transitions": len(expert),
        "expert_mean_day_reward": float(expert.reward.sum() / len(days)),
        "bc_steps": config.bc_steps,
        "bc_target": config.bc_target,
        "bc_loss_every_100": losses,
        "critic_warmup": config.critic_warmup,
        "collect_or_load_s": round(collect_s, 1),
    }


def hyperparameters(config: TrainConfig) -> dict[str, Any]:
    return {
        "algorithm": "SAC",
        "learning_rate": config.learning_rate,
        "batch_size": config.batch_size,
        "gamma": config.gamma,
        "buffer_size": config.buffer_size,
        "effective_buffer_size": config.effective_buffer_size,
        "net_arch": list(config.net_arch),
        "activation": "ReLU",
        "tau": config.tau,
        "learning_starts": config.learning_starts,
        "train_freq": config.train_freq,
        "gradient_steps": config.gradient_steps,
        "ent_coef": "auto",
        "torch_threads": config.torch_threads,
        **({"critic_net_arch": list(SHARED_CRITIC_ARCH)} if config.policy == "shared" else {}),
    }


def _progress_callback(total: int, enabled: bool) -> Any:
    """A tqdm bar on stderr with the mean reward of the last 1000 steps (a step's, not an
    episode's as in the training curve) and their violation rate."""
    from collections import deque

    from stable_baselines3.common.callbacks import BaseCallback
    from tqdm import tqdm

    class Progress(BaseCallback):
        def _on_training_start(self) -> None:
            self.rewards: deque[float] = deque(maxlen=1000)
            self.violations: deque[bool] = deque(maxlen=1000)
            self.bar = tqdm(
                total=total,
                initial=self.model.num_timesteps,
                file=sys.stderr,
                disable=not enabled,
                mininterval=2.0,
                unit="step",
                desc="SAC",
            )

        def _on_step(self) -> bool:
            self.rewards.extend(float(r) for r in self.locals["rewards"])
            self.violations.extend(bool(i["violation"]) for i in self.locals["infos"])
            self.bar.update(len(self.locals["rewards"]))
            if self.n_calls % 100 == 0:
                mean_r = sum(self.rewards) / len(self.rewards)
                rate = sum(self.violations) / len(self.violations)
                self.bar.set_postfix(reward_per_step=f"{mean_r:.2f}", violations=f"{rate:.1%}")
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    return Progress()


def _latest_checkpoint(run: Path) -> tuple[Path, Path | None]:
    folder = run / "checkpoints"
    found = sorted(folder.glob("sac_*_steps.zip"), key=lambda p: int(p.stem.split("_")[1]))
    if not found:
        raise ConfigError(f"--resume {run}: no checkpoint in {folder}")
    steps = found[-1].stem.split("_")[1]
    buffer = folder / f"sac_replay_buffer_{steps}_steps.pkl"
    return found[-1], buffer if buffer.is_file() else None


def save_checkpoint(model: Any, folder: Path) -> Path:
    """Save ``model`` and its replay buffer as ``sac_<N>_steps`` (N: its step count), atomically.

    The names are stable-baselines3's CheckpointCallback's. The buffer is written first, so a
    model file always has its buffer beside it, and neither is ever half written.
    """
    steps = int(model.num_timesteps)
    for name, save in (
        (f"sac_replay_buffer_{steps}_steps.pkl", model.save_replay_buffer),
        (f"sac_{steps}_steps.zip", model.save),
    ):
        buffer = io.BytesIO()
        save(buffer)
        atomic_write_bytes(folder / name, buffer.getvalue())
    return folder / f"sac_{steps}_steps.zip"


def _checkpoint_callback(every: int, folder: Path) -> Any:
    """:func:`save_checkpoint` at every multiple of ``every`` env steps, counted from step 0
    (a resumed run checkpoints at the same steps); SB3's own callback writes in place."""
    from stable_baselines3.common.callbacks import BaseCallback

    class AtomicCheckpoint(BaseCallback):
        def _on_training_start(self) -> None:
            self.last = self.model.num_timesteps // every

        def _on_step(self) -> bool:
            if self.model.num_timesteps // every > self.last:
                self.last = self.model.num_timesteps // every
                save_checkpoint(self.model, folder)
            return True

    return AtomicCheckpoint()


class TrainingInterrupted(KeyboardInterrupt):
    """Ctrl-C during training, after the checkpoint that ``--resume`` continues from was saved."""

    def __init__(self, run: Path, checkpoint: Path, steps: int) -> None:
        super().__init__(f"interrupted at step {steps}; checkpoint {checkpoint}")
        self.run, self.checkpoint, self.steps = run, checkpoint, steps


def site_training_hubs(config: TrainConfig) -> tuple[TrainConfig, Any]:
    """``config`` with its ``auto:N`` hubs sited as ``simulate`` sites them for the day of
    ``profiles`` with the highest peak (:mod:`v2gctl.siting`), and the siting (``None`` for
    listed hubs)."""
    import dataclasses

    from v2gctl.simulation import Scenario, day_profile, site_scenario_hubs
    from v2gctl.siting import auto_hub_count

    if auto_hub_count(config.hubs) is None:
        return config, None
    days = [
        Scenario(
            feeder=config.feeder,
            profile=name,
            hubs=config.hubs,
            p_max_kw=config.p_max_kw,
            q_max_kvar=config.q_max_kvar,
            hub_vminpu=config.hub_vminpu,
        )
        for name in config.profiles
    ]
    peak = max(days, key=lambda day: max(day_profile(day).load_multiplier))
    sited, siting = site_scenario_hubs(peak)
    return dataclasses.replace(config, hubs=sited.hubs), siting


def _make_vec_env(config: TrainConfig, run: Path, append: bool) -> Any:
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    from v2gctl.rl.day_env import DayFleetEnv
    from v2gctl.rl.env import VoltageRegulationEnv

    env_class = DayFleetEnv if config.episode == "day" else VoltageRegulationEnv

    def factory() -> Any:
        env = env_class(**config.env_kwargs())
        return Monitor(
            env, str(run), info_keywords=("violation_rate",), override_existing=not append
        )

    return DummyVecEnv([factory])


@dataclass
class TrainResult:
    run: Path
    policy: Path
    steps: int
    wall_s: float
    steps_per_s: float


def train(
    config: TrainConfig,
    run: Path,
    *,
    resume: bool = False,
    progress: bool = True,
    argv: list[str] | None = None,
    demo_cache: Path | None = None,
) -> TrainResult:
    """Train (or resume) a phase-1 run in folder ``run``; see the module docstring."""
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import CallbackList

    from v2gctl.rl.policy_files import library_versions, save_policy

    torch.set_num_threads(config.torch_threads)
    run.mkdir(parents=True, exist_ok=True)
    if not resume:
        write_json(run / "config.json", config.as_dict())
        write_json(run / "versions.json", library_versions())
    typed = shlex.join(["v2gctl", *(argv if argv is not None else sys.argv[1:])])
    log = run / "command.txt"
    earlier = log.read_text(encoding="utf-8") if resume and log.is_file() else ""
    atomic_write_text(log, f"{earlier}typed:     {typed}\ncanonical: {config.command()}\n")
    # The env's hubs: auto:N sited once here; config (and its command) keeps auto:N.
    sited, siting = site_training_hubs(config)
    env = _make_vec_env(sited, run, append=resume)
    if resume:
        checkpoint, buffer = _latest_checkpoint(run)
        model = SAC.load(checkpoint, env=env, device="cpu")
        if buffer is not None:
            model.load_replay_buffer(buffer)
    else:
        if config.policy == "shared":
            from v2gctl.rl.shared_actor import SharedSACPolicy, policy_kwargs

            policy_class, kwargs = (
                SharedSACPolicy,
                policy_kwargs(config.net_arch, SHARED_CRITIC_ARCH),
            )
        else:
            policy_class, kwargs = "MlpPolicy", {"net_arch": list(config.net_arch)}
        model = SAC(
            policy_class,
            env,
            learning_rate=config.learning_rate,
            buffer_size=config.effective_buffer_size,
            learning_starts=config.learning_starts,
            batch_size=config.batch_size,
            tau=config.tau,
            gamma=config.gamma,
            train_freq=config.train_freq,
            gradient_steps=config.gradient_steps,
            policy_kwargs=kwargs,
            seed=config.seed,
            device="cpu",
            verbose=0,
        )
        if config.demonstrations:
            begun = time.perf_counter()
            warm = warm_start(model, sited, demo_cache or DEMO_CACHE)
            warm["warm_start_wall_s"] = round(time.perf_counter() - begun, 1)
            write_json(run / "warm_start.json", warm)
    remaining = config.steps - model.num_timesteps
    checkpoints = _checkpoint_callback(config.checkpoint_every, run / "checkpoints")
    start = time.perf_counter()
    if remaining > 0:
        try:
            model.learn(
                total_timesteps=remaining,
                callback=CallbackList([checkpoints, _progress_callback(config.steps, progress)]),
                reset_num_timesteps=False,
            )
        except KeyboardInterrupt:
            saved = save_checkpoint(model, run / "checkpoints")
            raise TrainingInterrupted(run, saved, int(model.num_timesteps)) from None
    wall = time.perf_counter() - start
    atomic_write_bytes(run / "model.zip", _model_bytes(model))
    probe = env.envs[0].unwrapped
    metadata = {
        "feeder": config.feeder,
        "feeder_master": str(probe.feeder_path.name),
        "hubs": list(sited.hubs),
        **({"hub_siting": siting.describe()} if siting is not None else {}),
        "p_max_kw": config.p_max_kw,
        "q_max_kvar": config.q_max_kvar,
        "hub_vminpu": config.hub_vminpu,
        "observation": config.observation,
        "observation_size": int(probe.observation_space.shape[0]),
        "node_names": list(probe.node_names),
        "action_layout": [f"{c}@{b}" for b in sited.hubs for c in ("a_p", "a_q")],
        **(
            {"actor": "shared", "hub_features": list(HUB_FEATURES)}
            if config.policy == "shared"
            else {}
        ),
        "reward": config.reward,
        "episode": config.episode,
        **(
            {
                "demonstrations": config.demonstrations,
                "bc_steps": config.bc_steps,
                "bc_target": config.bc_target,
                "critic_warmup": config.critic_warmup,
                "demo_margin": config.demo_margin,
                "day_variation": config.day_variation,
                "profiles": list(config.profiles),
            }
            if config.demonstrations
            else {}
        ),
        **(
            {"fleet": config.fleet}
            if config.episode == "day"
            else {
                "load_multiplier_range": [config.lam_min, config.lam_max],
                "episode_length": config.episode_length,
            }
        ),
        "steps": int(model.num_timesteps),
        "seed": config.seed,
        "hyperparameters": hyperparameters(config),
        "versions": library_versions(),
        "command": config.command(),
        "resumed": resume,
        "train_wall_s": round(wall, 1),
    }
    warm_file = run / "warm_start.json"
    if config.demonstrations and warm_file.is_file():
        warm = json.loads(warm_file.read_text(encoding="utf-8"))
        # demonstrations played (or read from the cache) + cloning + SAC: the whole run
        metadata["warm_start_wall_s"] = warm["warm_start_wall_s"]
        metadata["train_wall_s"] = round(wall + warm["warm_start_wall_s"], 1)
    policy_json = save_policy(model, run / "policy", metadata)[1]
    if int(model.num_timesteps) > 0:
        write_training_curve(run / "monitor.csv", run / "training_curve.png")
    elif warm_file.is_file():
        write_cloning_curve(warm_file, run / "training_curve.png")
    done = max(remaining, 0)
    return TrainResult(run, policy_json, int(model.num_timesteps), wall, done / max(wall, 1e-9))


def read_monitor(path: Path) -> Any:
    import pandas as pd

    return pd.read_csv(path, skiprows=1)


def write_training_curve(monitor_csv: Path, figure: Path) -> None:
    """Episode reward (an episode's sum) and violation rate against env steps, in the
    report's style (:func:`v2gctl.figures.training_figure`)."""
    from v2gctl import figures

    data = read_monitor(monitor_csv)
    rate = data.get("violation_rate")
    fig = figures.training_figure(data["l"].cumsum(), data["r"], violation_rate=rate)
    atomic_write_bytes(figure, figures.to_bytes(fig, "png"))


def write_cloning_curve(warm_start_json: Path, figure: Path) -> None:
    """A warm start's behaviour-cloning loss against its steps (a run without SAC steps)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    warm = json.loads(warm_start_json.read_text(encoding="utf-8"))
    losses = warm["bc_loss_every_100"]
    steps = [min(100 * i, warm["bc_steps"] - 1) for i in range(len(losses))]
    fig = Figure(figsize=(7, 3.5), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.semilogy(steps, losses, lw=1.5)
    ax.set_xlabel("behaviour-cloning step (minibatch of 256)")
    ax.set_ylabel("MSE to the oracle's action")
    fig.suptitle(f"Warm start: {len(warm['days'])} oracle days, {warm['transitions']} steps")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=120, metadata={"Software": None})
    atomic_write_bytes(figure, buffer.getvalue())


def _model_bytes(model: Any) -> bytes:
    """The final model (without its replay buffer) as stable-baselines3 zips it."""
    buffer = io.BytesIO()
    model.save(buffer, exclude=["replay_buffer"])
    return buffer.getvalue()


def load_run_config(run: Path) -> TrainConfig:
    path = run / "config.json"
    if not path.is_file():
        raise ConfigError(f"--resume {run}: {path.name} is missing (not a training run folder)")
    return TrainConfig.from_dict(json.loads(path.read_text(encoding="utf-8")))


__all__ = [
    "TrainConfig",
    "TrainResult",
    "TrainingInterrupted",
    "load_run_config",
    "save_checkpoint",
    "train",
]
