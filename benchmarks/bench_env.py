"""Cost of a Gymnasium env step against the two-solve floor, of a reset, and RSS over resets.

Run: ``python benchmarks/bench_env.py [--hubs 890] [--steps 3000] [--resets 300]``. In this one
process, interleaved in blocks:

* the **floor**: a bare OpenDSS context with the same hub generators doing what each of the
  env's steps did, through the direct API: set its λ and idle the hubs, solve, check
  convergence, read every node voltage (the observation), set its setpoints, solve, check, read
  (the reward's voltages);
* the **env step**: ``VoltageRegulationEnv.step`` with random actions, its 100-step episodes'
  resets included, as in training (target: <= 1.3x the floor);
* a **reset** against a step (target: <= 10 steps), and the growth of the process's resident
  memory over ``--resets`` resets after a warm-up (target: < 20 MB; a context per compile grew
  it by ~2 MB per reset).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import opendssdirect
from _floor import compile_bare
from _timing import clock, typical

from v2gctl.hubs import parse_hub_buses
from v2gctl.resources import resolve_feeder
from v2gctl.rl.env import VoltageRegulationEnv

TARGET_STEP, TARGET_RESET_STEPS, TARGET_RSS_MB = 1.3, 10.0, 20.0


def rss_mb() -> float:
    """Resident set size of this process (Linux ``/proc``), in MB."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS in /proc/self/status")


def bare_context(buses: tuple[str, ...]):
    """A context with the feeder and the hubs as the engine builds them (regulators off)."""
    dss = opendssdirect.NewContext()
    dss.Basic.AllowChangeDir(False)
    return compile_bare(dss, resolve_feeder("ieee34"), buses)


def floor_steps(dss, steps: list[tuple[float, list[float], list[float]]]) -> None:
    """The floor of the env's own steps (λ, P and Q setpoints): two direct-API solves and
    reads each. The same sequence, not fresh draws: a few hard steps (high λ, deep absorption)
    take tens of iterations, so two random sequences differ by 20 % in solver work alone."""
    gens, solution, circuit = dss.Generators, dss.Solution, dss.Circuit
    for lam, p_kw, q_kvar in steps:
        solution.LoadMult(lam)
        for i in range(len(p_kw)):
            gens.Idx(i + 1)
            gens.kW(0.0)
            gens.kvar(0.0)
        solution.Solve()
        solution.Converged()
        np.asarray(circuit.AllBusMagPu())
        for i, (p, q) in enumerate(zip(p_kw, q_kvar, strict=True)):
            gens.Idx(i + 1)
            gens.kW(p)
            gens.kvar(q)
        solution.Solve()
        solution.Converged()
        np.asarray(circuit.AllBusMagPu())


def env_steps(env: VoltageRegulationEnv, actions: np.ndarray) -> list:
    """Step the env (resetting at the end of an episode); the (λ, P, Q) of every step."""
    done = []
    for action in actions:
        *_, truncated, info = env.step(action)
        done.append(
            (info["load_multiplier"], info["p_set_kw"].tolist(), info["q_set_kvar"].tolist())
        )
        if truncated:
            env.reset()
    return done


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hubs", default="890")
    parser.add_argument("--steps", type=int, default=3000, help="steps per side, in blocks")
    parser.add_argument("--resets", type=int, default=300)
    args = parser.parse_args()
    buses = parse_hub_buses(args.hubs)
    env = VoltageRegulationEnv(hubs=buses)
    env.reset(seed=0)
    dss = bare_context(buses)
    rng = np.random.default_rng(0)
    block = 200
    floor_t, env_t = [], []
    for _ in range(max(1, args.steps // block)):
        actions = rng.uniform(-1, 1, (block, 2 * len(buses))).astype(np.float32)
        t0 = clock()
        steps = env_steps(env, actions)
        t1 = clock()
        floor_steps(dss, steps)
        t2 = clock()
        env_t.append((t1 - t0) / block)
        floor_t.append((t2 - t1) / block)
    floor, step = typical(floor_t), typical(env_t)

    for _ in range(20):  # warm-up: first allocations, caches
        env.reset()
        env.step(env.action_space.sample())
    before = rss_mb()
    reset_t = []
    for _ in range(args.resets):
        t0 = clock()
        env.reset()
        reset_t.append(clock() - t0)
        env.step(env.action_space.sample())
    growth = rss_mb() - before
    reset = typical(reset_t)

    print(
        f"hubs {','.join(buses)}: {args.steps} steps a side in blocks of {block}, median CPU times"
    )
    print(f"floor (two direct-API solves and reads): {floor * 1e3:.4f} ms/step")
    print(f"env step, resets included:               {step * 1e3:.4f} ms/step")
    print(f"ratio: {step / floor:.2f}x (target <= {TARGET_STEP}x)")
    steps = reset / step
    print(f"reset: {reset * 1e3:.4f} ms = {steps:.2f} steps (target <= {TARGET_RESET_STEPS})")
    print(
        f"RSS over {args.resets} resets: {before:.1f} -> {before + growth:.1f} MB, "
        f"growth {growth:.1f} MB (target < {TARGET_RSS_MB} MB)"
    )


if __name__ == "__main__":
    main()
