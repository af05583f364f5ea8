"""Figures: object API only, column-sized, legible fonts, one palette, byte-identical files.

The checks a reviewer would make by eye are made on the artists of every figure that a
five-hub aggressive comparison's report draws: legends inside the figure and off the plots,
one colour per controller across figures, hourly series as steps, the hub buses labelled on
the voltage map, collapsed cells visible.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from matplotlib.colors import to_hex
from matplotlib.lines import Line2D
from matplotlib.text import Text

from v2gctl import figures as fg
from v2gctl import palette
from v2gctl.errors import ConfigError
from v2gctl.hubs import PAPER_FIVE_HUBS
from v2gctl.report import figure_plan, load_runs

HOURS = np.arange(24)
LAM = 0.9 + 0.6 * np.sin(np.pi * HOURS / 23)
ACTIVE = (HOURS >= 6) & (HOURS <= 22)


@pytest.fixture(scope="module")
def compare_figures(aggressive_five_hub_compare) -> tuple[dict[str, object], dict[str, str]]:
    """Every figure of the report of a five-hub aggressive compare, drawn, by file name; and
    each legend label's controller."""
    _, folder = aggressive_five_hub_compare
    data, runs = load_runs(folder)
    plan, _, _ = figure_plan(data, runs, folder, None)
    figures = {item.name: item.build() for item in plan}
    for fig in figures.values():
        fig.canvas.draw()
    return figures, {r.row["label"]: r.row["controller"] for r in runs}


def _other_figures() -> dict[str, object]:
    """The builders a comparison does not reach (training, days), on synthetic data."""
    steps = np.arange(1, 31) * 24.0
    return {
        "training": fg.training_figure(steps, np.linspace(-5, 0, 30), violation_rate=[1.0] * 30),
        "days": fg.days_figure(range(1, 11), [3] * 10, np.linspace(1, 0.99, 10), "droop"),
        "one_hub": fg.hub_power_figure(["890"], LAM[:, None] * 100, LAM[:, None] * 50),
    }


def _lines(fig: object) -> list[Line2D]:
    return [line for ax in fig.axes for line in ax.get_lines()]


def test_the_report_draws_every_figure_kind(compare_figures) -> None:
    figures, _ = compare_figures
    names = set(figures)
    assert {"profile", "mean_voltage_noev", "mean_voltage_ev", "fleet_soc", "ev_plugged"} <= names
    for controller in ("sac", "droop", "droop-coord", "oracle"):
        for ev in ("ev", "noev"):
            assert {f"{controller}-{ev}-hub_power", f"{controller}-{ev}-voltage_map"} <= names
    assert "none-noev-hub_power" not in names  # the baseline delivers nothing


def test_legends_lie_inside_the_figure_and_off_the_plots(compare_figures) -> None:
    figures, _ = compare_figures
    others = _other_figures()
    for fig in others.values():
        fig.canvas.draw()  # the report's were drawn by the fixture
    for name, fig in {**figures, **others}.items():
        renderer = fig.canvas.get_renderer()
        legends = [*fig.legends, *(ax.get_legend() for ax in fig.axes if ax.get_legend())]
        if name != "days" and not name.endswith("voltage_map"):  # a colour bar instead
            assert legends, name
        page = fig.bbox
        for legend in legends:
            box = legend.get_window_extent(renderer)
            assert page.x0 - 1 <= box.x0 and box.x1 <= page.x1 + 1, name
            assert page.y0 - 1 <= box.y0 and box.y1 <= page.y1 + 1, name
            for ax in fig.axes:
                assert not box.overlaps(ax.get_window_extent(renderer)), (name, ax.get_ylabel())


def test_one_colour_per_controller_across_every_figure(compare_figures) -> None:
    figures, controller_of = compare_figures
    seen: dict[str, set[str]] = {}
    neutral: set[str] = set()
    for name, fig in figures.items():
        owners = [c for c in palette.CONTROLLER_COLORS if name.startswith(f"{c}-")]
        owner = max(owners, key=len, default=None)  # droop-coord-..., not droop-...
        for line in _lines(fig):
            colour = to_hex(line.get_color())
            label = line.get_label()
            if label in controller_of:
                seen.setdefault(controller_of[label], set()).add(colour)
            elif label == "baseline":
                seen.setdefault("none", set()).add(colour)
            elif owner and label.startswith(("P,", "Q,")):
                seen.setdefault(owner, set()).add(colour)
            else:  # limits, ratings, zero lines, the day profile, shared availability
                neutral.add(colour)
    assert set(seen) == {"none", "sac", "droop", "droop-coord", "oracle"}
    assert all(len(colours) == 1 for colours in seen.values()), seen
    used = [next(iter(c)) for c in seen.values()]
    assert len(set(used)) == len(used), seen  # no two controllers share one
    controller_colours = set(used) - {palette.color("none")}
    assert not neutral & controller_colours, neutral  # limits are black / grey
    for colour in neutral:
        r, g, b = (int(colour[i : i + 2], 16) for i in (1, 3, 5))
        assert r == g == b, colour


def test_hourly_series_are_drawn_as_steps(compare_figures) -> None:
    figures, _ = compare_figures
    checked = 0
    for name, fig in figures.items():
        for line in _lines(fig):
            if len(line.get_xdata()) == 24:  # one value per hour (axhline has two points)
                assert line.get_drawstyle() == "steps-mid", (name, line.get_label())
                checked += 1
    assert checked > 50


def test_voltage_maps_label_the_hub_buses_and_show_a_collapse(compare_figures) -> None:
    figures, _ = compare_figures
    maps = {n: f for n, f in figures.items() if n.endswith("voltage_map")}
    assert len(maps) == 10
    for name, fig in maps.items():
        labels = [t.get_text() for t in fig.axes[0].get_yticklabels()]
        assert {f"{bus} (hub)" for bus in PAPER_FIVE_HUBS} <= set(labels), name
        assert len(labels) >= 12, name  # every n-th node besides
    image = maps["none-noev-voltage_map"].axes[0].get_images()[0]
    values = np.asarray(image.get_array())
    assert values.min() < 0.5  # the baseline collapses at 890 under aggressive load
    colours = image.to_rgba(values)
    collapsed = colours[values < 0.5]
    assert np.allclose(collapsed[:, :3], 0.0)  # black, not the 0.5-0.6 band's dark red
    assert not np.allclose(colours[(values >= 0.5) & (values < 0.6)][:, :3], 0.0)


def test_text_is_8_to_9_pt_and_figures_a_column_wide(compare_figures) -> None:
    figures, _ = compare_figures
    for name, fig in {**figures, **_other_figures()}.items():
        assert fig.get_size_inches()[0] == pytest.approx(fg.COLUMN_IN), name
        for text in fig.findobj(Text):
            if text.get_text().strip() and text.get_visible():
                assert 8 <= text.get_fontsize() <= 9, (name, text.get_text())


def test_pdf_output_is_a_column_wide_for_latex(compare_figures) -> None:
    figures, _ = compare_figures
    for name in ("mean_voltage_ev", "none-noev-voltage_map"):
        pdf = fg.to_bytes(figures[name], "pdf")
        box = re.search(rb"/MediaBox \[\s*0 0 ([\d.]+) ([\d.]+)\s*\]", pdf)
        assert box is not None and float(box.group(1)) == pytest.approx(72 * fg.COLUMN_IN)
        assert b"/FontFile2" in pdf  # TrueType fonts embedded (pdf.fonttype 42)


@pytest.mark.parametrize("fmt", fg.FORMATS)
def test_files_are_deterministic(fmt: str, tmp_path: Path) -> None:
    fig = fg.mean_voltage_figure({"droop": LAM}, LAM - 0.1, ACTIVE)
    first = fg.save(fig, tmp_path / "a", fmt)
    again = fg.save(fg.mean_voltage_figure({"droop": LAM}, LAM - 0.1, ACTIVE), tmp_path / "b", fmt)
    assert first.suffix == f".{fmt}" and first.read_bytes() == again.read_bytes()
    data = first.read_bytes()
    assert b"Date" not in data and b"CreationDate" not in data
    assert b"Software" not in data and b"matplotlib version" not in data


def test_figures_draw_the_data() -> None:
    base = 1.05 - 0.1 * LAM
    fig = fg.mean_voltage_figure({"droop": base + 0.02}, base)
    top, bottom = fig.axes
    labels = [line.get_label() for line in top.get_lines()]
    assert labels[-2:] == ["baseline", "droop"]
    gain = bottom.get_lines()[0].get_ydata()
    assert np.allclose(gain, 20.0)  # 0.02 pu = 20 mpu
    png = fg.to_bytes(fig, "png")
    assert png.startswith(b"\x89PNG") and len(png) > 10_000


def test_hub_power_draws_ratings_and_the_sign_convention() -> None:
    p = np.outer(LAM, [100.0, -200.0])
    fig = fg.hub_power_figure(["890", "844"], p, p / 2, controller="droop", ratings=(500, 400))
    assert [ax.get_ylabel() for ax in fig.axes] == ["hub 890", "hub 844"]
    top = fig.axes[0]
    rated = sorted(
        line.get_ydata()[0] for line in top.get_lines() if line.get_label().startswith("rating")
    )
    assert rated == [-500, -400, 400, 500]  # charging shown: both signs of both ratings
    assert fig.axes[0].get_ylim() == fig.axes[1].get_ylim()  # one scale for every hub
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any("> 0: discharge into the grid" in t for t in labels)


def test_training_curve_says_per_episode_and_scales_violations_0_to_100() -> None:
    fig = _other_figures()["training"]
    reward, share = fig.axes
    assert "Episode reward" in reward.get_ylabel()
    low, high = share.get_ylim()  # a constant 100 % is not drawn on a 96-104 % axis
    assert low <= 0 and high >= 100 and high - low <= 110


def test_unknown_format_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="png, svg, pdf"):
        fg.to_bytes(fg.fleet_figure({"a": LAM}, "x"), "jpg")


def test_no_pyplot_and_no_interactive_backend() -> None:
    code = (
        "import sys, numpy as np; from v2gctl import figures as fg; "
        "fg.to_bytes(fg.fleet_figure({'a': np.ones(24)}, 'x'), 'png'); "
        "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


@settings(max_examples=10, deadline=None)
@given(st.lists(st.floats(0.3, 1.3), min_size=24, max_size=24))
def test_heatmap_scale_is_fixed_whatever_the_data(values: list[float]) -> None:
    fig = fg.heatmap_figure(np.tile(values, (3, 1)).T, ["a.1", "a.2", "a.3"])
    image = fig.axes[0].get_images()[0]
    assert tuple(image.norm.boundaries) == fg.HEATMAP_LEVELS


def test_palette_is_stable_and_keeps_controllers_apart() -> None:
    built_in = [palette.color(c) for c in palette.CONTROLLER_COLORS]
    assert len(set(built_in)) == len(built_in)
    plugin = palette.color("my-plugin")
    assert plugin == palette.color("my-plugin") and plugin not in built_in
    code = "from v2gctl import palette; print(palette.color('my-plugin'))"
    again = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert again.stdout.strip() == plugin  # not Python's per-process salted hash
    assert palette.line_style("none")["linestyle"] == "--"
