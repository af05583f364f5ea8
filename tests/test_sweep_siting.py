"""`v2gctl sweep` with ``--hubs auto:N`` and ``--metric-nodes`` (issue 16).

Before, the grid refused ``auto:N`` as a bad bus name and the sweep had no metric-node choice.
"""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from v2gctl.cli import main
from v2gctl.errors import ConfigError
from v2gctl.simulation import DaySimulator, Scenario
from v2gctl.sweep import grid, results


def sweep(args):
    return CliRunner().invoke(main, ["sweep", *args], catch_exceptions=False)


def test_an_auto_hub_set_is_one_hub_set():
    sets = grid.parse_hub_sets("command line: --hubs", ["auto:3", "890", "AUTO:3"])
    assert sets == (("auto:3",), ("890",))


def test_the_sweep_sites_once_per_profile_and_load_scale(monkeypatch):
    import v2gctl.simulation as simulation

    calls = []
    real = simulation.site_hubs

    def counted(*args, **kwargs):
        calls.append(max(kwargs["load_multipliers"]))
        return real(*args, **kwargs)

    monkeypatch.setattr(simulation, "site_hubs", counted)
    the_grid = grid.with_overrides(
        grid.SweepGrid(),
        {"profiles": "mild,aggressive", "hubs": ["auto:2", "890"], "controllers": "none,droop",
         "seeds": "0-2", "load_scale": "1.0,0.5"},
        {}, {},
    )  # fmt: skip
    tasks = the_grid.tasks()
    assert sorted(calls) == sorted([1.5, 0.75, 3.0, 1.5])  # peak λ of each (profile, scale)
    sited = [t for t in tasks if t.scenario.hub_siting]
    assert len(sited) == 2 * 2 * 3 * 2  # profiles x load scales x seeds x controllers
    for task in sited:
        siting = the_grid.sitings()[task.scenario.profile, ("auto:2",), task.scenario.load_scale]
        assert task.scenario.hubs == siting.buses and task.scenario.hub_siting == "auto:2"
    the_grid.tasks()
    assert len(calls) == 4  # not sited again
    assert {r["hubs"] for r in the_grid.as_dict()["sitings"]} == {"auto:2"}


def test_a_sited_sweep_task_is_the_simulated_day_with_auto_hubs(tmp_path):
    out = tmp_path / "sweep"
    result = sweep(
        ["--hubs", "auto:3", "--hubs", "890", "--controllers", "droop", "--ev-constraints",
         "off", "--metric-nodes", "primary", "--workers", "1", "--output", str(out),
         "--format", "json"]
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    sim = DaySimulator(Scenario(hubs=("auto:3",), ev_constraints=False, metric_nodes="primary"))
    expected = sim.run(sim.make_controller("droop"), name="droop").summary
    assert f"sited at {','.join(sim.scenario.hubs)}" in result.stderr
    frame = results.load_sweep(out).set_index("hub_siting")
    row = frame.loc["auto:3"]
    assert row["hubs"] == ",".join(sim.scenario.hubs) and row["metric_nodes"] == "primary"
    for key in ("mean", "min", "max", "violation_hours", "node_min_pu"):
        assert row[key] == pytest.approx(expected[key], abs=1e-9), key
    assert frame.loc["", "hubs"] == "890"  # hubs listed by the user
    recorded = json.loads((out / results.SWEEP_FILE).read_text())
    assert recorded["scenario"]["metric_nodes"] == "primary"
    assert recorded["sitings"][0]["buses"] == list(sim.scenario.hubs)


def test_a_grid_file_takes_auto_hubs_and_metric_nodes(tmp_path):
    path = tmp_path / "grid.toml"
    path.write_text('[grid]\nhubs = ["auto:2"]\n[scenario]\nmetric_nodes = "primary"\n')
    the_grid = grid.load_grid(path)
    grid.validate_grid(the_grid)
    (task,) = the_grid.tasks()
    assert task.scenario.metric_nodes == "primary" and task.scenario.hub_siting == "auto:2"
    assert len(task.scenario.hubs) == 2
    assert the_grid.as_dict()["grid"]["hubs"] == ["auto:2"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--hubs", "auto:99"], "auto:99 asks for more hubs than the 28 three-phase primary"),
        (["--hubs", "auto:0"], "auto:N needs N >= 1"),
        (["--metric-nodes", "most"], "'most' is not one of 'all', 'primary'"),
    ],
)
def test_bad_siting_and_metric_nodes_are_one_line_errors(tmp_path, args, message):
    out = tmp_path / "sweep"
    result = sweep([*args, "--output", str(out)])
    assert result.exit_code == 2
    assert result.stderr.startswith("v2gctl: error:") and message in result.stderr
    assert "Traceback" not in result.output and not out.exists()


def test_a_grid_file_with_bad_metric_nodes_names_the_field(tmp_path):
    path = tmp_path / "grid.toml"
    path.write_text('[scenario]\nmetric_nodes = "secondary"\n')
    with pytest.raises(ConfigError, match=r"scenario.metric_nodes = 'secondary'.*all, primary"):
        grid.load_grid(path)


def test_records_written_before_these_fields_read_as_their_defaults():
    record = {"task_id": "x", "status": "ok", "controller": "none", "scenario": {"hubs": ["890"]}}
    frame = results.records_frame([record])
    assert frame.loc[0, "hub_siting"] == "" and frame.loc[0, "metric_nodes"] == "all"
