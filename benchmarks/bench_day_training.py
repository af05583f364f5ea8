"""Fleet-day training speed: demonstration collection, behaviour cloning and SAC on the day env,
each beside SB3's SAC on a null env with the same spaces, measured in one process.

    python benchmarks/bench_day_training.py [--hubs 890,844,832,830,860] [--steps 600] [--days 1]

Prints the SAC steps/s on the day env and the null env (interleaved, as bench_training.py),
the oracle's demonstration transitions/s (an uncached day played on the env), and behaviour
cloning minibatch updates/s, each also as a ratio to the null env's SAC steps/s.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_training import NullEnv, interleaved_rates


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hubs", default="890,844,832,830,860")
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--days", type=int, default=1, help="oracle days to time (uncached)")
    args = parser.parse_args()

    import torch
    from stable_baselines3 import SAC

    from v2gctl.rl import demonstrations as demo
    from v2gctl.rl.day_env import LAM_SCALE_RANGE, DayFleetEnv

    torch.set_num_threads(1)
    env = DayFleetEnv(hubs=args.hubs, observation="day-forecast")
    null = NullEnv(env.observation_space, env.action_space, 17)
    ours, ref = interleaved_rates([env, null], args.steps, rounds=3)

    days = demo.draw_days(args.days, 0, len(env.sims), LAM_SCALE_RANGE)
    with tempfile.TemporaryDirectory() as cache:
        start = time.perf_counter()
        played = demo.load_or_play(env, days, Path(cache))
        collect_s = time.perf_counter() - start
    expert = demo.transitions(env, played)
    model = SAC("MlpPolicy", env, seed=0, device="cpu", buffer_size=1000)
    bc_steps = 300
    start = time.perf_counter()
    demo.behaviour_clone(model, expert, bc_steps, seed=0)
    bc_rate = bc_steps / (time.perf_counter() - start)
    demo_rate = len(expert) / collect_s

    print(f"hubs {args.hubs}, observation day-forecast, torch threads 1")
    print(f"SAC on the day env  : {ours:8.1f} steps/s   ratio to null {ours / ref:.3f}")
    print(f"SAC on a null env   : {ref:8.1f} steps/s   (the reference of every ratio)")
    print(
        f"oracle demonstration: {demo_rate:8.2f} transitions/s ({collect_s / args.days:.1f} s "
        f"a day)   ratio to null SAC {demo_rate / ref:.4f}"
    )
    print(f"behaviour cloning   : {bc_rate:8.1f} updates/s (batch 256)   ratio {bc_rate / ref:.2f}")


if __name__ == "__main__":
    main()
