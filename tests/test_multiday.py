"""Multi-day runs: wear carries over, SOC comes back overnight, the CLI's --days."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from click.testing import CliRunner

from v2gctl.cli import main
from v2gctl.errors import ConfigError
from v2gctl.fleet import FleetConfig, FleetSupply
from v2gctl.fleet.battery import stored_kwh
from v2gctl.hubs import Hub
from v2gctl.multiday import MAX_DAYS, day_row, days_frame
from v2gctl.simulation import DaySimulator, Scenario


@pytest.fixture(scope="module")
def droop_days():
    sim = DaySimulator(Scenario())
    ctrl = sim.make_controller("droop")
    days = sim.run_days(ctrl, 4, name="droop")
    return sim, ctrl, days


def test_day_one_is_the_single_day_and_wear_accumulates(droop_days):
    sim, ctrl, days = droop_days
    assert days[0].summary == sim.run(ctrl, name="droop").summary
    assert [d.meta["day"] for d in days] == [1, 2, 3, 4]
    soh = [d.summary["end_mean_soh"] for d in days]
    assert all(a > b for a, b in itertools.pairwise(soh))
    # Every morning is the first morning again (overnight charging), and it took energy.
    assert {d.summary["start_mean_soc"] for d in days} == {days[0].summary["start_mean_soc"]}
    assert days[0].summary["overnight_charge_kwh"] == 0.0
    assert all(d.summary["overnight_charge_kwh"] > 1000 for d in days[1:])
    # Day 2 repeats day 1's hours on a slightly worn fleet: nearly the same voltages.
    assert days[1].summary["violation_hours"] == days[0].summary["violation_hours"]
    assert days[1].summary["mean"] == pytest.approx(days[0].summary["mean"], abs=2e-3)


def test_daily_soh_losses_add_up_to_the_whole_run(droop_days):
    _, _, days = droop_days
    total = sum(d.summary["soh_loss"] for d in days)
    first_soh = days[0].summary["end_mean_soh"] + days[0].summary["soh_loss"]
    assert total == pytest.approx(first_soh - days[-1].summary["end_mean_soh"], abs=1e-8)
    # The night's wear belongs to the next day: day 2 loses more than day 1 (charge cycle).
    assert days[1].summary["soh_loss"] > days[0].summary["soh_loss"]


def test_overnight_charge_restores_the_morning_soc_with_exact_energy():
    supply = FleetSupply(FleetConfig(evs_per_hub=20), (Hub("890"),), seed=5)
    morning = supply.soc.copy()
    for h in range(24):
        supply.start_hour(h, 0.6 if 6 <= h < 22 else 0.0, 1.0)
        ask = 400.0 if 8 <= h < 14 else 0.0
        supply.commit(supply.limit(np.array([ask]), np.array([0.0])), 1.0)
    evening_soc, evening_soh = supply.soc.copy(), supply.soh.copy()
    supply.next_day()
    assert np.array_equal(supply.soc, np.maximum(evening_soc, morning))
    need = stored_kwh(supply.cfg, supply.soc, evening_soh) - stored_kwh(
        supply.cfg, evening_soc, evening_soh
    )
    assert supply.summary()["overnight_charge_kwh"] == pytest.approx(need.sum(), abs=1e-6)
    assert np.all(supply.soh <= evening_soh) and np.any(supply.soh < evening_soh)
    supply.next_day(recharge=False)  # SOC may also carry over as it is
    assert supply.summary()["overnight_charge_kwh"] == 0.0


def test_without_ev_constraints_every_day_is_the_same():
    sim = DaySimulator(Scenario(ev_constraints=False))
    days = sim.run_days(sim.make_controller("droop"), 3)
    frame = days_frame([day_row(d) for d in days])
    assert len(frame) == 3 and frame["day"].tolist() == [1, 2, 3]
    assert frame.drop(columns="day").nunique().max() == 1


@pytest.mark.parametrize("bad", [0, -1, MAX_DAYS + 1, 2.5, True])
def test_run_days_refuses_bad_counts(bad):
    sim = DaySimulator(Scenario(ev_constraints=False))
    with pytest.raises(ConfigError, match="must be an integer in"):
        sim.run_days(sim.make_controller("none"), bad)


def test_cli_days_writes_a_row_per_day(tmp_path):
    out = tmp_path / "run"
    args = ["simulate", "--controller", "droop", "--days", "3", "--output", str(out)]
    result = CliRunner().invoke(main, [*args, "--format", "json"])
    assert result.exit_code == 0, result.output
    record = json.loads(result.stdout)
    assert [d["day"] for d in record["days"]] == [1, 2, 3]
    assert record["meta"]["day"] == 3  # the standard files are the last day
    lines = (out / "days.csv").read_text().splitlines()
    assert lines[0].startswith("day,mean,min,max,violation_hours") and len(lines) == 4
    saved = json.loads((out / "summary.json").read_text())
    last = {key: value for key, value in record["days"][-1].items() if key != "day"}
    assert saved["summary"] == record["summary"] == last
    table = CliRunner().invoke(main, [*args, "--force"])
    assert table.exit_code == 0 and "3 days, one fleet" in table.stdout


@pytest.mark.parametrize("bad", ["0", "3651", "two"])
def test_cli_days_bad_values_are_one_line_errors(bad):
    result = CliRunner().invoke(main, ["simulate", "--days", bad])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "--days" in lines[0]


def test_report_of_a_multi_day_folder_has_the_days_figure(tmp_path):
    out = tmp_path / "run"
    args = ["simulate", "--controller", "droop", "--days", "3", "--format", "json"]
    assert CliRunner().invoke(main, [*args, "--output", str(out)]).exit_code == 0
    result = CliRunner().invoke(main, ["report", str(out)])
    assert result.exit_code == 0, result.output
    assert (out / "figures" / "days.png").stat().st_size > 1000
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["days"]["days"] == 3 and metrics["days"]["violation_hours"] == 33
    assert metrics["days"]["last_end_mean_soh"] < metrics["days"]["first_end_mean_soh"]
    (out / "days.csv").write_text("not,a\n")
    bad = CliRunner().invoke(main, ["report", str(out), "--force"])
    assert bad.exit_code == 2 and "is not a days table" in bad.output
    assert len(bad.output.strip().splitlines()) == 1


def test_collapsed_days_share_one_warning_line(tmp_path):
    args = ["simulate", "--profile", "aggressive", "--days", "8", "--format", "csv"]
    result = CliRunner().invoke(main, [*args, "--output", str(tmp_path / "a")])
    assert result.exit_code == 0, result.output
    warnings = [line for line in result.stderr.splitlines() if "warning" in line]
    assert len(warnings) == 1
    assert warnings[0].startswith("v2gctl: warning: 8 days (day 1, day 2, day 3, …, day 7, day 8)")
    assert len(result.stdout.strip().splitlines()) == 9  # header + a row per day
