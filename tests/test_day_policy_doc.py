"""docs/day_policy_table.py: the parts of docs/day-policy.md it owns are there and current."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from v2gctl import doc_parts

DOCS = Path(__file__).resolve().parents[1] / "docs"
_spec = importlib.util.spec_from_file_location("day_policy_table", DOCS / "day_policy_table.py")
day_policy_table = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(day_policy_table)


def test_every_part_has_its_markers_once():
    text = (DOCS / "day-policy.md").read_text(encoding="utf-8")
    for part in day_policy_table.PARTS:
        begin, end = doc_parts.markers(day_policy_table.SCRIPT, part)
        assert text.count(begin) == 1 and text.count(end) == 1, part


@pytest.mark.slow
def test_the_published_day_policy_doc_is_what_this_checkout_computes(capsys):
    assert day_policy_table.main(["--check"]) == 0, capsys.readouterr().out
