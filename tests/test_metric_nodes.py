"""--metric-nodes all|primary: which nodes every figure of the summary is taken over."""

import json

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given
from hypothesis import strategies as st

from v2gctl.cli import main
from v2gctl.errors import ConfigError
from v2gctl.metrics import PRIMARY_KV, day_summary, metric_node_indices
from v2gctl.simulation import DaySimulator, Scenario


@given(st.lists(st.sampled_from([0.208, 0.48, 4.16, 12.47, 69.0]), min_size=1, max_size=40))
def test_primary_keeps_exactly_the_nodes_at_or_above_1_kv(kv):
    kv = np.array(kv)
    assert metric_node_indices("all", kv).tolist() == list(range(kv.size))
    if (kv >= PRIMARY_KV).any():
        chosen = metric_node_indices("primary", kv)
        assert set(chosen) == set(np.flatnonzero(kv >= 1.0))
    else:
        with pytest.raises(ConfigError, match="no node of this feeder"):
            metric_node_indices("primary", kv)


def test_unknown_selection_names_the_valid_ones():
    with pytest.raises(ConfigError, match="'secondary' is not one of all, primary"):
        metric_node_indices("secondary", [12.47])


def test_primary_summary_leaves_out_low_voltage_nodes():
    v = np.array([[1.0, 0.80], [0.97, 0.90]])
    names = ("p.1", "s.1")
    primary = metric_node_indices("primary", [12.47, 0.208])
    s = day_summary(v[:, primary], [names[i] for i in primary])
    assert (s["worst_bus"], s["min"], s["violation_hours"]) == ("p", 0.97, 0)
    assert day_summary(v, names)["worst_bus"] == "s"


def test_ieee34_is_all_primary_so_both_selections_agree():
    days = {}
    for which in ("all", "primary"):
        sim = DaySimulator(Scenario(metric_nodes=which, ev_constraints=False))
        days[which] = sim.run(sim.make_controller("none"), name="none").summary
    assert days["primary"].pop("metric_nodes") == "primary"
    assert days["all"].pop("metric_nodes") == "all"
    assert days["primary"] == days["all"]


def test_cli_records_metric_nodes_and_load_scale(tmp_path):
    args = ["simulate", "--no-ev-constraints", "--metric-nodes", "primary", "--load-scale", "0.5"]
    result = CliRunner().invoke(main, [*args, "--output", str(tmp_path / "a"), "--format", "json"])
    assert result.exit_code == 0, result.output
    record = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert record["summary"]["metric_nodes"] == "primary"
    assert record["scenario"]["load_scale"] == 0.5
    lam = json.loads(result.stdout)
    hourly = (tmp_path / "a" / "hourly.csv").read_text().splitlines()
    assert hourly[15].split(",")[1] == "0.75"  # hour 14: the mild peak 1.5, halved
    assert lam["summary"]["violation_hours"] == 0


@pytest.mark.parametrize(
    "args, message",
    [
        (["--load-scale", "0"], "load scale 0.0 must be in (0, 10]"),
        (["--load-scale", "11"], "load scale 11.0 must be in (0, 10]"),
        (["--metric-nodes", "some"], "'some' is not one of 'all', 'primary'"),
        (["--hubs", "auto:29"], "auto:29 asks for more hubs than the 28"),
        (["--hubs", "auto:two"], "is not auto:N"),
    ],
)
@pytest.mark.parametrize("command", ["simulate", "compare"])
def test_bad_day_options_are_one_line_exit_2(tmp_path, command, args, message):
    base = [command, "--output", str(tmp_path / "x")]
    if command == "simulate":
        base.append("--no-ev-constraints")
    result = CliRunner().invoke(main, [*base, *args])
    assert result.exit_code == 2
    assert message in result.stderr
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    assert not (tmp_path / "x").exists()


def test_simulate_auto_prints_and_records_the_buses(tmp_path):
    out = tmp_path / "a"
    result = CliRunner().invoke(
        main, ["simulate", "--hubs", "auto:2", "--no-ev-constraints", "--output", str(out)]
    )
    assert result.exit_code == 0
    record = json.loads((out / "summary.json").read_text())
    buses = record["scenario"]["hubs"]
    assert record["scenario"]["hub_siting"] == "auto:2" and len(buses) == 2
    assert f"hubs auto:2 sited at {','.join(buses)}" in result.stderr
