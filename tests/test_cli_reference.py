from pathlib import Path

from v2gctl import cli_reference


def test_cli_reference_is_current(monkeypatch):
    monkeypatch.chdir(Path(__file__).resolve().parents[1])
    assert cli_reference.cli(["--check"]) == 0, "run: python -m v2gctl.cli_reference"


def test_every_command_is_documented():
    text = cli_reference.render()
    for name in cli_reference.main.commands:
        assert f"## `v2gctl {name}`" in text
