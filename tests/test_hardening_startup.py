"""Start-up stays light: help and shell completion import no torch, SB3, OpenDSS (or pandas)."""

from __future__ import annotations

import ast
import subprocess
import sys

import pytest

from v2gctl.cli import COMMANDS

HEAVY = ("torch", "stable_baselines3", "opendssdirect", "gymnasium", "pandas", "matplotlib")


def _run(code: str) -> tuple[str, list[str]]:
    """What ``code`` prints in a fresh interpreter, and the heavy modules it imported."""
    probe = f"import sys\n{code}\nprint('HEAVY', [m for m in {HEAVY!r} if m in sys.modules])"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    printed, _, heavy = out.stdout.rpartition("HEAVY ")
    return printed, ast.literal_eval(heavy.strip())


def test_help_of_every_command_imports_nothing_heavy():
    calls = "".join(
        f"r = CliRunner().invoke(main, {args!r}); assert r.exit_code == 0, r.output\n"
        for args in (["--help"], *([name, "--help"] for name in COMMANDS))
    )
    code = f"from click.testing import CliRunner\nfrom v2gctl.cli import main\n{calls}"
    assert _run(code)[1] == []


@pytest.mark.parametrize(
    "words, cword, offered",
    [("v2gctl ", "1", "sweep"), ("v2gctl compare --", "2", "--controllers"),
     ("v2gctl train --re", "2", "--resume")],
)  # fmt: skip
def test_completion_imports_nothing_heavy(words, cword, offered):
    code = (
        "import os\n"
        f"os.environ.update(_V2GCTL_COMPLETE='bash_complete', COMP_WORDS={words!r},"
        f" COMP_CWORD={cword!r})\n"
        "from v2gctl.cli import main\n"
        "try:\n    main(prog_name='v2gctl')\nexcept SystemExit:\n    pass\n"
    )
    printed, heavy = _run(code)
    assert offered in printed and heavy == []


def test_every_command_is_listed_in_help():
    out = subprocess.run(
        [sys.executable, "-m", "v2gctl", "--help"], capture_output=True, text=True, check=True
    )
    assert all(name in out.stdout for name in COMMANDS)
