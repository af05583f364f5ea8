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

from v2gctl import palette

FORMATS = ("png", "svg", "pdf")
#: IEEE single-column width, inches.
COLUMN_IN = 3.5
STYLE: dict[str, Any] = {
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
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
#: Colour bands of the voltage map, pu: fine near the limits, coarse down to a collapse.
#: Below the first edge (a node under 0.5 pu, see :data:`v2gctl.metrics.COLLAPSE_PU`) a cell
#: is black, so a collapsed hour never looks like a merely low one.
HEATMAP_LEVELS = (0.5, 0.6, 0.7, 0.8, 0.85, 0.9, 0.95, 0.975, 1.0, 1.025, 1.05, 1.075, 1.1)
#: Node rows labelled on the voltage map besides the hub buses' (every n-th).
HEATMAP_LABEL_EVERY = 8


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
    """Hours as cells centred on their number, like the steps and the voltage map."""
    ax.set_xlim(-0.5, n_hours - 0.5)
    ax.set_xticks(range(0, n_hours, 4))
    ax.set_xlabel("Hour of day")


def _window(ax: Any, active: Sequence[bool] | None) -> None:
    """Shade the V2G window (the hours the hubs may act), whole hours."""
    if active is None:
        return
    hours = np.flatnonzero(np.asarray(active, dtype=bool))
    if hours.size:
        ax.axvspan(hours[0] - 0.5, hours[-1] + 0.5, **palette.WINDOW_STYLE)


def _hourly(ax: Any, series: Sequence[float], **style: Any) -> Any:
    """An hourly quantity as steps: one level per hour, so nothing seems to start early."""
    values = np.asarray(series, dtype=float)
    return ax.step(np.arange(len(values)), values, where="mid", **style)[0]


def _legend(fig: Any, ncols: int = 2) -> None:
    """One legend for the figure, above the axes: never over a curve, never clipped."""
    handles, labels = [], []
    for ax in fig.axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            if label not in labels:
                handles.append(handle)
                labels.append(label)
    if labels:
        fig.legend(handles, labels, loc="outside upper center", ncols=min(ncols, len(labels)))


def _controller(label: str, controllers: Mapping[str, str] | None) -> str:
    return (controllers or {}).get(label, label)


def profile_figure(
    load_multiplier: Sequence[float],
    participation: Sequence[float],
    v2g_active: Sequence[bool] | None = None,
    name: str = "",
) -> Any:
    """Fig. 2: the hourly load multiplier (left) and the EV participation rate (right)."""
    with _style():
        fig, ax = new_figure(2.3)
        _window(ax, v2g_active)
        _hourly(ax, load_multiplier, color=palette.NEUTRAL, label="load multiplier λ")
        ax.set_ylabel("Load multiplier λ")
        ax.set_ylim(0, max(float(np.max(load_multiplier)) * 1.1, 0.1))
        right = ax.twinx()
        right.grid(False)
        share = np.asarray(participation, dtype=float) * 100
        _hourly(right, share, color=palette.NEUTRAL, linestyle="--", label="EV participation")
        right.set_ylabel("EV participation, %")
        right.set_ylim(0, 100)
        _hour_axis(ax, len(share))
        _legend(fig)
        if name:
            ax.set_title(f"Profile: {name}")
    return fig


def mean_voltage_figure(
    runs: Mapping[str, Sequence[float]],
    baseline: Sequence[float] | None = None,
    v2g_active: Sequence[bool] | None = None,
    title: str = "",
    controllers: Mapping[str, str] | None = None,
) -> Any:
    """Figs. 3a-b / 4: feeder mean voltage per controller against the baseline, and the gain.

    ``runs`` maps a legend label to its hourly series; ``controllers`` maps a label to its
    controller's registry name (the colour key; default: the label itself).
    """
    with _style():
        panels = 2 if baseline is not None else 1
        fig, axes = new_figure(3.9 if panels == 2 else 2.7, panels)
        top = axes[0] if panels == 2 else axes
        _window(top, v2g_active)
        top.axhline(V_LIMITS[0], **palette.LIMIT_STYLE, label=f"{V_LIMITS[0]} pu")
        if baseline is not None:
            style = palette.line_style(palette.BASELINE)
            _hourly(top, baseline, label="baseline", zorder=3, **style)  # on top where equal
        for label, series in runs.items():
            _hourly(top, series, label=label, **palette.line_style(_controller(label, controllers)))
        top.set_ylabel("Mean voltage, pu")
        if title:
            top.set_title(title)
        if panels == 2:
            bottom = axes[1]
            _window(bottom, v2g_active)
            for label, series in runs.items():
                gain = (np.asarray(series) - np.asarray(baseline)) * 1000
                style = palette.line_style(_controller(label, controllers))
                _hourly(bottom, gain, label=label, **style)
            bottom.axhline(0, **palette.ZERO_STYLE)
            bottom.set_ylabel("Gain over baseline, mpu")
            _hour_axis(bottom, len(baseline))
        else:
            _hour_axis(top, len(next(iter(runs.values()), [0] * 24)))
        _legend(fig)
    return fig


def fleet_figure(
    runs: Mapping[str, Sequence[float]],
    ylabel: str,
    v2g_active: Sequence[bool] | None = None,
    controllers: Mapping[str, str] | None = None,
) -> Any:
    """Figs. 3c-d: one fleet quantity per hour (average SOC, plugged-in EVs) per controller.

    A label missing from ``controllers`` that is no controller name is drawn neutral grey
    (for example availability shared by every controller).
    """
    with _style():
        fig, ax = new_figure(2.7)
        _window(ax, v2g_active)
        n = 24
        for label, series in runs.items():
            n = len(series)
            name = _controller(label, controllers)
            known = controllers is None or label in controllers
            style = palette.line_style(name) if known else {"color": palette.NEUTRAL}
            _hourly(ax, series, label=label, **style)
        ax.set_ylabel(ylabel)
        _hour_axis(ax, n)
        _legend(fig)
    return fig


def hub_power_figure(
    buses: Sequence[str],
    p_kw: np.ndarray,
    q_kvar: np.ndarray,
    title: str = "",
    controller: str = "",
    ratings: tuple[float, float] | None = None,
) -> Any:
    """Per-hub delivered P and Q over the day (arrays hours x hubs), one small panel a hub.

    Every panel has the same scale; ``ratings`` (P kW, Q kvar) are drawn dashed. P > 0 is
    discharge into the grid, Q > 0 is reactive power delivered to it.
    """
    p, q = np.asarray(p_kw, dtype=float), np.asarray(q_kvar, dtype=float)
    with _style():
        fig, axes = new_figure(0.75 + 0.75 * len(buses), len(buses))
        axes = axes if len(buses) > 1 else [axes]
        tone = palette.color(controller) if controller else palette.NEUTRAL
        top = max(float(p.max(initial=0)), float(q.max(initial=0)), *(ratings or (1.0,)))
        low = min(float(p.min(initial=0)), float(q.min(initial=0)))  # < 0: charging, absorbing
        floor = -1.1 * max([-low, *(ratings or ())]) if low < 0 else -0.08 * top
        for i, (ax, bus) in enumerate(zip(axes, buses, strict=True)):
            _hourly(ax, p[:, i], color=tone, label="P, kW (> 0: discharge into the grid)")
            _hourly(ax, q[:, i], color=tone, linestyle=(0, (1.5, 1)), alpha=0.8,
                    label="Q, kvar (> 0: delivered to the grid)")  # fmt: skip
            if ratings is not None:
                rated = f"ratings {ratings[0]:g} kW, {ratings[1]:g} kvar"
                levels = [*ratings, *((-ratings[0], -ratings[1]) if low < 0 else ())]
                for level in levels:
                    ax.axhline(level, **palette.RATING_STYLE, label=rated)
            ax.axhline(0, **palette.ZERO_STYLE)
            ax.set_ylim(floor, 1.1 * top)
            ax.set_ylabel(f"hub {bus}")
        if title:
            axes[0].set_title(title)
        _hour_axis(axes[-1], p.shape[0])
        _legend(fig, ncols=1)
    return fig


def days_figure(
    days: Sequence[int],
    violation_hours: Sequence[float],
    end_soh: Sequence[float] | None = None,
    controller: str = "",
) -> Any:
    """A multi-day run (``simulate --days``): violation hours per day and the fleet's SOH."""
    tone = palette.color(controller) if controller else palette.NEUTRAL
    with _style():
        fig, axes = new_figure(3.2 if end_soh is not None else 2.0, 2 if end_soh is not None else 1)
        top = axes[0] if end_soh is not None else axes
        day = np.asarray(days, dtype=float)
        hours = np.asarray(violation_hours, dtype=float)
        top.step(day, hours, where="mid", color=tone)
        top.set_ylabel("Violation hours")
        top.set_ylim(0, max(float(hours.max()), 1.0) + 1)
        top.yaxis.get_major_locator().set_params(integer=True)
        if end_soh is not None:
            axes[1].plot(day, np.asarray(end_soh, dtype=float), color=tone)
            axes[1].set_ylabel("Fleet mean SOH")
        (axes[-1] if end_soh is not None else axes).set_xlabel("Day")
    return fig


def _node_ticks(node_names: Sequence[str], buses: Sequence[str]) -> tuple[list[float], list[str]]:
    """Tick positions and labels: each highlighted bus once (centred on its phases), and
    every n-th node where it does not crowd a bus label."""
    bus_of = [str(n).split(".")[0] for n in node_names]
    ticks: dict[float, str] = {}
    for bus in dict.fromkeys(str(b) for b in buses):
        rows = [i for i, b in enumerate(bus_of) if b == bus]
        if rows:
            ticks[(rows[0] + rows[-1]) / 2] = f"{bus} (hub)"
    gap = HEATMAP_LABEL_EVERY / 2
    for i in range(0, len(node_names), HEATMAP_LABEL_EVERY):
        if all(abs(i - t) >= gap for t in ticks):
            ticks[float(i)] = str(node_names[i])
    order = sorted(ticks)
    return order, [ticks[t] for t in order]


def heatmap_figure(
    voltages: np.ndarray,
    node_names: Sequence[str],
    title: str = "",
    hub_buses: Sequence[str] = (),
) -> Any:
    """Node x hour voltage map in fixed colour bands (:data:`HEATMAP_LEVELS`).

    The bands are the same for every run, so maps compare at a glance; they are fine around
    the 0.95 / 1.05 pu limits (marked on the colour bar) and reach down to 0.5 pu, below which
    a cell is black (a collapsed feeder). The hub buses are labelled, and every n-th node.
    """
    from matplotlib import colormaps
    from matplotlib.colors import BoundaryNorm

    v = np.asarray(voltages, dtype=float).T  # nodes x hours
    with _style():
        fig, ax = new_figure(4.6)
        levels = np.asarray(HEATMAP_LEVELS)
        cmap = (
            colormaps["RdBu"]
            .resampled(len(levels) - 1)
            .with_extremes(under="black", over="#1a1a66")
        )
        norm = BoundaryNorm(levels, cmap.N)
        image = ax.imshow(v, aspect="auto", cmap=cmap, norm=norm, interpolation="nearest")
        ticks, labels = _node_ticks(node_names, hub_buses)
        ax.set_yticks(ticks, labels)
        for tick in ax.get_yticklabels():
            if tick.get_text().endswith("(hub)"):
                tick.set_fontweight("bold")
        ax.set_ylabel("Node (feeder order)")
        ax.grid(False)
        _hour_axis(ax, v.shape[1])
        bar = fig.colorbar(image, ax=ax, pad=0.01, spacing="uniform", extend="both")
        bar.set_ticks([0.5, 0.7, 0.85, 0.95, 1.0, 1.05, 1.1])
        for limit in V_LIMITS:
            bar.ax.axhline(limit, color="black", lw=1.2)
        bar.set_label("Voltage, pu (black: below 0.5, collapse)")
        if title:
            ax.set_title(title)
    return fig


def training_figure(
    timesteps: Sequence[float],
    rewards: Sequence[float],
    window: int = 10,
    violation_rate: Sequence[float] | None = None,
) -> Any:
    """Episode reward over training (SB3 monitor file), with a moving average.

    The reward is each episode's sum (the monitor's ``r``), not a step's; ``violation_rate``
    (share of an episode's steps with a violation, 0..1) adds a panel on a 0-100 % scale.
    """
    with _style():
        panels = 1 if violation_rate is None else 2
        fig, axes = new_figure(2.5 if panels == 1 else 3.6, panels)
        top = axes if panels == 1 else axes[0]
        tone = palette.color("sac")
        t, r = np.asarray(timesteps, dtype=float), np.asarray(rewards, dtype=float)
        top.plot(t, r, color=tone, alpha=0.35, lw=0.8, label="each episode")
        n = max(1, min(window, len(r)))
        smooth = np.convolve(r, np.ones(n) / n, mode="valid")
        top.plot(t[n - 1 :], smooth, color=tone, label=f"mean of {n} episodes")
        top.set_ylabel("Episode reward (sum)")
        if violation_rate is not None:
            share = np.asarray(violation_rate, dtype=float) * 100
            axes[1].plot(t, share, color=tone, alpha=0.35, lw=0.8)
            axes[1].plot(t[n - 1 :], np.convolve(share, np.ones(n) / n, mode="valid"), color=tone)
            axes[1].set_ylim(-4, 104)  # the whole 0-100 % scale, a flat 100 % off the spine
            axes[1].set_yticks(range(0, 101, 25))
            axes[1].set_ylabel("Steps in violation, %")
        (axes if panels == 1 else axes[-1]).set_xlabel("Environment steps")
        _legend(fig)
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
