"""The reproduction record: every published row appears, with ours and the difference."""

from __future__ import annotations

from pathlib import Path

import pytest

from v2gctl import reproduction
from v2gctl.paper import PAPER_ROWS


@pytest.mark.slow
def test_record_holds_every_paper_row_and_the_calibration(tmp_path: Path) -> None:
    out = tmp_path / "reproduction.md"
    assert reproduction.main(["--output", str(out), "--controllers", "none,droop"]) == 0
    text = out.read_text(encoding="utf-8")
    for row in PAPER_ROWS:
        figures = f"{row.mean:.3f} · {row.min:.3f} · {row.max:.3f} · {row.violation_hours}"
        assert f"| {row.row} | {row.profile} |" in text and figures in text, row
    # Our baseline reproduces the paper's to 0.001 pu and 0 h.
    assert "| Baseline | mild | `none`, EV off | 0.963 · 0.907 · 1.048 · 13 | 0.963 ·" in text
    for topic in ("Day shape", "EVs per hub", "Generator voltage model", "Droop reading",
                  "Allocation formula"):  # fmt: skip
        assert f"### {topic}" in text
    assert "not run (no `sac` controller loads)" in text  # RL rows when sac is not compared
    assert reproduction.main(["--output", str(out), "--controllers", "none,droop", "--check"]) == 0
    out.write_text(text + "edited\n", encoding="utf-8")
    assert reproduction.main(["--output", str(out), "--controllers", "none,droop", "--check"]) == 1


@pytest.mark.slow
def test_the_published_record_is_what_this_checkout_computes(monkeypatch) -> None:
    # docs/reproduction.md also quotes docs/droop.md and the shipped READMEs: a change to any
    # of them, or to a row, must come with the record regenerated.
    monkeypatch.chdir(Path(__file__).resolve().parents[1])
    assert reproduction.main(["--check"]) == 0
