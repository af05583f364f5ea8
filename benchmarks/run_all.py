"""Run every benchmark on this machine and write the table the README links to.

Run: ``python benchmarks/run_all.py [--output docs/benchmarks.md] [--only NAME ...]
[--runs 3]``. Each benchmark runs ``--runs`` times as its own process; every line that names
a ratio or a target (each benchmark prints its ratio and its target) is collected, and the
file lists per benchmark the range of each figure over the runs, the machine (CPU, cores,
load average before and after) and the library versions. No figure in it is typed by hand:
rerun this script on the machine whose numbers you want. With ``--only`` into an existing
file, only the named sections are replaced (each says when and under what load it was
measured); the others are kept as they were.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import platform
import re
import subprocess
import sys
import time
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

HERE = Path(__file__).resolve().parent
DEFAULT_OUTPUT = HERE.parent / "docs" / "benchmarks.md"
FIVE = "890,844,832,830,860"

#: name -> (what it measures, arguments of the script).
BENCHMARKS: dict[str, tuple[str, list[str]]] = {
    "hour": ("a simulated hour vs a bare solve-and-read (hub 890)", ["bench_hour.py"]),
    "hour-five": ("the same, five hubs", ["bench_hour.py", "--hubs", FIVE]),
    "fleet": ("a day with the EV fleet vs without (hub 890)", ["bench_fleet.py"]),
    "fleet-five": (
        "the same, five hubs",
        ["bench_fleet.py", "--hubs", FIVE, "--controller", "none"],
    ),
    "env": ("an env step vs the two-solve floor; reset; RSS (hub 890)", ["bench_env.py"]),
    "env-five": ("the same, five hubs", ["bench_env.py", "--hubs", FIVE]),
    "process": ("whole processes: simulate sac vs droop, compare", ["bench_process.py"]),
    "csv": ("writing result tables: the row-at-a-time writer vs pandas", ["bench_csv.py"]),
    "oracle": ("a five-hub oracle day vs a none day", ["bench_oracle.py"]),
    "mpc": ("a five-hub mpc day vs an oracle day (load noise 0.05)", ["bench_mpc.py"]),
    "big-feeder": (
        "an IEEE 8500 day (20 hubs, no EV) vs its bare floor; peak RSS; RSS over repeats",
        ["bench_big_feeder.py"],
    ),
    "sweep": ("sweep throughput, 2 workers vs 1", ["bench_sweep.py"]),
    "training": ("SAC training steps/s on the feeder env vs a null env", ["bench_training.py"]),
    "day-training": (
        "fleet-day training: SAC on the day env, oracle demonstrations, behaviour cloning, "
        "each vs SAC on a null env (five hubs)",
        ["bench_day_training.py", "--steps", "300"],
    ),
}
_NUMBER = re.compile(r"-?\d+(?:\.\d+)?")


def machine() -> list[str]:
    """What the figures were measured on."""
    cpu = platform.processor() or "unknown CPU"
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        names = [ln.split(":", 1)[1].strip() for ln in cpuinfo.read_text().splitlines()
                 if ln.startswith("model name")]  # fmt: skip
        cpu = names[0] if names else cpu
    libs = []
    for dist in (
        "v2gctl",
        "opendssdirect.py",
        "dss-python",
        "numpy",
        "pandas",
        "scipy",
        "highspy",
        "torch",
    ):
        with contextlib.suppress(PackageNotFoundError):
            libs.append(f"{dist} {version(dist)}")
    return [
        f"- machine: {cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}",
        f"- Python {platform.python_version()}; {', '.join(libs)}",
    ]


def run(script_args: list[str]) -> list[str]:
    """The lines of one run of a benchmark that name a target or a ratio (its results)."""
    done = subprocess.run(
        [sys.executable, str(HERE / script_args[0]), *script_args[1:]],
        capture_output=True,
        text=True,
        cwd=HERE.parent,
    )
    if done.returncode != 0:
        tail = (done.stderr or done.stdout).strip().splitlines()[-1:]
        return [f"FAILED (exit {done.returncode}): {' '.join(tail)}"]
    return [ln.strip() for ln in done.stdout.splitlines() if "target" in ln or "ratio" in ln]


def merge(runs: list[list[str]]) -> list[str]:
    """One line per result line: its numbers as ``low-high`` over the runs where they vary."""
    merged = []
    for lines in zip(*runs, strict=False):
        shapes = {" ".join(_NUMBER.sub("#", ln).split()) for ln in lines}  # padding aside
        if len(shapes) != 1:  # a line that changed shape (a failure): list every run
            merged.extend(lines)
            continue
        columns = zip(*(_NUMBER.findall(ln) for ln in lines), strict=True)
        parts = iter(_NUMBER.split(lines[0]))
        text = next(parts)
        for values, rest in zip(columns, parts, strict=True):
            low, high = min(values, key=float), max(values, key=float)
            text += low if float(low) == float(high) else f"{low}-{high}"
            text += rest
        merged.append(text)
    return merged


def _replace_sections(text: str, sections: list[list[str]]) -> str:
    """``text`` with each of ``sections`` in place of the one under the same heading
    (appended where there is none)."""
    lines = [*text.rstrip("\n").split("\n"), ""]
    for section in sections:
        head = section[0].split(":", 1)[0] + ":"
        start = next((i for i, ln in enumerate(lines) if ln.startswith(head)), None)
        if start is None:
            lines += section
            continue
        end = next(
            (i for i in range(start + 1, len(lines)) if lines[i].startswith("### ")), len(lines)
        )
        lines[start:end] = section
    return "\n".join(lines).rstrip() + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=DEFAULT_OUTPUT)
    parser.add_argument("--only", nargs="*", choices=sorted(BENCHMARKS), default=None)
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    names = args.only or list(BENCHMARKS)
    load_before = os.getloadavg()
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    sections = []
    for name in names:
        what, script_args = BENCHMARKS[name]
        print(f"{name}: python benchmarks/{' '.join(script_args)} x{args.runs}", file=sys.stderr)
        before = os.getloadavg()
        results = merge([run(script_args) for _ in range(args.runs)])
        when = ""
        if args.only:
            load = " ".join(f"{x:.2f}" for x in before + os.getloadavg())
            when = (
                f"Measured {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} "
                f"(`--only`, {args.runs} runs; load average before, after: {load})."
            )
        sections.append(
            [
                f"### {name}: {what}",
                "",
                f"`python benchmarks/{' '.join(script_args)}`",
                "",
                *([when, ""] if when else []),
                "```",
                *results,
                "```",
                "",
            ]
        )
    if args.only and args.output.is_file():
        text = _replace_sections(args.output.read_text(encoding="utf-8"), sections)
        args.output.write_text(text, encoding="utf-8")
        print(f"updated {args.output}", file=sys.stderr)
        return
    load_after = os.getloadavg()
    header = [
        "# Benchmarks",
        "",
        "Generated by `python benchmarks/run_all.py` (do not edit: rerun it). Each benchmark",
        "times its work against a reference in the same process, interleaved, by CPU time",
        "(`benchmarks/_timing.py`: on a shared machine wall-clock medians moved 3x between runs),",
        f"and prints its ratio and target; figures are the range over {args.runs} runs.",
        "",
        f"- measured: {started}",
        *machine(),
        "- load average (1, 5, 15 min) before: "
        + " ".join(f"{x:.2f}" for x in load_before)
        + ", after: "
        + " ".join(f"{x:.2f}" for x in load_after),
        "",
    ]
    args.output.parent.mkdir(parents=True, exist_ok=True)
    lines = header + [line for section in sections for line in section]
    args.output.write_text("\n".join(lines).rstrip() + "\n", encoding="utf-8")
    print(f"wrote {args.output}", file=sys.stderr)


if __name__ == "__main__":
    main()
