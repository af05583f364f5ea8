"""Forecast error: the actual day around the nominal profile, and what sees which."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from v2gctl.cli import main
from v2gctl.errors import ConfigError
from v2gctl.profiles import load_profile
from v2gctl.simulation import DaySimulator, Scenario
from v2gctl.uncertainty import CLIP, actual_day, check_noise

MILD = load_profile("mild")


def test_no_noise_is_the_profile_itself_and_every_number_is_unchanged():
    assert actual_day(MILD, 3, 0.0, 0.0) is MILD
    plain = DaySimulator(Scenario(seed=3))
    noisy_off = DaySimulator(Scenario(seed=3, load_noise=0.0, participation_noise=0.0))
    a = plain.run(plain.make_controller("droop"))
    b = noisy_off.run(noisy_off.make_controller("droop"))
    assert a.summary == b.summary
    for key, values in a.columns.items():
        assert np.array_equal(values, b.columns[key], equal_nan=values.dtype.kind == "f"), key


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    load=st.floats(0.0, 0.99),
    part=st.floats(0.0, 0.99),
)
def test_noise_is_bounded_reproducible_and_keeps_the_window(seed, load, part):
    day = actual_day(MILD, seed, load, part)
    lam0, p0 = MILD.load_multiplier, MILD.participation
    assert (day.load_multiplier >= 0).all() and (day.load_multiplier <= 20).all()
    # The relative error never exceeds CLIP standard deviations.
    assert (np.abs(day.load_multiplier - lam0) <= CLIP * load * lam0 + 1e-12).all()
    assert ((day.participation >= 0) & (day.participation <= 1)).all()
    assert (day.participation[p0 == 0] == 0).all()  # outside the window nobody is offered
    assert np.array_equal(day.v2g_active, MILD.v2g_active)
    again = actual_day(MILD, seed, load, part)
    assert np.array_equal(day.load_multiplier, again.load_multiplier)


def test_streams_are_separate_and_sigma_only_scales_them():
    a = actual_day(MILD, 5, 0.05, 0.0)
    b = actual_day(MILD, 5, 0.10, 0.0)
    # Same draws, twice the deviation (no hour is clipped at these levels).
    assert (b.load_multiplier - MILD.load_multiplier) == pytest.approx(
        2 * (a.load_multiplier - MILD.load_multiplier)
    )
    assert np.array_equal(a.participation, MILD.participation)  # load noise leaves it alone
    c = actual_day(MILD, 5, 0.05, 0.2)
    assert np.array_equal(a.load_multiplier, c.load_multiplier)
    assert not np.array_equal(c.participation, MILD.participation)
    assert not np.array_equal(actual_day(MILD, 6, 0.05).load_multiplier, a.load_multiplier)


def test_the_simulator_runs_the_actual_day_and_controllers_see_the_forecast():
    sim = DaySimulator(Scenario(seed=2, load_noise=0.1, participation_noise=0.1))
    actual = sim.actual_day()
    assert not np.array_equal(actual.load_multiplier, sim.profile.load_multiplier)
    ctx = sim.context()
    assert ctx.profile is sim.profile  # the forecast
    assert ctx.extras["actual_day"](2) is actual  # the oracle's channel
    result = sim.run(sim.make_controller("none"))
    assert np.array_equal(result.columns["load_multiplier"], actual.load_multiplier)
    assert np.array_equal(result.columns["participation"], actual.participation)
    assert result.summary["load_noise"] == 0.1
    assert result.summary["participation_noise"] == 0.1
    # The fleet is the seed's whatever the noise: the same morning SOC.
    plain = DaySimulator(Scenario(seed=2)).run(sim.make_controller("none"))
    assert result.summary["start_mean_soc"] == plain.summary["start_mean_soc"]
    # Another seed, another actual day on a reused simulator (as a sweep worker does).
    sim.scenario = Scenario(seed=3, load_noise=0.1, participation_noise=0.1)
    assert not np.array_equal(sim.actual_day().load_multiplier, actual.load_multiplier)


@pytest.mark.parametrize("bad", [-0.1, 1.0, 1.5, float("nan"), "x", True])
def test_bad_noise_levels_are_config_errors(bad):
    with pytest.raises(ConfigError, match="in \\[0, 1\\)"):
        check_noise("load noise", bad)
    with pytest.raises(ConfigError):
        DaySimulator(Scenario(participation_noise=bad))  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "args",
    [
        ["simulate", "--load-noise", "-0.1"],
        ["simulate", "--load-noise", "1"],
        ["compare", "--participation-noise", "1.5"],
        ["sweep", "--load-noise", "2", "--controllers", "none"],
    ],
)
def test_bad_noise_on_the_command_line_is_one_line_exit_2(args, tmp_path):
    result = CliRunner().invoke(main, [*args, "--output", str(tmp_path / "o")])
    assert result.exit_code == 2, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("v2gctl: error: "), result.stderr
    assert "noise" in lines[0] and "[0, 1)" in lines[0]
    assert not (tmp_path / "o").exists()


def test_a_sweep_carries_the_noise_into_every_task_and_its_results(tmp_path):
    from v2gctl.sweep.executors import SerialExecutor
    from v2gctl.sweep.grid import SweepGrid, parse_grid, validate_grid
    from v2gctl.sweep.runner import run_sweep

    grid = parse_grid(
        {"grid": {"seeds": [0, 1]}, "scenario": {"load_noise": 0.1}}, source="grid g.toml"
    )
    validate_grid(grid)
    outcome = run_sweep(grid.tasks(), tmp_path, SerialExecutor(), grid=grid.as_dict())
    frame = outcome.frame
    assert (frame["load_noise"] == 0.1).all() and (frame["participation_noise"] == 0).all()
    # Noise draws differ by seed, so the two days differ (the fleet alone would not: none).
    assert frame["mean"].nunique() == 2
    with pytest.raises(ConfigError, match=r"scenario\.load_noise"):
        parse_grid({"scenario": {"load_noise": 1.2}}, source="grid g.toml")
    with pytest.raises(ConfigError, match="participation"):
        bad = SweepGrid(fixed={**SweepGrid().fixed, "participation_noise": -1.0})
        validate_grid(bad)
