"""The paper's tables as data: transcription, lookup by scenario, and what counts as the paper's."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from v2gctl import paper
from v2gctl.hubs import PAPER_FIVE_HUBS
from v2gctl.simulation import Scenario

TEX = Path("/work/shared/paper") / paper.PAPER_FILE


def _tex_rows(label: str) -> dict[str, list[float]]:
    """Rows of a LaTeX table in the paper: row name -> 8 numbers (mild 4, aggressive 4)."""
    text = TEX.read_text(encoding="utf-8")
    start = text.index(f"\\label{{{label}}}")
    body = text[start : text.index("\\bottomrule", start)]
    body = body[body.index("\\midrule") + len("\\midrule") :]
    rows = {}
    for chunk in body.split("\\\\"):
        cells = [c.strip() for c in chunk.replace("\n", " ").split("&")]
        if len(cells) == 9:
            rows[cells[0]] = [float(c) for c in cells[1:]]
    return rows


@pytest.mark.skipif(not TEX.is_file(), reason="the paper's source is not on this machine")
@pytest.mark.parametrize("rows", [paper.TABLE_I, paper.TABLE_II])
def test_rows_match_the_papers_latex(rows: tuple[paper.PaperRow, ...]) -> None:
    published = _tex_rows(rows[0].label)
    ours = {}
    for row in rows:
        figures = [row.mean, row.min, row.max, row.violation_hours]
        ours.setdefault(row.row, [None] * 8)
        offset = 0 if row.profile == "mild" else 4
        ours[row.row][offset : offset + 4] = figures
    assert ours == published


def test_every_row_of_both_tables_is_there() -> None:
    assert len(paper.TABLE_I) == 10 and len(paper.TABLE_II) == 6
    assert {r.table for r in paper.PAPER_ROWS} == {"I", "II"}
    keys = {(r.hubs, r.profile, r.controller, r.ev_constraints) for r in paper.PAPER_ROWS}
    assert len(keys) == len(paper.PAPER_ROWS)


@pytest.mark.parametrize("row", paper.PAPER_ROWS, ids=lambda r: f"{r.table}-{r.row}-{r.profile}")
def test_published_figures_are_consistent(row: paper.PaperRow) -> None:
    assert row.min <= row.mean <= row.max
    assert 0 <= row.violation_hours <= 24
    # The hourly mean never falls below 0.95 in a day without violation hours.
    assert row.violation_hours > 0 or row.min >= 0.95
    assert row.violation_hours < 24 or row.max < 0.95


def test_lookup_by_scenario_key() -> None:
    row = paper.paper_row(("890",), "mild", "droop", False)
    assert row is not None and (row.mean, row.violation_hours) == (0.987, 6)
    assert paper.paper_row(("890",), "mild", "droop", True).violation_hours == 11
    shuffled = tuple(reversed(PAPER_FIVE_HUBS))
    assert paper.paper_row(shuffled, "aggressive", "droop", False).violation_hours == 2
    # The baseline row holds with the EV constraints on or off; a five-hub EV row is not published.
    assert paper.paper_row(("890",), "mild", "none", True).violation_hours == 13
    assert paper.paper_row(PAPER_FIVE_HUBS, "mild", "droop", True) is None
    assert paper.paper_row(("890",), "mild", "mine", False) is None
    assert paper.paper_row(PAPER_FIVE_HUBS, "mild", "droop-coord", False).row == "Droop (coord.)"
    assert paper.paper_row(("890",), "mild", "sac", False).row == "RL (no EV)"
    assert paper.paper_row(("890",), "mild", "droopy", False) is None
    assert paper.paper_row(("844",), "mild", "none", False) is None


def test_what_counts_as_the_papers_scenario() -> None:
    base = Scenario(profile="mild", hubs=("890",), ev_constraints=False)
    assert paper.is_paper_scenario(base)
    assert paper.is_paper_scenario(dataclasses.replace(base, hub_vminpu=0.5, seed=7))
    assert paper.is_paper_scenario(dataclasses.replace(base, hubs=tuple(PAPER_FIVE_HUBS[::-1])))
    for change in (
        {"profile": "profiles/mild.csv"},
        {"feeder": "ieee34mod2"},
        {"hubs": ("890", "844")},
        {"p_max_kw": 400.0},
        {"regulators": True},
        {"load_scale": 1.1},
        {"ev_constraints": True, "fleet": "my-fleet.toml"},
    ):
        assert not paper.is_paper_scenario(dataclasses.replace(base, **change)), change
    assert paper.paper_row_for(base, "none").row == "Baseline"
    assert paper.paper_row_for(dataclasses.replace(base, regulators=True), "none") is None


@given(
    mean=st.floats(0.5, 1.2),
    vmin=st.floats(0.5, 1.2),
    vmax=st.floats(0.5, 1.2),
    viol=st.integers(0, 24),
)
def test_difference_is_ours_minus_the_papers(
    mean: float, vmin: float, vmax: float, viol: int
) -> None:
    row = paper.TABLE_I[0]
    ours = {"mean": mean, "min": vmin, "max": vmax, "violation_hours": viol}
    diff = paper.difference(ours, row)
    assert diff["violation_hours"] == viol - row.violation_hours
    for key in ("mean", "min", "max"):
        assert diff[key] == pytest.approx(ours[key] - getattr(row, key), abs=5e-5)
    assert paper.difference(row.figures(), row) == dict.fromkeys(paper.FIGURES, 0)


def test_row_labels_follow_the_paper() -> None:
    for row in paper.PAPER_ROWS:
        assert re.fullmatch(r"(Baseline|RL|Droop)( \((no EV|EV-constr\.|coord\.)\))?", row.row)
