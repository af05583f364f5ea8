"""docs/fleet-aware.md and docs/fleet-aware.png: every controller on the four EV rows under
forecast error, through the sweep machinery (resumable: rerun to finish or extend a sweep).

Run from the repo root::

    python docs/fleet_aware_table.py --seeds 0-19 --noise 0,0.05,0.1 --workers 2

Each task is one day (:class:`v2gctl.sweep.tasks.SweepTask`); the finished ones are kept in
``--folder`` (``tasks.jsonl``), so a second run only adds what is missing. ``--curve-noise``
is the noise level of the figure and of the ``hour_kwh`` curve of ``mpc``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
from pathlib import Path

from v2gctl.simulation import Scenario
from v2gctl.sweep.executors import make_executor
from v2gctl.sweep.grid import parse_seeds
from v2gctl.sweep.results import confidence_half_width, load_sweep
from v2gctl.sweep.runner import run_sweep
from v2gctl.sweep.tasks import SweepTask

FIVE = ("890", "844", "832", "830", "860")
ROWS = [(("890",), "mild"), (("890",), "aggressive"), (FIVE, "mild"), (FIVE, "aggressive")]
#: (label, controller, options), run on every row (``sac policy=day``: each hub set's day policy).
CONTROLLERS = [
    ("none", "none", {}),
    ("droop", "droop", {}),
    ("droop-coord", "droop-coord", {}),
    ("sac", "sac", {}),
    ("sac policy=day", "sac", {"policy": "day"}),
    ("mpc", "mpc", {}),
    ("oracle", "oracle", {}),
]
DOC, FIGURE = Path("docs/fleet-aware.md"), Path("docs/fleet-aware.png")


def label(controller: str, options: dict) -> str:
    return " ".join([controller, *(f"{k}={v}" for k, v in sorted(options.items()))])


def tasks(
    seeds: dict[float, list[int]],
    noises: list[float],
    curve_noise: float,
    kwh: list[str],
    fine: list[str],
    coarse: list[str],
) -> list:
    out = []
    # Seeds outermost: a run cut short still covers every row and noise level.
    for seed in range(max(max(s) for s in seeds.values()) + 1):
        for hubs, profile in ROWS:
            for noise in noises:
                if seed not in seeds[noise]:
                    continue
                runs = [(c, o) for _, c, o in CONTROLLERS]
                if noise == curve_noise:
                    more = kwh + (fine if len(hubs) == 1 else coarse)
                    runs += [("mpc", {"hour_kwh": k}) for k in more]
                scenario = Scenario(hubs=hubs, profile=profile, seed=seed, load_noise=noise)
                out += [SweepTask(scenario, c, tuple(sorted(o.items()))) for c, o in runs]
    return out


def stats(values: list[float]) -> tuple[float, float]:
    mean = sum(values) / len(values)
    return mean, confidence_half_width(values) if len(values) > 1 else math.nan


def collect(folder: Path, seeds: dict[float, list[int]]) -> dict:
    """(hubs, profile, noise, label) -> metric -> list over the asked seeds (the folder may
    hold more: a sweep extended with other seeds is not reported unasked)."""
    frame = load_sweep(folder)
    frame = frame[frame["status"] == "ok"]
    out: dict = {}
    for _, r in frame.iterrows():
        if int(r["seed"]) not in seeds.get(float(r["load_noise"]), ()):
            continue
        opts = json.loads(r["options"]) if r["options"] else {}
        key = (r["hubs"], r["profile"], float(r["load_noise"]), label(r["controller"], opts))
        cell = out.setdefault(key, {})
        for m in ("violation_hours", "min", "energy_discharged_kwh", "end_mean_soc", "seed"):
            cell.setdefault(m, []).append(float(r[m]))
    return out


def fmt(values: list[float], digits: int) -> str:
    mean, half = stats(values)
    return f"{mean:.{digits}f}" + ("" if math.isnan(half) else f" ± {half:.{digits}f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0-19")
    parser.add_argument("--noise", default="0,0.05,0.1")
    parser.add_argument(
        "--seeds-for",
        action="append",
        default=[],
        metavar="NOISE=SEEDS",
        help="Other seeds at one noise level, e.g. 0.1=0-2 (CPU-bound runs).",
    )
    parser.add_argument("--curve-noise", type=float, default=0.05)
    parser.add_argument("--hour-kwh", default="300,1000")
    parser.add_argument(
        "--fine-kwh",
        default="450,600",
        help="More hour_kwh values on the one-hub rows (an hour there costs 300-450 kWh).",
    )
    parser.add_argument(
        "--coarse-kwh",
        default="2000,3000",
        help="More hour_kwh values on the five-hub rows (an hour there costs 1-3 MWh).",
    )
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--folder", default="v2gctl-runs/fleet-aware")
    parser.add_argument("--report-only", action="store_true", help="Write the doc from the folder.")
    args = parser.parse_args()
    noises = [float(x) for x in args.noise.split(",")]
    seeds = {noise: list(parse_seeds("--seeds", args.seeds)) for noise in noises}
    for item in args.seeds_for:
        noise, _, given = item.partition("=")
        seeds[float(noise)] = list(parse_seeds("--seeds-for", given))
    kwh = args.hour_kwh.split(",")
    fine = [k for k in args.fine_kwh.split(",") if k]
    coarse = [k for k in args.coarse_kwh.split(",") if k]
    folder = Path(args.folder)
    if not args.report_only:
        folder.mkdir(parents=True, exist_ok=True)
        todo = tasks(seeds, noises, args.curve_noise, kwh, fine, coarse)
        runner = make_executor("local", args.workers)
        with runner if hasattr(runner, "__enter__") else contextlib.nullcontext(runner):
            run_sweep(todo, folder, runner)
    curve = sorted(kwh + fine + coarse, key=float)
    wanted = {label(c, o) for _, c, o in CONTROLLERS} | {f"mpc hour_kwh={k}" for k in curve}
    data = {k: v for k, v in collect(folder, seeds).items() if k[3] in wanted and k[2] in noises}
    write_doc(data, args, seeds, noises, curve)


def _rank(order: list[str], name: str) -> tuple[int, float]:
    """Controllers in the table's order, then mpc's hour_kwh values by their number."""
    if name in order:
        return order.index(name), 0.0
    return len(order), float(name.rpartition("=")[2])


def _seed_counts(data: dict, noise: float) -> str:
    counts = {len(v["seed"]) for k, v in data.items() if k[2] == noise}
    return ", ".join(str(c) for c in sorted(counts))


def write_doc(data: dict, args: argparse.Namespace, seeds: list, noises: list, kwh: list) -> None:
    lines = [
        "# Fleet-aware control under EV constraints and forecast error",
        "",
        "Generated by `python docs/fleet_aware_table.py "
        f"--seeds {args.seeds} --noise {args.noise} --curve-noise {args.curve_noise} "
        f"--hour-kwh {args.hour_kwh} --fine-kwh {args.fine_kwh} --coarse-kwh {args.coarse_kwh}"
        + "".join(f" --seeds-for {x}" for x in args.seeds_for)
        + "` (do not edit by hand). EV constraints on, the default "
        "fleet, fleet seeds as listed; `--load-noise` σ draws the actual hourly λ as "
        "nominal·max(0, 1 + σ·ε), ε standard normal clipped to ±3 (`v2gctl/uncertainty.py`). "
        "Every controller but the oracle sees only the nominal profile (the forecast); the "
        "oracle plans the actual day and the fleet's seed: it is a bound, not a controller.",
        "",
        "`mpc` (`v2gctl/controllers/mpc.py`) re-plans the rest of the day every hour with the "
        "oracle's planner (`v2gctl/optimal/plan.py`) on the forecast and a stand-in fleet it "
        "tracks from the observed fleet views and its own setpoints "
        "(`v2gctl/optimal/forecast.py`), applies the first hour, "
        "and may charge in hours that are in the band anyway; `hour_kwh=K` prices a violation "
        "hour at K kWh of battery energy. Each section's heading counts its seeds; the sweep "
        "folder (`--folder`) keeps every finished day, so a rerun with more seeds only adds "
        "the missing days, and the table reports exactly the seeds asked for.",
        "",
        "Cells: mean ± 95 % confidence half-width over the seeds (Student t). Viol. h: hours "
        "with the feeder mean below 0.95 pu; Min: the lowest hourly feeder mean (pu); kWh: "
        "battery energy discharged; SOC: the fleet's mean SOC at the end of the day.",
        "",
    ]
    for noise in noises:
        lines += [f"## Load noise {noise:g} (seeds per cell: {_seed_counts(data, noise)})", ""]
        lines += ["| hubs | profile | controller | viol. h | Min | kWh | end SOC |"]
        lines += ["|---|---|---|---|---|---|---|"]
        for hubs, profile in ROWS:
            key_hubs = ",".join(hubs)
            names = [k[3] for k in data if k[:3] == (key_hubs, profile, noise)]
            order = [label(c, o) for _, c, o in CONTROLLERS]
            for name in sorted(names, key=lambda n: _rank(order, n)):
                c = data[(key_hubs, profile, noise, name)]
                lines.append(
                    f"| {'five' if len(hubs) > 1 else key_hubs} | {profile} | {name} | "
                    f"{fmt(c['violation_hours'], 2)} | {fmt(c['min'], 4)} | "
                    f"{fmt(c['energy_discharged_kwh'], 0)} | {fmt(c['end_mean_soc'], 3)} |"
                )
        lines.append("")
    lines += checks(data, noises, args.curve_noise, kwh)
    lines += ["", f"![violation hours against battery energy]({FIGURE.name})", ""]
    DOC.write_text("\n".join(lines), encoding="utf-8")
    figure(data, args.curve_noise, kwh)
    print(f"wrote {DOC} and {FIGURE}")


def _mean(data: dict, key: tuple, metric: str) -> float:
    return stats(data[key][metric])[0] if key in data else math.nan


def checks(data: dict, noises: list, curve_noise: float, kwh: list) -> list[str]:
    """The issue's done-when comparisons, measured on this table."""
    out = ["## Checks (issue #13)", ""]
    for hubs, profile in ROWS:
        h = ",".join(hubs)
        name = f"{'five hubs' if len(hubs) > 1 else h}, {profile}"
        for noise in noises:
            mpc = _mean(data, (h, profile, noise, "mpc"), "violation_hours")
            droop = _mean(data, (h, profile, noise, "droop"), "violation_hours")
            oracle = _mean(data, (h, profile, noise, "oracle"), "violation_hours")
            slack = 0.5 if noise == 0 else 1.0
            ok = mpc <= droop and mpc <= oracle + slack
            out.append(
                f"- {name}, noise {noise:g}: mpc {mpc:.2f} h, droop {droop:.2f} h, oracle "
                f"{oracle:.2f} h: mpc ≤ droop and ≤ oracle + {slack:g}: "
                f"{'met' if ok else 'NOT met'}"
            )
        worse = 0
        for noise in noises:
            ora, mpc_ = (data.get((h, profile, noise, n)) for n in ("oracle", "mpc"))
            if ora and mpc_:
                by_seed = dict(zip(mpc_["seed"], mpc_["violation_hours"], strict=True))
                pairs = zip(ora["seed"], ora["violation_hours"], strict=True)
                worse += sum(1 for s, v in pairs if s in by_seed and v > by_seed[s])
        out.append(
            f"- {name}: days (seed and noise) where the oracle has more violation hours than "
            f"mpc: {worse}"
        )
        d_h = _mean(data, (h, profile, curve_noise, "droop"), "violation_hours")
        d_e = _mean(data, (h, profile, curve_noise, "droop"), "energy_discharged_kwh")
        found = []
        for k in ["", *kwh]:
            lab = "mpc" + (f" hour_kwh={k}" if k else "")
            m_h = _mean(data, (h, profile, curve_noise, lab), "violation_hours")
            m_e = _mean(data, (h, profile, curve_noise, lab), "energy_discharged_kwh")
            if m_h <= d_h and m_e <= 0.8 * d_e:
                found.append(f"{lab} ({m_h:.2f} h, {m_e / d_e:.2f}× droop's kWh)")
        out.append(
            f"- {name}, noise {curve_noise:g}, ≤ droop's hours at ≤ 0.8× droop's energy: "
            + ("; ".join(found) if found else "NOT met")
        )
    return out


def figure(data: dict, noise: float, kwh: list) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 8))
    for ax, (hubs, profile) in zip(axes.flat, ROWS, strict=True):
        h = ",".join(hubs)
        for name, c, o in CONTROLLERS:
            key = (h, profile, noise, label(c, o))
            if key in data:
                x = _mean(data, key, "energy_discharged_kwh")
                y = _mean(data, key, "violation_hours")
                ax.plot(x, y, "o")
                ax.annotate(name, (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
        shown = [k for k in kwh if (h, profile, noise, f"mpc hour_kwh={k}") in data]
        curve = [(h, profile, noise, f"mpc hour_kwh={k}") for k in shown]
        curve = [k for k in [*curve, (h, profile, noise, "mpc")] if k in data]
        xs = [_mean(data, k, "energy_discharged_kwh") for k in curve]
        ys = [_mean(data, k, "violation_hours") for k in curve]
        ax.plot(xs, ys, "-", color="grey", label="mpc, hour_kwh " + ", ".join([*shown, "∞"]))
        ax.set_title(f"{'five hubs' if len(hubs) > 1 else h}, {profile}, load noise {noise:g}")
        ax.set_xlabel("battery energy discharged (kWh)")
        ax.set_ylabel("violation hours")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(FIGURE, dpi=110)


if __name__ == "__main__":
    main()
