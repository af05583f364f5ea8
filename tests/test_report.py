"""The report: figures, one self-contained HTML file and metrics.json from a run folder."""

from __future__ import annotations

import html
import json
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from v2gctl.cli import main
from v2gctl.comparison import save_comparison
from v2gctl.errors import ConfigError
from v2gctl.hubs import PAPER_FIVE_HUBS
from v2gctl.report import build_report, read_monitor
from v2gctl.simulation import Scenario


@pytest.fixture(scope="module")
def five_hub_run(tmp_path_factory: pytest.TempPathFactory, paper_none_droop_comparisons) -> Path:
    """``compare --hubs 890,844,832,830,860 --controllers none,droop`` (mild), saved: the
    reproduction record's Table II mild comparison, which is that very run."""
    folder = tmp_path_factory.mktemp("compare")
    comparison = paper_none_droop_comparisons["II", "mild"]
    assert comparison.scenario == Scenario(profile="mild", hubs=PAPER_FIVE_HUBS)
    assert [r.controller for r in comparison.rows] == ["none", "droop"] * 2
    save_comparison(comparison, folder)
    return folder


@pytest.fixture
def monitor(tmp_path: Path) -> Path:
    """A monitor file in Stable-Baselines3's format (a JSON comment line, then r, l, t)."""
    path = tmp_path / "train" / "0.monitor.csv"
    path.parent.mkdir()
    rows = "\n".join(f"{-10 + i * 0.5},24,{i * 0.3:.1f}" for i in range(20))
    path.write_text('#{"t_start": 0, "env_id": "V2G"}\nr,l,t\n' + rows + "\n")
    return path


@pytest.mark.slow
def test_report_writes_every_figure_html_and_metrics(five_hub_run: Path, monitor: Path) -> None:
    report = build_report(five_hub_run, training=monitor.parent)
    names = {p.name for p in report.figures}
    expected = {
        f"{name}.png"
        for name in ("profile", "mean_voltage_noev", "mean_voltage_ev", "fleet_soc", "ev_plugged",
                     "droop-noev-hub_power", "droop-ev-hub_power", "none-noev-voltage_map",
                     "droop-ev-voltage_map", "training")
    }  # fmt: skip
    assert expected <= names
    for path in report.figures:
        assert path.parent == five_hub_run / "figures"
        assert path.read_bytes().startswith(b"\x89PNG")
    html = report.html.read_text(encoding="utf-8")
    images = re.findall(r"src='data:image/png;base64,[A-Za-z0-9+/=]+'", html)
    assert len(images) == len(report.figures)
    assert "http" not in html.replace("http-equiv", "")  # self-contained
    assert "Droop (no EV)" in html and "Baseline (EV-constr.)" in html

    metrics = json.loads(report.metrics.read_text())
    assert metrics["paper_scenario"] is True and len(metrics["runs"]) == 4
    base, droop = metrics["runs"][0], metrics["runs"][1]
    assert base["improvement"] is None and droop["controller"] == "droop"
    gain = droop["improvement"]
    assert gain["mean_pu"] == pytest.approx(droop["summary"]["mean"] - base["summary"]["mean"])
    assert gain["mean_pu"] > 0 and gain["violation_hours_removed"] > 0
    assert droop["paper"]["row"] == "Droop (coord.)"
    assert metrics["training"]["episodes"] == 20 and metrics["training"]["timesteps"] == 480


@pytest.mark.slow
def test_report_is_deterministic_and_takes_svg(five_hub_run: Path, tmp_path: Path) -> None:
    first = build_report(five_hub_run, tmp_path / "a", "svg")
    again = build_report(five_hub_run, tmp_path / "b", "svg")
    assert first.html.read_bytes() == again.html.read_bytes()
    assert all(p.suffix == ".svg" for p in first.figures)
    assert "data:image/svg+xml;base64," in first.html.read_text()
    assert not (five_hub_run / "figures" / "profile.svg").exists()  # --output was honoured


def test_report_of_a_simulate_folder(tmp_path: Path) -> None:
    run = tmp_path / "sim"
    CliRunner().invoke(main, ["simulate", "--no-ev-constraints", "--output", str(run)])
    result = CliRunner().invoke(main, ["report", str(run), "--fig-format", "pdf"])
    assert result.exit_code == 0, result.output
    assert (run / "figures" / "profile.pdf").read_bytes().startswith(b"%PDF")
    assert (run / "figures" / "voltage_map.pdf").is_file()
    assert "data:image/png;base64," in (run / "report.html").read_text()  # PDFs embed as PNG


def test_bad_inputs_are_config_errors(tmp_path: Path) -> None:
    result = CliRunner().invoke(main, ["report", str(tmp_path / "none")])
    assert result.exit_code == 2 and "does not exist" in result.output
    result = CliRunner().invoke(main, ["report", str(tmp_path)])
    assert result.exit_code == 2 and "compare.json" in result.output
    bad = tmp_path / "m.csv"
    bad.write_text("a,b\n1,2\n")
    with pytest.raises(ConfigError, match="columns r, l"):
        read_monitor(bad)


def test_report_of_a_folder_that_is_no_run_creates_no_output(tmp_path):
    empty, out = tmp_path / "empty", tmp_path / "out"
    empty.mkdir()
    result = CliRunner().invoke(main, ["report", str(empty), "--output", str(out)])
    assert result.exit_code == 2
    assert "neither compare.json" in result.stderr
    assert not out.exists()


def test_report_of_a_damaged_summary_is_a_clean_error(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "summary.json").write_text("{not json")
    (run / "hourly.csv").write_text("hour\n0\n")
    result = CliRunner().invoke(main, ["report", str(run)])
    assert result.exit_code == 2
    assert "cannot be read as a run summary" in result.stderr


@pytest.fixture
def no_figures(monkeypatch: pytest.MonkeyPatch) -> None:
    """The page without rendering figures (tested in test_figures): seconds, not tens."""
    from v2gctl import report

    monkeypatch.setattr(report, "figure_plan", lambda *args: ([], None, None))


def test_report_page_shows_the_scenario_as_a_table_and_the_collapse_warning(
    aggressive_five_hub_compare, tmp_path: Path, no_figures: None
) -> None:
    from v2gctl.cli_options import collapse_message
    from v2gctl.metrics import collapse_notices

    comparison, folder = aggressive_five_hub_compare
    report = build_report(folder, tmp_path / "out")
    page = report.html.read_text(encoding="utf-8")
    scenario = re.search(r"<table class='scenario'>(.*?)</table>", page)
    assert scenario is not None
    cells = dict(re.findall(r"<tr><th>(.*?)</th><td>(.*?)</td></tr>", scenario.group(1)))
    assert cells["Hub buses"] == "890, 844, 832, 830, 860"
    assert cells["Day profile"] == "aggressive" and cells["Hub rating P"] == "500 kW"
    assert cells["Voltage regulators"].startswith("taps held at neutral")
    assert "hubs [" not in page and "regulators False" not in page  # no raw dict dump
    # the very lines the CLI prints (v2gctl: warning: ...), from the saved files
    cli = collapse_notices([(r.label, collapse_message(r.result)) for r in comparison.rows])
    assert cli and any("Baseline (no EV)" in line for line in cli)
    shown = re.findall(r"<p class='warning'>warning: (.*?)</p>", page)
    assert shown == [html.escape(line) for line in cli]
    assert json.loads(report.metrics.read_text())["warnings"] == cli


def test_report_of_a_run_without_collapse_warns_of_none(
    five_hub_run: Path, tmp_path: Path, no_figures: None
) -> None:
    page = build_report(five_hub_run, tmp_path / "out").html.read_text(encoding="utf-8")
    assert "class='warning'" not in page  # mild load: every node stays above 0.5 pu


def test_progress_bar_only_on_a_terminal() -> None:
    import io

    from rich.console import Console

    from v2gctl.progress import progress_bar

    piped, tty = io.StringIO(), io.StringIO()
    with progress_bar(3, "report", Console(file=piped)) as advance:
        for name in ("a", "b", "c"):
            advance(name)
    assert piped.getvalue() == ""
    with progress_bar(3, "report", Console(file=tty, force_terminal=True, width=80)) as advance:
        for name in ("a", "b", "c"):
            advance(name)
    assert "report" in tty.getvalue() and "3/3" in tty.getvalue()


def test_report_command_prints_no_progress_when_piped(tmp_path: Path) -> None:
    run = tmp_path / "sim"
    CliRunner().invoke(main, ["simulate", "--no-ev-constraints", "--output", str(run)])
    result = CliRunner().invoke(main, ["report", str(run)])
    assert result.exit_code == 0, result.output
    assert "\x1b[" not in result.stderr and "━" not in result.stderr
    assert result.stdout.strip() == str(run / "report.html")


def test_screenshot_script_says_so_without_a_browser(tmp_path: Path) -> None:
    import subprocess
    import sys

    script = Path(__file__).parent.parent / "docs" / "report_screenshot.py"
    done = subprocess.run(
        [sys.executable, str(script), "--output", str(tmp_path / "shot.png")],
        env={"PATH": str(tmp_path)},  # no chromium on it
        capture_output=True,
        text=True,
    )
    assert done.returncode == 2
    assert done.stderr.startswith("report_screenshot: error: no headless browser")
    assert not (tmp_path / "shot.png").exists()
