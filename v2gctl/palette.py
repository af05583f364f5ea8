"""One colour per controller in every figure, colour-blind safe, and neutral limit lines.

The colours are Okabe & Ito's (2008) set, which stays distinguishable under the common colour
vision deficiencies and in greyscale print. A controller keeps its colour across figures and
runs (a reader learns it once); a plugin controller gets a colour of its own from its name
(a stable hash, not Python's salted ``hash``). Limit lines, the baseline's dashes and the V2G
window are black or grey so they never share a controller's colour.
"""

from __future__ import annotations

import zlib
from typing import Any

#: Okabe-Ito, without black (the baseline's) and yellow (too light on white).
_OKABE_ITO = {
    "blue": "#0072B2",
    "orange": "#E69F00",
    "green": "#009E73",
    "purple": "#CC79A7",
    "vermillion": "#D55E00",
    "sky": "#56B4E9",
}
BASELINE = "none"
#: The built-in controllers; ``none`` is the baseline, drawn black and dashed.
CONTROLLER_COLORS: dict[str, str] = {
    BASELINE: "#000000",
    "droop": _OKABE_ITO["blue"],
    "sac": _OKABE_ITO["orange"],
    "droop-coord": _OKABE_ITO["green"],
    "oracle": _OKABE_ITO["purple"],
}
#: Colours left for plugin controllers, picked by name.
_SPARE = (_OKABE_ITO["vermillion"], _OKABE_ITO["sky"])
#: Lines that are not a controller: the 0.95 / 1.05 pu limits, ratings, zero.
LIMIT_STYLE: dict[str, Any] = {"color": "0.35", "linestyle": ":", "linewidth": 0.9}
RATING_STYLE: dict[str, Any] = {"color": "0.45", "linestyle": "--", "linewidth": 0.8}
ZERO_STYLE: dict[str, Any] = {"color": "black", "linewidth": 0.6}
#: The V2G window's shading.
WINDOW_STYLE: dict[str, Any] = {"color": "0.5", "alpha": 0.12, "linewidth": 0}
#: Quantities that belong to no controller (the day profile, availability).
NEUTRAL = "0.25"


def color(controller: str) -> str:
    """The colour of ``controller`` (a registry name) in every figure."""
    if controller in CONTROLLER_COLORS:
        return CONTROLLER_COLORS[controller]
    return _SPARE[zlib.crc32(controller.encode("utf-8")) % len(_SPARE)]


def line_style(controller: str) -> dict[str, Any]:
    """Keyword arguments for a controller's line: its colour; the baseline also dashed."""
    style: dict[str, Any] = {"color": color(controller)}
    if controller == BASELINE:
        style["linestyle"] = "--"
    return style
