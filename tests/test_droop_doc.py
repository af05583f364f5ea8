"""docs/droop_table.py: the part of docs/droop.md it owns, and how it judges the readings."""

from __future__ import annotations

import pytest
from doc_scripts import DOCS, load_doc_script

from v2gctl import doc_parts

droop_table = load_doc_script("droop_table")


def _day(mean, low, high, hours):
    return {"mean": mean, "min": low, "max": high, "violation_hours": hours}


def test_the_doc_holds_one_generated_part():
    text = (DOCS / "droop.md").read_text(encoding="utf-8")
    assert text.count(droop_table.BEGIN) == 1 and text.count(droop_table.END) == 1
    with pytest.raises(SystemExit, match="markers"):
        doc_parts.splice(droop_table.SCRIPT, "no markers here", "")


def test_the_nearest_reading_is_fewest_hours_apart_then_the_smallest_gap():
    one = droop_table.ONE
    near, far, other = droop_table.COMMON[0], droop_table.COMMON[1], droop_table.COMMON[2]
    paper = {p: droop_table.paper(one, p) for p in droop_table.PROFILES}
    days = {}
    for p, row in paper.items():
        hours, mean = row["violation_hours"], row["mean"]
        days[one, near.label, p] = _day(mean - 0.02, row["min"], row["max"], hours)
        days[one, far.label, p] = _day(mean, row["min"], row["max"], hours + 1)
        days[one, other.label, p] = _day(mean - 0.03, row["min"], row["max"], hours)
    days[one, droop_table.COMMON[3].label, "mild"] = _day(0, 0, 0, 0)
    days[one, droop_table.COMMON[3].label, "aggressive"] = _day(0, 0, 0, 0)
    assert droop_table.closest(days, one, droop_table.COMMON) is near
    # A reading with another hub model is not a candidate however close it is.
    bound = droop_table.FIVE_ONLY[0]
    assert not bound.candidate


@pytest.mark.slow
def test_the_published_droop_doc_is_what_this_checkout_computes(capsys):
    assert droop_table.main(["--check"]) == 0, capsys.readouterr().out
