"""Figures: object API only, column-sized, legible fonts, byte-identical files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from v2gctl import figures as fg
from v2gctl.errors import ConfigError

HOURS = np.arange(24)
LAM = 0.9 + 0.6 * np.sin(np.pi * HOURS / 23)
ACTIVE = (HOURS >= 6) & (HOURS <= 22)


def _all_figures() -> dict[str, object]:
    base = 1.05 - 0.1 * LAM
    p = np.outer(LAM, [100.0, 200.0])
    return {
        "profile": fg.profile_figure(LAM, np.where(ACTIVE, 0.6, 0.0), ACTIVE, "mild"),
        "mean": fg.mean_voltage_figure({"droop": base + 0.02}, base, ACTIVE, "t"),
        "mean_alone": fg.mean_voltage_figure({"droop": base}),
        "fleet": fg.fleet_figure({"a": LAM / 2}, "SOC", ACTIVE),
        "hubs": fg.hub_power_figure(["890", "844"], p, p / 2),
        "map": fg.heatmap_figure(np.tile(base, (5, 1)).T, [f"n.{i}" for i in range(5)]),
        "training": fg.training_figure(np.arange(1, 31) * 24.0, np.linspace(-5, 0, 30)),
    }


@pytest.mark.parametrize("fmt", fg.FORMATS)
def test_files_are_deterministic(fmt: str, tmp_path: Path) -> None:
    fig = fg.mean_voltage_figure({"droop": LAM}, LAM - 0.1, ACTIVE)
    first = fg.save(fig, tmp_path / "a", fmt)
    again = fg.save(fg.mean_voltage_figure({"droop": LAM}, LAM - 0.1, ACTIVE), tmp_path / "b", fmt)
    assert first.suffix == f".{fmt}" and first.read_bytes() == again.read_bytes()
    data = first.read_bytes()
    assert b"Date" not in data and b"CreationDate" not in data
    assert b"Software" not in data and b"matplotlib version" not in data


def test_column_width_and_legible_fonts() -> None:
    for name, fig in _all_figures().items():
        width, _ = fig.get_size_inches()
        assert width == pytest.approx(fg.COLUMN_IN), name
        for ax in fig.axes:
            labels = [ax.xaxis.label, ax.yaxis.label, *ax.get_xticklabels()]
            for text in labels:
                if text.get_text():
                    assert text.get_fontsize() >= 8, (name, text.get_text())


def test_figures_draw_the_data() -> None:
    base = 1.05 - 0.1 * LAM
    fig = fg.mean_voltage_figure({"droop": base + 0.02}, base)
    top, bottom = fig.axes
    assert [line.get_label() for line in top.get_lines()][-2:] == ["baseline", "droop"]
    gain = bottom.get_lines()[0].get_ydata()
    assert np.allclose(gain, 20.0)  # 0.02 pu = 20 mpu
    png = fg.to_bytes(fig, "png")
    assert png.startswith(b"\x89PNG") and len(png) > 10_000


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
    assert (image.norm.vmin, image.norm.vcenter, image.norm.vmax) == (0.80, 1.0, 1.10)
