"""v2gctl.doc_parts: a generator rewrites only its part of a doc, checks it, fails early."""

from __future__ import annotations

import pytest

from v2gctl import doc_parts

BEGIN, END = doc_parts.markers("demo.py")


def _doc(tmp_path, body="old"):
    doc = tmp_path / "demo.md"
    doc.write_text(f"# Title\nprose\n{BEGIN}\n{body}\n{END}\nmore prose\n", encoding="utf-8")
    return doc


def _main(doc, *args, render=lambda: f"{BEGIN}\nnew\n{END}\n"):
    return doc_parts.generator_main("demo.py", doc, render, "demo", [*args, "--output", str(doc)])


def test_a_run_rewrites_only_the_part_and_check_then_passes(tmp_path, capsys):
    doc = _doc(tmp_path)
    assert _main(doc, "--check") == 1 and "stale" in capsys.readouterr().out
    assert doc.read_text(encoding="utf-8").count("old") == 1  # --check writes nothing
    assert _main(doc) == 0
    assert doc.read_text(encoding="utf-8") == f"# Title\nprose\n{BEGIN}\nnew\n{END}\nmore prose\n"
    assert _main(doc, "--check") == 0


def test_missing_markers_fail_before_the_runs(tmp_path):
    doc = tmp_path / "demo.md"
    doc.write_text("no markers\n", encoding="utf-8")

    def render():
        raise AssertionError("the runs started")

    with pytest.raises(SystemExit, match="markers"):
        _main(doc, render=render)
    assert doc.read_text(encoding="utf-8") == "no markers\n"
