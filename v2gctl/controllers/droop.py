"""Volt-Var / Volt-Watt droop: the paper's decentralised baseline.

Each hub reads one voltage and looks up its normalised requests on two piecewise-linear
curves: ``a_Q = VV(v)`` (Volt-Var) and ``a_P = VW(v)`` (Volt-Watt). Both inject at low voltage
and absorb at high voltage; the paper's curves are 0 inside the deadband 0.98-1.02 pu and
saturate at +1 at 0.90 pu and -1 at 1.10 pu. Curve values are fractions of the hub's rating
(``a_Q * q_max_kvar``, ``a_P * p_max_kw``).

The voltage a hub reacts to is its ``signal``:

* ``local-mean`` (the default of ``droop``): the mean of the hub bus's phase magnitudes
  (``Observation.hub_voltages_pu``) - a plain local inverter, no communication;
* ``local-min``: the lowest phase at the hub's bus (still local, reacts to the worst phase);
* ``feeder-min`` / ``feeder-mean``: the lowest / mean node voltage of the whole feeder, the same
  for every hub. This needs communication; ``droop-coord`` is ``droop`` with ``feeder-min``,
  the reading of the paper's "Droop (coord.)" row that is closest to its Table II
  (see docs/droop.md).

Because each hub's voltage depends on every hub's injection, the controller is
``closed_loop``: the simulator re-evaluates it within the hour until the requests settle.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from v2gctl.controllers.base import Controller, ControllerContext, Observation
from v2gctl.errors import ConfigError


def _numpy_interp() -> Callable[..., np.ndarray]:
    """numpy's compiled ``interp`` (what ``np.interp`` calls for real points, without its
    Python layer); ``np.interp`` itself where numpy's internals differ."""
    try:
        from numpy._core.multiarray import interp
    except ImportError:
        return np.interp
    return interp


_interp = _numpy_interp()


@dataclass(frozen=True)
class Curve:
    """A piecewise-linear curve y(v): voltages in pu (non-decreasing), y in [-1, 1].

    Beyond its first and last points the curve is flat (saturation).
    """

    v: tuple[float, ...]
    y: tuple[float, ...]

    def __post_init__(self) -> None:
        # np.interp's arrays of the points, made once: a closed-loop day calls the curves
        # about two thousand times (the same float64 arrays np.interp would convert).
        object.__setattr__(self, "_points", (np.array(self.v, float), np.array(self.y, float)))

    def __call__(self, v: np.ndarray) -> np.ndarray:
        return _interp(v, *self._points)

    @classmethod
    def parse(cls, text: str, *, what: str = "curve") -> Curve:
        """``"0.90:1,0.98:0,1.02:0,1.10:-1"`` (voltage:value pairs) as a checked curve."""
        points = []
        for item in text.split(","):
            v, sep, y = item.partition(":")
            try:
                if not sep:
                    raise ValueError
                points.append((float(v), float(y)))
            except ValueError:
                raise ConfigError(
                    f"{what} point {item.strip()!r} in {text!r} is not VOLTAGE:VALUE; "
                    "valid: e.g. 0.90:1,0.98:0,1.02:0,1.10:-1"
                ) from None
        return cls.from_points(points, what=what, source=text)

    @classmethod
    def from_points(
        cls, points: list[tuple[float, float]], *, what: str = "curve", source: str = ""
    ) -> Curve:
        src = source or ",".join(f"{v}:{y}" for v, y in points)
        if len(points) < 2:
            raise ConfigError(f"{what} {src!r} needs at least two VOLTAGE:VALUE points")
        for v, y in points:
            if not 0.5 <= v <= 1.5 or not -1.0 <= y <= 1.0:
                raise ConfigError(
                    f"{what} point {v}:{y} is outside the valid range "
                    "(voltage 0.5-1.5 pu, value -1..1)"
                )
        for (v0, y0), (v1, y1) in itertools.pairwise(points):
            if v1 < v0 or (v1 == v0 and y1 != y0):
                raise ConfigError(
                    f"{what} {src!r}: voltages must increase (a repeated voltage must repeat "
                    "its value)"
                )
            if y1 > y0:
                raise ConfigError(
                    f"{what} {src!r} rises from {v0}:{y0} to {v1}:{y1}; a droop curve must "
                    "not increase with voltage (inject at low, absorb at high voltage)"
                )
        return cls(tuple(v for v, _ in points), tuple(y for _, y in points))

    def text(self) -> str:
        return ",".join(f"{v:g}:{y:g}" for v, y in zip(self.v, self.y, strict=True))


#: The paper's curves: deadband ±0.02 pu around 1.0, saturation at 0.90 / 1.10 pu.
PAPER = Curve((0.90, 0.98, 1.02, 1.10), (1.0, 0.0, 0.0, -1.0))
#: Volt-Var presets (Volt-Watt stays the paper's: IEEE 1547's Volt-Watt only curtails).
PRESETS: dict[str, Curve] = {
    "paper": PAPER,
    # IEEE 1547-2018 Category A default Volt-Var.
    "ieee1547-a": Curve((0.90, 1.0, 1.0, 1.10), (0.25, 0.0, 0.0, -0.25)),
    # IEEE 1547-2018 Category B default Volt-Var.
    "ieee1547-b": Curve((0.92, 0.98, 1.02, 1.08), (0.44, 0.0, 0.0, -0.44)),
}
MODES = ("volt-var-volt-watt", "volt-var", "volt-watt")
SIGNALS = ("local-mean", "local-min", "feeder-min", "feeder-mean")
LOOPS = ("closed", "open")


def _choice(key: str, value: str, valid: tuple[str, ...] | list[str]) -> str:
    if value not in valid:
        raise ConfigError(f"droop option {key}={value!r} is not valid; valid: {', '.join(valid)}")
    return value


def _number(key: str, value: str, low: float, high: float) -> float:
    try:
        x = float(value)
    except ValueError:
        x = float("nan")
    if not low < x <= high:
        raise ConfigError(f"droop option {key}={value!r} must be a number in ({low:g}, {high:g}]")
    return x


class Droop(Controller):
    """Autonomous Volt-Var / Volt-Watt droop at every hub (the paper's baseline).

    Options (``--option KEY=VALUE``):
        curve: Volt-Var preset, ``paper`` (default), ``ieee1547-a`` or ``ieee1547-b``.
        vv, vw: explicit Volt-Var / Volt-Watt curves, ``V:VALUE,V:VALUE,...`` (pu, -1..1).
        mode: ``volt-var-volt-watt`` (default), ``volt-var`` (P = 0) or ``volt-watt`` (Q = 0).
        signal: the voltage each hub reacts to (see the module docstring).
        damping: closed-loop step size in (0, 1]; tolerance: convergence tolerance in (0, 0.1].
    """

    OPTIONS: ClassVar[tuple[str, ...]] = (
        "curve",
        "vv",
        "vw",
        "mode",
        "signal",
        "loop",
        "damping",
        "tolerance",
    )
    DEFAULT_SIGNAL: ClassVar[str] = "local-mean"
    closed_loop = True
    damping = 0.5
    tolerance = 1e-4
    description = "local Volt-Var/Volt-Watt droop at each hub (paper curves; deadband ±0.02 pu)"

    def __init__(self, context: ControllerContext, **options: str) -> None:
        self.context = context
        unknown = sorted(set(options) - set(self.OPTIONS))
        if unknown:
            raise ConfigError(
                f"{type(self).__name__} has no option {unknown[0]!r}; "
                f"valid options: {', '.join(self.OPTIONS)}"
            )
        self.options: Mapping[str, str] = dict(options)
        preset = _choice("curve", options.get("curve", "paper"), list(PRESETS))
        self.volt_var = (
            Curve.parse(options["vv"], what="vv curve") if "vv" in options else PRESETS[preset]
        )
        self.volt_watt = Curve.parse(options["vw"], what="vw curve") if "vw" in options else PAPER
        self.mode = _choice("mode", options.get("mode", MODES[0]), MODES)
        self.signal = _choice("signal", options.get("signal", self.DEFAULT_SIGNAL), SIGNALS)
        loop = _choice("loop", options.get("loop", "closed"), LOOPS)
        self.closed_loop = loop == "closed"
        if "damping" in options:
            self.damping = _number("damping", options["damping"], 0.0, 1.0)
        if "tolerance" in options:
            self.tolerance = _number("tolerance", options["tolerance"], 0.0, 0.1)

    def signal_voltages(self, observation: Observation) -> np.ndarray:
        """The voltage (pu) each hub reacts to, shape ``(n_hubs,)``."""
        if self.signal == "local-mean":
            return np.asarray(observation.hub_voltages_pu, dtype=float)
        v = np.asarray(observation.node_voltages_pu, dtype=float)
        n = self.context.n_hubs
        if self.signal == "local-min":
            return np.array([v[idx].min() for idx in self.context.hub_node_indices])
        if self.signal == "feeder-min":
            return np.full(n, v.min())
        return np.full(n, v.mean())

    def act(self, observation: Observation) -> np.ndarray:
        v = self.signal_voltages(observation)
        # Columns (a_P, a_Q), as np.column_stack would stack them, at a fraction of its cost.
        action = np.zeros((len(v), 2))
        if self.mode != "volt-var":
            action[:, 0] = self.volt_watt(v)
        if self.mode != "volt-watt":
            action[:, 1] = self.volt_var(v)
        return action


class CoordinatedDroop(Droop):
    """The same curves, every hub reacting to the feeder's lowest node voltage."""

    DEFAULT_SIGNAL = "feeder-min"
    description = "droop on the feeder-minimum voltage (one reading of the paper's 'coord.' row)"
