"""docs/readme_results.py: the README's results parts are there, read right, and current."""

from __future__ import annotations

import pytest
from doc_scripts import DOCS, load_doc_script

from v2gctl import doc_parts

readme_results = load_doc_script("readme_results")


def test_every_part_has_its_markers_once():
    text = readme_results.README.read_text(encoding="utf-8")
    for part in readme_results.PARTS:
        begin, end = doc_parts.markers(readme_results.SCRIPT, part)
        assert text.count(begin) == 1 and text.count(end) == 1, part


def test_the_fleet_aware_cells_are_read_from_its_tables():
    text = (DOCS / "fleet-aware.md").read_text(encoding="utf-8")
    cells = readme_results.fleet_aware_cells(text)
    row = next(line for line in text.splitlines() if line.startswith("| 890 | mild | mpc |"))
    hours = float(row.split("|")[4].split("±")[0])
    assert cells["0", "890", "mild", "mpc"][0] == hours
    assert {noise for noise, *_ in cells} == {"0", "0.05", "0.1"}
    with pytest.raises(SystemExit, match="no fleet-aware table"):
        readme_results.fleet_aware_cells("# nothing here\n")


@pytest.mark.slow
def test_the_readme_results_are_what_this_checkout_computes(capsys):
    assert readme_results.main(["--check"]) == 0, capsys.readouterr().out
