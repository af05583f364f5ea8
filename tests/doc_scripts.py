"""The generator scripts of docs/ as modules, for their tests (they are scripts, not package
modules)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1] / "docs"


def load_doc_script(name: str):
    """``docs/<name>.py`` as a module, registered in ``sys.modules`` (its dataclasses need it)."""
    spec = importlib.util.spec_from_file_location(name, DOCS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
