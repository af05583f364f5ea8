"""Shared by the benchmarks: time that a loaded, shared machine does not inflate.

On a 2-core machine shared with other jobs, wall-clock medians moved by 3x from run to run and
by 4x between a short and a long piece of work in the same run (a long one is more often
descheduled). The benchmarks therefore time work by this thread's CPU time, which counts only
the time the work ran (OpenDSS solves in the calling thread), and take the median of many
interleaved repetitions. Process benchmarks report the children's CPU time the same way.
"""

from __future__ import annotations

import statistics
import time

#: This thread's CPU time in seconds (the time it ran, not the time it waited for a core).
clock = time.thread_time


def typical(samples: list[float]) -> float:
    """The median of repeated measurements of the same work."""
    return statistics.median(samples)
