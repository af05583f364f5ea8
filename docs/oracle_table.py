"""The table in docs/oracle.md: every controller on the shipped scenarios (from the repo root)."""

from __future__ import annotations

from v2gctl.simulation import DaySimulator, Scenario

HUB_SETS = {"890": ("890",), "890,844,832,830,860": ("890", "844", "832", "830", "860")}
RUNS = [("none", {}), ("droop", {}), ("droop-coord", {}), ("sac", {})]
RUNS += [("oracle", {"objective": "hours"}), ("oracle", {})]


def main() -> None:
    print("| hubs | profile | EV | controller | mean | min | max | viol. h | energy kWh |")
    print("|---|---|---|---|---|---|---|---|---|")
    for key, hubs in HUB_SETS.items():
        for profile in ("mild", "aggressive"):
            for ev in (False, True):
                sim = DaySimulator(Scenario(hubs=hubs, profile=profile, ev_constraints=ev))
                for name, options in RUNS:
                    label = name + (" (hours)" if options else "")
                    head = f"| {key} | {profile} | {'on' if ev else 'off'} | {label} |"
                    try:
                        s = sim.run(sim.make_controller(name, options), name=name).summary
                    except Exception as exc:  # e.g. no trained SAC policy: say so, go on
                        print(f"{head} error: {str(exc).splitlines()[0][:60]} |||||")
                        continue
                    energy = s.get("energy_discharged_kwh", 0)
                    print(
                        f"{head} {s['mean']:.4f} | {s['min']:.4f} | {s['max']:.4f} | "
                        f"{s['violation_hours']} | {energy:.0f} |",
                        flush=True,
                    )


if __name__ == "__main__":
    main()
