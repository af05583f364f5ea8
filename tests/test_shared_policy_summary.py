"""docs/shared_policy_summary.py: docs/shared-policy.md's results part is docs/feeders.md's."""

from __future__ import annotations

import pytest
from doc_scripts import DOCS, load_doc_script

shared_policy_summary = load_doc_script("shared_policy_summary")


def test_the_feeder_rows_are_read_from_the_tables():
    rows = shared_policy_summary.feeder_rows((DOCS / "feeders.md").read_text(encoding="utf-8"))
    assert {feeder for feeder, _, _ in rows} == {"ieee123", "ieee8500", "ieee34"}
    row = rows["ieee34", "aggressive", "Baseline (no EV)"]
    assert row["hours"] == 17 and 0.8 < row["min"] < row["mean"] < row["max"]
    with pytest.raises(SystemExit, match="no controller table"):
        shared_policy_summary.feeder_rows("# empty\n")


def test_a_missing_row_is_named():
    with pytest.raises(SystemExit, match="no row 'sac policy=shared"):
        shared_policy_summary.summary({})


def test_the_published_summary_is_what_docs_feeders_gives(capsys):
    assert shared_policy_summary.main(["--check"]) == 0, capsys.readouterr().out
