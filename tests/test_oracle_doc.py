"""docs/oracle_table.py: the part of docs/oracle.md it owns, and the claims it writes there."""

from __future__ import annotations

import pytest
from doc_scripts import DOCS, load_doc_script

from v2gctl import doc_parts

oracle_table = load_doc_script("oracle_table")


def test_the_doc_holds_one_generated_part_and_splice_replaces_only_it():
    text = (DOCS / "oracle.md").read_text(encoding="utf-8")
    assert text.count(oracle_table.BEGIN) == 1 and text.count(oracle_table.END) == 1
    part = f"{oracle_table.BEGIN}\nnew\n{oracle_table.END}\n"
    out = doc_parts.splice(oracle_table.SCRIPT, text, part)
    assert out.startswith(text[: text.index(oracle_table.BEGIN)]) and "\nnew\n" in out
    assert out.endswith(text[text.index(oracle_table.END) + len(oracle_table.END) + 1 :])
    with pytest.raises(SystemExit, match="markers"):
        doc_parts.splice(oracle_table.SCRIPT, "no markers here", part)


def _day(hours, low):
    return {"violation_hours": hours, "min": low}


def test_the_verdict_names_a_rival_that_beats_the_oracle_and_decides_4_decimal_ties():
    rows = {"oracle": _day(3, 0.944899), "droop": _day(5, 0.9446), "sac": _day(4, 0.9431)}
    rows["droop-coord"] = _day(3, 0.944897)
    days = {("890", "mild", False): rows}
    text = oracle_table.verdict(days)
    assert "on every row" in text and "0.944899 vs droop-coord 0.944897" in text
    rows["sac"] = _day(2, 0.95)
    assert "except on one hub, mild: sac" in oracle_table.verdict(days)
