"""The controller protocol: what a v2gctl controller is given and what it must return.

A third party writes a controller by subclassing :class:`Controller` (or matching its shape),
and registering the class under the entry-point group ``v2gctl.controllers``::

    [project.entry-points."v2gctl.controllers"]
    mine = "my_package.module:MyController"

Life cycle, for every simulated day:

1. ``MyController(context, **options)`` - once per scenario. ``context`` is a
   :class:`ControllerContext` (hubs and ratings, node names, feeder, profile, seed);
   ``options`` are the ``--option KEY=VALUE`` strings from the command line.
2. ``reset(seed)`` - before each day (or episode), with the scenario's seed.
3. ``act(observation)`` - once per control step (an hour) inside the V2G window, with an
   :class:`Observation`. It returns a real-valued array of shape exactly ``(n_hubs, 2)``:
   row ``h`` is hub ``h``'s normalised requests ``a_P, a_Q`` in [-1, 1] (the paper's action
   space); with one hub a flat ``(2,)`` array ``[a_P, a_Q]`` is accepted too. The hub requests
   ``P_req = a_P * p_max_kw`` and ``Q_req = a_Q * q_max_kvar``; positive means into the grid
   (discharging EVs, injecting vars). Finite values outside [-1, 1] are clipped. Any other
   shape (a ``(2, n_hubs)`` P-row/Q-row array included), NaN or inf, a non-numeric value or an
   exception stops the run: exit 4, naming the controller and the hour.

The arrays a controller is given (the context's profile and node indices, the observation's
voltages and fleet) are read-only: they are shared with the simulator and with every other
controller of a comparison, so an in-place edit (``shape /= shape.max()``) raises instead of
changing the day. Copy an array (``np.array(x)``) to work on it.

A controller with ``closed_loop = True`` (a local droop, say) is called again within the hour
on the voltages that its last request produced, until its requests settle: the simulator
iterates ``a <- a + damping * (act(obs(a)) - a)`` until ``max |act(obs(a)) - a| < tolerance``.
"""

from __future__ import annotations

import abc
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from v2gctl.hubs import Hub
from v2gctl.profiles import DayProfile, read_only


def _freeze(obj: object, *names: str) -> None:
    """Replace the named array fields of a frozen dataclass by read-only views."""
    for name in names:
        value = getattr(obj, name)
        if value is not None:
            object.__setattr__(obj, name, read_only(value))


@dataclass(frozen=True)
class ControllerContext:
    """What a controller knows about its scenario when it is built."""

    hubs: tuple[Hub, ...]
    #: Node names (``bus.phase``) in the order of :attr:`Observation.node_voltages_pu`.
    node_names: tuple[str, ...]
    #: For each hub, the positions of its bus's nodes in the voltage vector.
    hub_node_indices: tuple[np.ndarray, ...]
    #: Absolute path of the OpenDSS master file.
    feeder: str
    profile: DayProfile | None = None
    ev_constraints: bool = False
    seed: int = 0
    #: Length of a control step in hours.
    dt_h: float = 1.0
    #: The scenario's hub generator ``vminpu`` (below it OpenDSS delivers less than asked).
    hub_vminpu: float = 0.9
    #: Whether the feeder's RegControls are active (the paper's setup holds them at neutral).
    regulators: bool = False
    #: The fleet (shipped name or TOML path) behind the hubs when ``ev_constraints`` is on.
    fleet: str = "default"
    #: Anything else a built-in needs (e.g. a factory for a private feeder engine).
    extras: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        indices = tuple(read_only(np.asarray(i)) for i in self.hub_node_indices)
        object.__setattr__(self, "hub_node_indices", indices)

    @property
    def n_hubs(self) -> int:
        return len(self.hubs)

    @property
    def hub_buses(self) -> tuple[str, ...]:
        return tuple(h.bus for h in self.hubs)


@dataclass(frozen=True)
class FleetView:
    """The fleet as a controller may see it (EV constraints on): one view holding per-hub
    arrays, each of shape ``(n_hubs,)`` and indexed like ``context.hubs``."""

    #: EVs plugged in at each hub now.
    plugged_in: np.ndarray
    #: Mean state of charge (0-1) of each hub's EVs.
    mean_soc: np.ndarray
    #: Battery power the plugged-in EVs can discharge now, kW (battery side).
    p_discharge_avail_kw: np.ndarray
    #: Battery power the plugged-in EVs can absorb now, kW (battery side).
    p_charge_avail_kw: np.ndarray

    def __post_init__(self) -> None:
        _freeze(self, *_FLEET_FIELDS)

    @classmethod
    def deferred(cls, compute: Callable[[], FleetView]) -> FleetView:
        """A view whose arrays ``compute()`` gives when one is first read.

        The simulator hands every controller a view each hour, and most (``none``, a local
        droop) never read it: the fleet's power capability behind it is then computed once
        for the whole day instead of hour by hour. ``compute`` must give the same view
        whenever it is called (the fleet keeps the hour's state for it).
        """
        return _DeferredFleetView(compute)


#: The array fields of :class:`FleetView`.
_FLEET_FIELDS = ("plugged_in", "mean_soc", "p_discharge_avail_kw", "p_charge_avail_kw")


class _DeferredFleetView(FleetView):
    """:meth:`FleetView.deferred`: the fields are filled in on first access (a field not yet
    in the instance's ``__dict__`` falls through to ``__getattr__``)."""

    def __init__(self, compute: Callable[[], FleetView] | None = None, /, **fields: object) -> None:
        if compute is None:  # fields given (``dataclasses.replace``): a plain view
            FleetView.__init__(self, **fields)  # type: ignore[arg-type]
        else:  # no fields yet (one a control step: the dict write, not object.__setattr__)
            self.__dict__["_compute"] = compute

    def __getattr__(self, name: str) -> np.ndarray:
        if name not in _FLEET_FIELDS:
            raise AttributeError(name)
        view = self._compute()
        for field_name in _FLEET_FIELDS:
            object.__setattr__(self, field_name, getattr(view, field_name))
        return getattr(view, name)

    def __reduce__(self) -> tuple:  # copies and pickles are plain views
        return (FleetView, tuple(getattr(self, f) for f in _FLEET_FIELDS))


@dataclass(frozen=True)
class Observation:
    """One control step's measurements."""

    hour: int
    load_multiplier: float
    #: Every node's voltage magnitude in per unit, ordered as ``context.node_names``.
    node_voltages_pu: np.ndarray
    #: Each hub's bus voltage: the mean of its phases' per-unit magnitudes.
    hub_voltages_pu: np.ndarray
    fleet: FleetView | None = None
    #: 0 for the first call in an hour, then 1, 2, ... for closed-loop re-evaluations.
    iteration: int = 0

    def __init__(
        self,
        hour: int,
        load_multiplier: float,
        node_voltages_pu: np.ndarray,
        hub_voltages_pu: np.ndarray,
        fleet: FleetView | None = None,
        iteration: int = 0,
    ) -> None:
        """The dataclass's ``__init__`` (the arrays as read-only views, as :func:`_freeze`
        makes them), writing the instance dict at once: the simulator builds one per control
        step, and a frozen dataclass's per-field ``object.__setattr__`` cost more than the
        rest of the step's bookkeeping."""
        fields = self.__dict__
        fields["hour"] = hour
        fields["load_multiplier"] = load_multiplier
        fields["node_voltages_pu"] = (
            None if node_voltages_pu is None else read_only(node_voltages_pu)
        )
        fields["hub_voltages_pu"] = None if hub_voltages_pu is None else read_only(hub_voltages_pu)
        fields["fleet"] = fleet
        fields["iteration"] = iteration


class Controller(abc.ABC):
    """Base class of every controller (built-in or plugin)."""

    #: Re-evaluate within each hour until the requests settle (see the module docstring).
    closed_loop: ClassVar[bool] = False
    #: Step size of the closed-loop iteration, in (0, 1].
    damping: float = 0.5
    #: Convergence tolerance of the closed-loop iteration on the normalised requests.
    tolerance: float = 1e-4
    #: One line shown by ``v2gctl controllers``.
    description: ClassVar[str] = ""

    def __init__(self, context: ControllerContext, **options: str) -> None:
        self.context = context
        if options:
            raise_unknown_options(type(self).__name__, options, ())

    def reset(self, seed: int | None = None) -> None:  # noqa: B027 - optional hook
        """Start a new day or episode."""

    @abc.abstractmethod
    def act(self, observation: Observation) -> np.ndarray:
        """Normalised requests, shape ``(n_hubs, 2)`` (``(2,)`` for one hub): columns a_P and
        a_Q in [-1, 1]."""


def raise_unknown_options(owner: str, options: Mapping[str, str], valid: tuple[str, ...]) -> None:
    """Reject controller options that the controller does not take."""
    from v2gctl.errors import ConfigError

    unknown = sorted(set(options) - set(valid))
    if unknown:
        allowed = ", ".join(valid) if valid else "none"
        raise ConfigError(f"{owner} has no option {unknown[0]!r}; valid options: {allowed}")
