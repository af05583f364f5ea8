"""Sweep throughput: 2 local worker processes against 1, on the same tasks, in one run.

Run: ``python benchmarks/bench_sweep.py [--seeds 6] [--rounds 2] [--workers 2]``. Both pools
are started and warmed up first (worker start-up, imports and the first OpenDSS compile are
paid once per sweep, not per task), then timed in alternating rounds on the same task list;
the best round of each is kept and the throughput ratio printed (target on a 2-core machine:
>= 1.7x). Other processes on the machine take cores from the workers and lower the ratio, so
the load average is printed, and so is the same ratio for a pure-Python busy loop in the same
kind of pools: the most any parallel work could gain on this machine right now.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor

from v2gctl.sweep.executors import LocalExecutor
from v2gctl.sweep.grid import SweepGrid


def timed(executor: LocalExecutor, tasks: list) -> tuple[float, dict[str, dict]]:
    records: dict[str, dict] = {}
    start = time.perf_counter()
    executor.run(tasks, lambda rec: records.__setitem__(rec["task_id"], rec))
    return time.perf_counter() - start, records


def burn(n: int) -> int:
    total = 0
    for i in range(n):
        total += i * i
    return total


def capacity(workers: int, jobs: int = 8, n: int = 2_000_000) -> float:
    """Throughput ratio of ``workers`` processes over 1 on a pure-CPU loop."""
    seconds = {}
    for w in (1, workers):
        with ProcessPoolExecutor(w, mp_context=multiprocessing.get_context("spawn")) as pool:
            list(pool.map(burn, [1000] * w))
            start = time.perf_counter()
            list(pool.map(burn, [n] * jobs))
            seconds[w] = time.perf_counter() - start
    return seconds[1] / seconds[workers]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=6, help="seeds per scenario")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    grid = SweepGrid(
        profiles=("mild", "aggressive"),
        hubs=(("890",), ("890", "844", "832", "830", "860")),
        controllers=("none", "droop"),
        ev_constraints=(True,),
        seeds=tuple(range(args.seeds)),
    )
    tasks = grid.tasks()
    warm = [t for t in tasks if t.scenario.seed == 0]
    print(f"{len(tasks)} tasks (ev on, 2 profiles x 2 hub sets x none/droop x {args.seeds} seeds)")
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    best = {1: float("inf"), args.workers: float("inf")}
    with LocalExecutor(1) as one, LocalExecutor(args.workers) as many:
        pools = {1: one, args.workers: many}
        for pool in pools.values():
            pool.run(warm * pool.workers, lambda rec: None)
        reference: dict[str, dict] | None = None
        for _ in range(args.rounds):
            for n, pool in pools.items():
                seconds, records = timed(pool, tasks)
                best[n] = min(best[n], seconds)
                summaries = {k: (r["status"], r["summary"]) for k, r in records.items()}
                assert reference is None or summaries == reference, "executors disagree"
                reference = summaries
    print(f"load average after:  {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    for n, seconds in best.items():
        print(f"{n} worker(s): {seconds:.2f} s, {len(tasks) / seconds:.1f} tasks/s")
    ratio = best[1] / best[args.workers]
    print(f"throughput {args.workers} workers / 1 worker: {ratio:.2f}x (target >= 1.7x)")
    spare = capacity(args.workers)
    print(f"same ratio for a busy loop (the machine's spare capacity): {spare:.2f}x")
    print(f"sweep ratio / busy-loop ratio: {ratio / spare:.2f} (1.0: the sweep scales as well)")


if __name__ == "__main__":
    main()
