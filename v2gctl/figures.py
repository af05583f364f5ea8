"""Figures like the paper's Figs. 2-4, sized for an IEEE column and saved deterministically.

matplotlib's object API only (:class:`matplotlib.figure.Figure` with the Agg canvas), never
``pyplot``: no global figure registry, no interactive backend, safe in tests and servers.
Fonts are set for a 3.5-inch column (9 pt text, 8 pt ticks; the paper's reviewers asked for
bigger fonts), and files carry no date or software stamp, so the same data gives the same
bytes in PNG, SVG and PDF.

Each builder takes plain arrays (hour-indexed) and returns a Figure; :func:`save` writes it.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

FORMATS = ("png", "svg", "pdf")
#: IEEE single-column width, inches.
COLUMN_IN = 3.5
STYLE: dict[str, Any] = {
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "legend.fontsize": 7.5,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "lines.linewidth": 1.4,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "legend.frameon": False,
    "savefig.dpi": 300,
    "svg.hashsalt": "v2gctl",
    "svg.fonttype": "path",
    "pdf.fonttype": 42,
}
#: No dates, no software versions: reproducible files.
_METADATA: dict[str, dict[str, Any]] = {
    "png": {"Software": None},
    "svg": {"Date": None, "Creator": None},
    "pdf": {"CreationDate": None, "ModDate": None, "Producer": None, "Creator": None},
}
V_LIMITS = (0.95, 1.05)
HEATMAP_RANGE = (0.80, 1.10)
_BASELINE_STYLE = {"color": "black", "linestyle": "--", "linewidth": 1.2}


@contextmanager
def _style() -> Any:
    import matplotlib

    with matplotlib.rc_context(STYLE):
        yield


def new_figure(height_in: float, nrows: int = 1, *, sharex: bool = True) -> tuple[Any, Any]:
    """A column-wide Figure on an Agg canvas and its axes (a list when ``nrows > 1``)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    with _style():
        fig = Figure(figsize=(COLUMN_IN, height_in), layout="constrained")
        FigureCanvasAgg(fig)
        axes = fig.subplots(nrows, 1, sharex=sharex, squeeze=False)[:, 0]
    return fig, (list(axes) if nrows > 1 else axes[0])


def _hour_axis(ax: Any, n_hours: int = 24) -> None:
    ax.set_xlim(0, n_hours - 1)
    ax.set_xticks(range(0, n_hours, 4))
    ax.set_xlabel("Hour of day")


def _window(ax: Any, active: Sequence[bool] | None) -> None:
    """Shade the V2G window (the hours the hubs may act)."""
    if active is None:
        return
    hours = np.flatnonzero(np.asarray(active, dtype=bool))
    if hours.size:
        ax.axvspan(hours[0], hours[-1], color="tab:green", alpha=0.08, lw=0)


def profile_figure(
    load_multiplier: Sequence[float],
    participation: Sequence[float],
    v2g_active: Sequence[bool] | None = None,
    name: str = "",
) -> Any:
    """Fig. 2: the hourly load multiplier (left) and the EV participation rate (right)."""
    with _style():
        fig, ax = new_figure(2.3)
        hours = np.arange(len(load_multiplier))
        _window(ax, v2g_active)
        ax.plot(hours, load_multiplier, color="tab:blue", marker="o", ms=2.5, label="λ")
        ax.set_ylabel("Load multiplier λ", color="tab:blue")
        ax.set_ylim(0, max(float(np.max(load_multiplier)) * 1.1, 0.1))
        right = ax.twinx()
        right.grid(False)
        right.step(hours, np.asarray(participation) * 100, where="mid", color="tab:orange")
        right.set_ylabel("EV participation, %", color="tab:orange")
        right.set_ylim(0, 100)
        _hour_axis(ax, len(hours))
        if name:
            ax.set_title(f"Profile: {name}")
    return fig


def mean_voltage_figure(
    runs: Mapping[str, Sequence[float]],
    baseline: Sequence[float] | None = None,
    v2g_active: Sequence[bool] | None = None,
    title: str = "",
) -> Any:
    """Figs. 3a-b / 4: feeder mean voltage per controller against the baseline, and the gain."""
    with _style():
        panels = 2 if baseline is not None else 1
        fig, axes = new_figure(3.6 if panels == 2 else 2.4, panels)
        top = axes[0] if panels == 2 else axes
        _window(top, v2g_active)
        top.axhline(V_LIMITS[0], color="tab:red", lw=0.8, ls=":")
        if baseline is not None:
            top.plot(np.arange(len(baseline)), baseline, label="baseline", **_BASELINE_STYLE)
        for label, series in runs.items():
            top.plot(np.arange(len(series)), series, label=label)
        top.set_ylabel("Mean voltage, pu")
        top.legend(loc="lower left", ncols=2)
        if title:
            top.set_title(title)
        if panels == 2:
            bottom = axes[1]
            _window(bottom, v2g_active)
            for label, series in runs.items():
                gain = (np.asarray(series) - np.asarray(baseline)) * 1000
                bottom.plot(np.arange(len(gain)), gain, label=label)
            bottom.axhline(0, color="black", lw=0.8)
            bottom.set_ylabel("Improvement, mpu")
            _hour_axis(bottom, len(baseline))
        else:
            _hour_axis(top, len(next(iter(runs.values()), [0] * 24)))
    return fig


def fleet_figure(
    runs: Mapping[str, Sequence[float]], ylabel: str, v2g_active: Sequence[bool] | None = None
) -> Any:
    """Figs. 3c-d: one fleet quantity per hour (average SOC, plugged-in EVs) per controller."""
    with _style():
        fig, ax = new_figure(2.3)
        _window(ax, v2g_active)
        n = 24
        for label, series in runs.items():
            n = len(series)
            ax.plot(np.arange(n), series, label=label)
        ax.set_ylabel(ylabel)
        ax.legend(loc="best")
        _hour_axis(ax, n)
    return fig


def hub_power_figure(
    buses: Sequence[str], p_kw: np.ndarray, q_kvar: np.ndarray, title: str = ""
) -> Any:
    """Per-hub delivered P and Q over the day (arrays hours x hubs), for multi-hub runs."""
    with _style():
        fig, (top, bottom) = new_figure(3.6, 2)
        hours = np.arange(p_kw.shape[0])
        for i, bus in enumerate(buses):
            top.plot(hours, p_kw[:, i], label=str(bus))
            bottom.plot(hours, q_kvar[:, i], label=str(bus))
        top.set_ylabel("P, kW")
        bottom.set_ylabel("Q, kvar")
        top.legend(loc="upper right", ncols=min(len(buses), 5), fontsize=7, handlelength=1.2,
                   columnspacing=0.8)  # fmt: skip
        if title:
            top.set_title(title)
        _hour_axis(bottom, len(hours))
    return fig


def days_figure(
    days: Sequence[int],
    violation_hours: Sequence[float],
    end_soh: Sequence[float] | None = None,
) -> Any:
    """A multi-day run (``simulate --days``): violation hours per day and the fleet's SOH."""
    with _style():
        fig, axes = new_figure(3.2 if end_soh is not None else 2.0, 2 if end_soh is not None else 1)
        top = axes[0] if end_soh is not None else axes
        day = np.asarray(days, dtype=float)
        hours = np.asarray(violation_hours, dtype=float)
        top.step(day, hours, where="mid", color="tab:red")
        top.set_ylabel("Violation hours")
        top.set_ylim(0, max(float(hours.max()), 1.0) + 1)
        top.yaxis.get_major_locator().set_params(integer=True)
        if end_soh is not None:
            axes[1].plot(day, np.asarray(end_soh, dtype=float), color="tab:green")
            axes[1].set_ylabel("Fleet mean SOH")
        (axes[-1] if end_soh is not None else axes).set_xlabel("Day")
    return fig


def heatmap_figure(voltages: np.ndarray, node_names: Sequence[str], title: str = "") -> Any:
    """Node x hour voltage map on a fixed scale (0.80-1.10 pu, white at 1.0 pu).

    The scale is the same for every run, so maps compare at a glance; the 0.95 / 1.05 pu
    limits are marked on the colour bar, values beyond the scale take its end colours.
    """
    from matplotlib.colors import TwoSlopeNorm

    v = np.asarray(voltages, dtype=float).T  # nodes x hours
    with _style():
        fig, ax = new_figure(4.2)
        norm = TwoSlopeNorm(vcenter=1.0, vmin=HEATMAP_RANGE[0], vmax=HEATMAP_RANGE[1])
        image = ax.imshow(v, aspect="auto", cmap="RdBu", norm=norm, interpolation="nearest")
        step = max(1, len(node_names) // 16)
        ax.set_yticks(range(0, len(node_names), step))
        ax.set_yticklabels([node_names[i] for i in range(0, len(node_names), step)], fontsize=6.5)
        ax.set_ylabel("Node (feeder order)")
        ax.grid(False)
        _hour_axis(ax, v.shape[1])
        ax.set_xlim(-0.5, v.shape[1] - 0.5)
        bar = fig.colorbar(image, ax=ax, pad=0.01, extend="both")
        bar.set_ticks([0.80, 0.85, 0.90, 0.95, 1.00, 1.05, 1.10])
        for limit in V_LIMITS:
            bar.ax.axhline(limit, color="black", lw=1.0)
        bar.set_label("Voltage, pu")
        if title:
            ax.set_title(title)
    return fig


def training_figure(timesteps: Sequence[float], rewards: Sequence[float], window: int = 10) -> Any:
    """Episode reward over training (SB3 monitor file), with a moving average."""
    with _style():
        fig, ax = new_figure(2.3)
        t, r = np.asarray(timesteps, dtype=float), np.asarray(rewards, dtype=float)
        ax.plot(t, r, color="tab:blue", alpha=0.35, lw=0.8, label="episode")
        if len(r) >= window:
            smooth = np.convolve(r, np.ones(window) / window, mode="valid")
            ax.plot(t[window - 1 :], smooth, color="tab:blue", label=f"mean of {window}")
        ax.set_xlabel("Environment steps")
        ax.set_ylabel("Episode reward")
        ax.legend(loc="lower right")
    return fig


def to_bytes(fig: Any, fmt: str) -> bytes:
    """The figure as PNG, SVG or PDF bytes, with fixed metadata."""
    if fmt not in FORMATS:
        from v2gctl.errors import ConfigError

        raise ConfigError(f"figure format {fmt!r} is not one of {', '.join(FORMATS)}")
    buffer = io.BytesIO()
    with _style():
        fig.savefig(buffer, format=fmt, metadata=_METADATA[fmt])
    return buffer.getvalue()


def save(fig: Any, path: Path, fmt: str = "png") -> Path:
    """Write ``fig`` to ``path`` with the format's suffix (atomically); the path written."""
    from v2gctl.outputs import atomic_write_bytes

    target = Path(path).with_suffix(f".{fmt}")
    atomic_write_bytes(target, to_bytes(fig, fmt))
    return target
