"""The generator scripts of docs/ as modules, for their tests (they are scripts, not package
modules)."""

from __future__ import annotations

from pathlib import Path

from v2gctl.doc_parts import script_module

DOCS = Path(__file__).resolve().parents[1] / "docs"


def load_doc_script(name: str):
    """``docs/<name>.py`` as a module (:func:`v2gctl.doc_parts.script_module`)."""
    return script_module(DOCS / f"{name}.py")
