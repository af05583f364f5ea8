"""Whole-process cost of the commands people run: ``sac`` against ``droop``, ``compare``.

Run: ``python benchmarks/bench_process.py [--rounds 3]``. Each command runs in a fresh Python
process (imports, policy loading and writing the result files included), the pairs
interleaved round by round; a process's CPU time (user + system), wall time and peak resident
memory are read from its own ``getrusage``. Targets:

* ``simulate --controller sac`` <= 1.3x ``simulate --controller droop`` (the SAC actor runs in
  numpy: no torch, no stable-baselines3 in the process);
* ``compare --profile mild`` <= 3x ``compare --profile mild --controllers none``, and its peak
  RSS <= 200 MB.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from _timing import typical

#: Run v2gctl's CLI in this process, then print its CPU, wall time and peak RSS as JSON.
PROBE = """
import json, resource, sys, time
t0 = time.perf_counter()
from v2gctl.cli import main
try:
    main(sys.argv[1:], prog_name="v2gctl")
except SystemExit as exc:
    code = exc.code or 0
else:
    code = 0
use = resource.getrusage(resource.RUSAGE_SELF)
print(json.dumps({"code": code, "cpu": use.ru_utime + use.ru_stime,
                  "wall": time.perf_counter() - t0, "rss_mb": use.ru_maxrss / 1024}),
      file=sys.stderr)
"""

PAIRS = {
    "simulate sac vs droop": (
        ["simulate", "--controller", "sac"],
        ["simulate", "--controller", "droop"],
        1.3,
    ),
    "compare mild vs --controllers none": (
        ["compare", "--profile", "mild"],
        ["compare", "--profile", "mild", "--controllers", "none"],
        3.0,
    ),
}
RSS_TARGET_MB = {"compare mild vs --controllers none": 200.0}


def measure(args: list[str]) -> dict[str, float]:
    """One fresh process running ``v2gctl ARGS --output TMP``; its rusage figures."""
    with tempfile.TemporaryDirectory() as out:
        run = subprocess.run(
            [sys.executable, "-c", PROBE, *args, "--output", str(Path(out) / "run")],
            capture_output=True,
            text=True,
        )
    figures = json.loads(run.stderr.strip().splitlines()[-1])
    if figures["code"] != 0:
        raise SystemExit(f"v2gctl {' '.join(args)} failed: {run.stderr[-500:]}")
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--only", default="", help="run only the pairs whose label has this")
    args = parser.parse_args()
    for label, (test, reference, target) in PAIRS.items():
        if args.only and args.only not in label:
            continue
        runs: dict[str, list[dict[str, float]]] = {"test": [], "reference": []}
        for _ in range(args.rounds):
            runs["test"].append(measure(test))
            runs["reference"].append(measure(reference))
        cpu = {k: typical([r["cpu"] for r in v]) for k, v in runs.items()}
        wall = {k: typical([r["wall"] for r in v]) for k, v in runs.items()}
        rss = max(r["rss_mb"] for r in runs["test"])
        print(
            f"{label}: CPU {cpu['test']:.2f} s vs {cpu['reference']:.2f} s, "
            f"wall {wall['test']:.2f} s vs {wall['reference']:.2f} s, "
            f"peak RSS {rss:.0f} MB; ratio {cpu['test'] / cpu['reference']:.2f}x CPU "
            f"(target <= {target}x)"
            + (f", RSS target <= {RSS_TARGET_MB[label]:.0f} MB" if label in RSS_TARGET_MB else "")
        )


if __name__ == "__main__":
    main()
