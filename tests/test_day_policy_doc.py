"""docs/day_policy_table.py: the parts of docs/day-policy.md it owns are there and current."""

from __future__ import annotations

import pytest
from doc_scripts import DOCS, load_doc_script

from v2gctl import doc_parts

day_policy_table = load_doc_script("day_policy_table")


def test_every_part_has_its_markers_once():
    text = (DOCS / "day-policy.md").read_text(encoding="utf-8")
    for part in day_policy_table.PARTS:
        begin, end = doc_parts.markers(day_policy_table.SCRIPT, part)
        assert text.count(begin) == 1 and text.count(end) == 1, part


@pytest.mark.slow
def test_the_published_day_policy_doc_is_what_this_checkout_computes(capsys):
    assert day_policy_table.main(["--check"]) == 0, capsys.readouterr().out
