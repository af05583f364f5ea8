"""Controllers side by side: paper rows, error rows, saved files, and the `compare` command."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner
from hypothesis import given
from hypothesis import strategies as st

from v2gctl import comparison as cmp
from v2gctl import simulation
from v2gctl.cli import main
from v2gctl.controllers.base import Controller, Observation
from v2gctl.errors import ConfigError
from v2gctl.simulation import Scenario

PAPER_MILD = Scenario(profile="mild", hubs=("890",), ev_constraints=False)


class Broken(Controller):
    """A plugin that fails mid-day: the comparison must record it and go on."""

    def act(self, observation: Observation) -> np.ndarray:
        raise RuntimeError("broken on purpose")


@pytest.fixture(scope="module")
def mild() -> cmp.Comparison:
    names = ["none", "droop", "test_comparison:Broken"]
    return cmp.run_comparison(PAPER_MILD, names, ev_settings=(False,))


def test_baseline_reproduces_the_papers_row(mild: cmp.Comparison) -> None:
    base = mild.rows[0]
    assert (base.controller, base.ev_constraints, base.label) == ("none", False, "Baseline (no EV)")
    assert base.paper is not None and base.paper.row == "Baseline" and base.paper.table == "I"
    assert base.difference["violation_hours"] == 0
    for key in ("mean", "min", "max"):
        assert abs(base.difference[key]) <= 1e-3
        assert base.difference[key] == pytest.approx(
            base.summary[key] - getattr(base.paper, key), abs=5e-5
        )


def test_droop_lifts_the_feeder_above_the_baseline(mild: cmp.Comparison) -> None:
    base, droop = mild.rows[0].summary, mild.rows[1].summary
    assert mild.rows[1].paper.row == "Droop (no EV)"
    assert droop["mean"] > base["mean"] and droop["min"] > base["min"]
    assert droop["violation_hours"] < base["violation_hours"]
    assert droop["energy_discharged_kwh"] > 0 == base["energy_discharged_kwh"]


def test_a_failing_plugin_is_an_error_row(mild: cmp.Comparison) -> None:
    broken = mild.rows[2]
    assert not broken.ok and broken.summary is None and broken.difference is None
    assert "broken on purpose" in broken.error
    assert all(r.ok for r in mild.rows[:2])


def test_unbuildable_fleet_gives_error_rows_not_a_crash(monkeypatch: pytest.MonkeyPatch) -> None:
    def no_fleet(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise ImportError("No module named 'v2gctl.fleet'")

    monkeypatch.setattr(simulation, "make_supply", no_fleet)
    with pytest.raises(ImportError):
        cmp.run_comparison(PAPER_MILD, ["none"], ev_settings=(True, False))
    # The no-EV half cannot be built either here; with only the EV half failing it is recorded:
    monkeypatch.undo()
    original = simulation.make_supply

    def fleet_missing(hubs, fleet, **kwargs):  # type: ignore[no-untyped-def]
        if fleet is not None:
            raise ImportError("No module named 'v2gctl.fleet'")
        return original(hubs, fleet, **kwargs)

    monkeypatch.setattr(simulation, "make_supply", fleet_missing)
    result = cmp.run_comparison(PAPER_MILD, ["none", "droop"])
    assert [(r.controller, r.ev_constraints, r.ok) for r in result.rows] == [
        ("none", False, True),
        ("droop", False, True),
        ("none", True, False),
        ("droop", True, False),
    ]
    assert "fleet model" in result.rows[2].error and result.notes == [result.rows[2].error]
    assert result.rows[3].paper.row == "Droop (EV-constr.)"


def test_a_misspelt_controller_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="did you mean 'droop'"):
        cmp.run_comparison(PAPER_MILD, ["none", "dorop"], ev_settings=(False,))
    with pytest.raises(ConfigError, match="names no controller"):
        cmp.parse_controllers(" , ")


def test_saved_comparison_reads_back(mild: cmp.Comparison, tmp_path: Path) -> None:
    path = cmp.save_comparison(mild, tmp_path)
    data, runs = cmp.read_comparison(tmp_path)
    assert path.name == "compare.json" and data["paper_scenario"] is True
    assert [r["controller"] for r in data["rows"]] == ["none", "droop", "test_comparison:Broken"]
    assert [run.row["controller"] for run in runs] == ["none", "droop"]
    for run in runs:
        assert len(run.hourly) == 24 and run.voltages.shape[0] == 24
        assert (tmp_path / f"{run.row['prefix']}summary.json").is_file()
        means = run.voltages.to_numpy().mean(axis=1)
        assert means.mean() == pytest.approx(run.row["summary"]["mean"], abs=1e-6)
    with pytest.raises(ConfigError, match=r"compare\.json"):
        cmp.read_comparison(tmp_path / "nothing")


def test_flat_frame_has_ours_paper_and_difference(mild: cmp.Comparison) -> None:
    frame = cmp.comparison_frame(mild)
    assert list(frame["controller"]) == ["none", "droop", "test_comparison:Broken"]
    ok = frame.iloc[:2]
    assert np.allclose(ok["mean"] - ok["paper_mean"], ok["diff_mean"], atol=1e-4)
    assert frame.loc[2, "error"] and pd.isna(frame.loc[2, "mean"])


@given(st.lists(st.sampled_from(["none", "sac", "droop", "droop-coord", "zeta", "alpha"])))
def test_controller_order_is_the_papers(names: list[str]) -> None:
    ordered = cmp.order_controllers(names)
    assert sorted(ordered) == sorted(set(names))
    rank = [cmp.PAPER_ORDER.index(n.split("-")[0]) if n.split("-")[0] in cmp.PAPER_ORDER else 9
            for n in ordered]  # fmt: skip
    assert rank == sorted(rank)


def _cli(*args: str) -> tuple[int, str]:
    result = CliRunner().invoke(main, ["compare", *args])
    return result.exit_code, result.stdout


def test_cli_json_rows_carry_simulates_summary_keys(tmp_path: Path) -> None:
    code, out = _cli(
        "--controllers", "none,droop", "--format", "json", "--output", str(tmp_path / "c")
    )
    assert code == 0, out
    rows = json.loads(out)
    assert [(r["controller"], r["ev_constraints"]) for r in rows][:2] == [
        ("none", False),
        ("droop", False),
    ]
    sim = CliRunner().invoke(
        main,
        ["simulate", "--no-ev-constraints", "--format", "json", "--output", str(tmp_path / "s")],
    )
    assert set(rows[0]["summary"]) == set(json.loads(sim.stdout)["summary"])
    assert rows[0]["summary"]["mean"] == json.loads(sim.stdout)["summary"]["mean"]
    assert (tmp_path / "c" / "compare.json").is_file()
    assert (tmp_path / "c" / "droop-noev-voltages.csv").is_file()


def test_cli_table_csv_and_fail_on_violation(tmp_path: Path) -> None:
    code, out = _cli("--controllers", "none,droop", "--output", str(tmp_path / "t"))
    assert code == 0 and "Droop (no EV)" in out and "paper, Table I" in out
    code, out = _cli("--controllers", "none,droop", "--format", "csv", "--force",
                     "--output", str(tmp_path / "t"), "--fail-on-violation")  # fmt: skip
    assert code == 1  # the single-hub droop leaves violation hours under mild load
    frame = pd.read_csv(pd.io.common.StringIO(out))
    assert {"controller", "ev_constraints", "mean", "paper_mean", "diff_mean"} <= set(frame)
    code, _ = _cli("--controllers", "none", "--output", str(tmp_path / "t"))
    assert code == 2  # a non-empty folder without --force
    code, _ = _cli("--controllers", "none", "--ev-constraints", "--output", str(tmp_path / "x"))
    assert code == 2  # compare runs both settings: the option does not exist


def test_gap_notes_never_print_negative_zero_and_call_the_oracle_best_possible() -> None:
    rows = [
        cmp.ComparisonRow("droop", False, {"violation_hours": 7, "min": 0.930999998}),
        cmp.ComparisonRow("oracle", False, {"violation_hours": 7, "min": 0.931}),
    ]
    (note,) = cmp.reference_gaps(rows)
    assert "Min +0.0000 pu" in note and "-0.0000" not in note
    assert "best possible: 7 h" in note and "upper bound" not in note


def test_notes_are_not_wrapped_when_piped(capsys: pytest.CaptureFixture[str]) -> None:
    from v2gctl.comparison_table import print_comparison

    note = "a note long enough to pass eighty columns, " * 3 + "the end"
    comparison = cmp.Comparison(PAPER_MILD, [], [note])
    print_comparison(comparison, Path("runs/a-folder-whose-name-is-long-too"))
    lines = capsys.readouterr().out.splitlines()
    assert f"note: {note}" in lines  # one line, not cut mid-phrase at 80 columns
