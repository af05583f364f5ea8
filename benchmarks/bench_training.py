"""SAC training speed on the feeder env against the same SAC on a null env, in one run.

The null env has the same observation and action spaces and does no work, so the ratio of
the two speeds is what the feeder costs: ``env share = 1 - ours / null`` of a training step.
Also prints the env steps each shipped policy needed (from its metadata).

    python benchmarks/bench_training.py [--hubs 890,844,832,830,860] [--steps 1000]
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np


class NullEnv(gym.Env):
    """Same spaces as the feeder env; constant observation, zero reward."""

    def __init__(self, observation_space: gym.Space, action_space: gym.Space, length: int):
        self.observation_space, self.action_space, self.length = (
            observation_space,
            action_space,
            length,
        )
        self._obs = np.ones(observation_space.shape, dtype=np.float32)
        self._t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._t = 0
        return self._obs, {}

    def step(self, action):
        self._t += 1
        return self._obs, 0.0, False, self._t >= self.length, {"violation": False}


def make_model(env: gym.Env, steps: int) -> object:
    from stable_baselines3 import SAC
    from stable_baselines3.common.vec_env import DummyVecEnv

    model = SAC("MlpPolicy", DummyVecEnv([lambda: env]), buffer_size=steps + 300,
                learning_starts=100, seed=0, device="cpu")  # fmt: skip
    model.learn(200)  # warm up: allocations and the first updates
    return model


def interleaved_rates(envs: list[gym.Env], steps: int, rounds: int) -> list[float]:
    """Steps/s of each env's SAC, measured in alternating chunks so load changes hit all."""
    models = [make_model(env, steps) for env in envs]
    spent = [0.0] * len(envs)
    for _ in range(rounds):
        for i, model in enumerate(models):
            start = time.perf_counter()
            model.learn(steps // rounds, reset_num_timesteps=False)
            spent[i] += time.perf_counter() - start
    return [(steps // rounds) * rounds / t for t in spent]


#: Training steps/s on the feeder env over a null env's: the feeder costs at most a tenth of a
#: training step (the network's updates are the rest).
TARGET = 0.9


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hubs", default="890,844,832,830,860")
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()

    from v2gctl.resources import shipped_dir
    from v2gctl.rl.env import VoltageRegulationEnv

    feeder = VoltageRegulationEnv(hubs=args.hubs)
    null = NullEnv(feeder.observation_space, feeder.action_space, feeder.episode_length)
    import torch

    torch.set_num_threads(args.threads)
    ours, ref = interleaved_rates([feeder, null], args.steps, rounds=5)
    print(f"hubs {args.hubs}, {args.steps} steps, torch threads {args.threads}")
    print(f"feeder env : {ours:7.1f} training steps/s")
    print(f"null env   : {ref:7.1f} training steps/s")
    print(
        f"ratio      : {ours / ref:.3f}  (env share of a training step: {1 - ours / ref:.1%}; "
        f"target >= {TARGET})"
    )
    for meta_path in sorted(shipped_dir("policies").glob("*.json")):
        meta = json.loads(meta_path.read_text())
        print(
            f"shipped {meta_path.stem}: {meta['steps']} env steps "
            f"({meta.get('train_wall_s', '?')} s of training when shipped)"
        )


if __name__ == "__main__":
    main()
