"""The OpenDSS feeder engine: the only module of v2gctl that imports opendssdirect.

One :class:`FeederEngine` owns one OpenDSS context (``dss.NewContext()``) for its whole life, so
several engines live side by side in one process and never share state. OpenDSS never frees a
context, so a recompile (``clear`` + ``compile``) reuses the engine's own (a context per compile
grew a training run by ~2 MB per episode), and a collected engine hands its context to the next
engine of the process (a pool), so building simulators in a loop stays flat too. The engine
compiles the master file once, without changing the working directory, adds the V2G hubs as
three-phase generators, and in the hot path sets the load multiplier and hub setpoints through
the direct API, solves, checks convergence after every solve, and recovers (a flat start, or
else a recompile, then a ramp of the setpoints up from zero) before it gives up with a
:class:`~v2gctl.errors.SolveError`.
"""

from __future__ import annotations

import math
import os
import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from v2gctl.errors import ConfigError, SolveError

#: Control iterations per solve (OpenDSS's ``maxcontroliter``, default 10). The IEEE 8500-node
#: feeder's regulators need 18 to 30 from a flat start; a generous limit costs nothing on feeders
#: that settle sooner (the loop stops when no control acts).
MAX_CONTROL_ITERATIONS = 100
#: Tap steps a regulator may move per control iteration (each RegControl's ``maxtapchange``):
#: ``None`` keeps the feeder's own (OpenDSS's default 16), which converges on IEEE 34, 123 and
#: 8500 with :data:`MAX_CONTROL_ITERATIONS` and keeps every published figure; 1, as the IEEE
#: 123 source's own run script sets, moves taps one step per iteration (same convergence here).
MAX_TAP_CHANGE: int | None = None

#: Steps of the setpoint ramp used to recover a diverged solve (fractions of the target).
RECOVERY_RAMP = (0.1, 0.25, 0.5, 0.75, 1.0)

#: OpenDSS contexts of engines that were garbage-collected, kept for the next engine of this
#: process: the engine library never returns a disposed context's memory (an IEEE 8500 circuit
#: is ~32 MB, so building simulators in a loop grew without bound), while ``clear`` + compile
#: into a reused context stays flat. Keyed by process id: a forked worker starts its own.
_FREE_CONTEXTS: dict[int, list[Any]] = {}


def _acquire_context() -> Any:
    """A cleared OpenDSS context: a pooled one if this process has one, else a new one."""
    free = _FREE_CONTEXTS.get(os.getpid())
    if free:
        ctx = free.pop()
        ctx.Text.Command("clear")
        return ctx
    import opendssdirect

    ctx = opendssdirect.NewContext()
    ctx.Basic.AllowChangeDir(False)
    return ctx


def _release_context(pid: int, ctx: Any) -> None:
    if pid == os.getpid():
        _FREE_CONTEXTS.setdefault(pid, []).append(ctx)


def _names(names: Sequence[str] | None) -> list[str]:
    """OpenDSS's element names, without its placeholder ``none`` for an empty list."""
    return [n for n in names or [] if n and n.lower() != "none"]


@dataclass(frozen=True)
class HubModel:
    """How OpenDSS models a hub's generator.

    ``model=1`` is constant P and Q. Below ``vminpu`` (and above ``vmaxpu``) OpenDSS turns the
    generator into a constant impedance, so at a deeply sagging bus it delivers less than its
    setpoint. OpenDSS's default ``vminpu=0.9`` reproduces the paper's single-hub rows (see
    ``docs/reproduction.md``); ``vminpu=0.5`` keeps the hub at its setpoint down to 0.5 pu.
    """

    vminpu: float = 0.9
    vmaxpu: float = 1.1
    model: int = 1

    def __post_init__(self) -> None:
        if not 0.0 < self.vminpu < 1.0:
            raise ConfigError(f"hub vminpu {self.vminpu} is outside the valid range (0, 1)")
        if not 1.0 < self.vmaxpu <= 2.0:
            raise ConfigError(f"hub vmaxpu {self.vmaxpu} is outside the valid range (1, 2]")
        if self.model not in (1, 2, 3, 4, 5, 6, 7):
            raise ConfigError(f"hub generator model {self.model} is not one of 1..7")


class FeederEngine:
    """A compiled OpenDSS circuit with optional V2G hub generators.

    Args:
        master: path to the OpenDSS master file.
        regulators: keep the RegControls (and CapControls) active; the paper's setup
            (default) holds every tap at neutral with ``controlmode=static`` and each
            RegControl disabled, and each CapControl too (capacitors stay in service).
        max_iterations: power-flow iteration limit (OpenDSS's default of 15 is too low at
            high load multipliers).
        tolerance: power-flow convergence tolerance in pu. OpenDSS's default 1e-4 leaves
            answers that depend on the starting point by ~1e-5 pu; 1e-6 makes them agree to
            ~1e-7 for a few more iterations.
        max_control_iterations: control-loop iteration limit per solve (regulators, capacitor
            controls); see :data:`MAX_CONTROL_ITERATIONS`.
        max_tap_change: tap steps each active regulator may move per control iteration; see
            :data:`MAX_TAP_CHANGE` (``None`` keeps each RegControl's own setting).
    """

    def __init__(
        self,
        master: str | Path,
        *,
        regulators: bool = False,
        max_iterations: int = 100,
        tolerance: float = 1e-6,
        max_control_iterations: int = MAX_CONTROL_ITERATIONS,
        max_tap_change: int | None = MAX_TAP_CHANGE,
    ) -> None:
        self.master = Path(master).resolve()
        self.regulators = regulators
        self.max_iterations = max_iterations
        self.tolerance = tolerance
        if not 1 <= max_control_iterations <= 10_000:
            raise ConfigError(
                f"max_control_iterations {max_control_iterations} must be in [1, 10000]"
            )
        if max_tap_change is not None and not 1 <= max_tap_change <= 32:
            raise ConfigError(f"max_tap_change {max_tap_change} must be in [1, 32] or None")
        self.max_control_iterations = max_control_iterations
        self.max_tap_change = max_tap_change
        self._hub_buses: tuple[str, ...] = ()
        self._hub_model = HubModel()
        self._load_mult = 1.0
        self._setpoints = np.zeros((0, 2))
        self._last_v: np.ndarray | None = None
        #: How many solves needed the recovery path (restart and ramp) and succeeded.
        self.recoveries = 0
        #: How many times the master file was compiled (once, unless the hub set changes after
        #: a solve, :meth:`recompile` is called, or a recovery from the flat start failed).
        self.compiles = 0
        self._dss: Any = None
        #: True from a compile until the first solve: hubs can then be added in place.
        self._pristine = False
        self._build()
        self.node_names: tuple[str, ...] = tuple(self._dss.Circuit.AllNodeNames())
        self.bus_names: tuple[str, ...] = tuple(self._dss.Circuit.AllBusNames())
        # A set for membership: three_phase_buses asks once per bus (quadratic on a tuple).
        self._bus_set = frozenset(self.bus_names)
        self._node_index = {name: i for i, name in enumerate(self.node_names)}

    # -- construction -------------------------------------------------------------------------
    def _build(self) -> None:
        """(Re)compile the circuit into the engine's context and re-create the hubs."""
        if self._dss is None:
            self._dss = _acquire_context()
            # Back to the pool when this engine is collected (not at interpreter exit).
            weakref.finalize(self, _release_context, os.getpid(), self._dss).atexit = False
            self._read_pu = _voltage_reader(self._dss)
            self._set_lam, self._solve, self._converged = _solution_calls(self._dss)
            self._write_gen = _generator_writer(self._dss)
        else:
            self._command("clear")
        self.compiles += 1
        self._command(f'compile "{self.master}"', what=f"compile {self.master}")
        if self._dss.Circuit.NumNodes() == 0:
            raise ConfigError(f"feeder {self.master} compiled to an empty circuit")
        regcontrols = _names(self._dss.RegControls.AllNames())
        if not self.regulators:
            # Capacitor controls are held too (capacitors stay as compiled, in service): on the
            # IEEE 8500 feeder their kvar-triggered switching otherwise oscillates against the
            # hubs' reactive power and the control loop never settles.
            for name in regcontrols:
                self._command(f"RegControl.{name}.enabled=no")
            for name in _names(self._dss.CapControls.AllNames()):
                self._command(f"CapControl.{name}.enabled=no")
            self._command("set controlmode=static")
        elif self.max_tap_change is not None:
            for name in regcontrols:
                self._command(f"RegControl.{name}.maxtapchange={self.max_tap_change}")
        self._command(f"set maxcontroliter={self.max_control_iterations}")
        self._dss.Solution.MaxIterations(self.max_iterations)
        self._dss.Solution.Convergence(self.tolerance)
        self._new_hub_generators()

    def _new_hub_generators(self) -> None:
        """Create the hubs' generators in the compiled (not yet solved) circuit."""
        model = self._hub_model
        for bus in self._hub_buses:
            kv = self.bus_kv_ll(bus)
            self._command(
                f"New Generator.{self._gen_name(bus)} bus1={bus} phases=3 kV={kv:.6g} "
                f"kW=0 kvar=0 model={model.model} vminpu={model.vminpu} vmaxpu={model.vmaxpu}"
            )
        self._gen_idx = {}
        names = [n.lower() for n in (self._dss.Generators.AllNames() or [])]
        for bus in self._hub_buses:
            self._gen_idx[bus] = names.index(self._gen_name(bus).lower()) + 1
        self._gen_order = [self._gen_idx[bus] for bus in self._hub_buses]
        self._dss.Solution.LoadMult(self._load_mult)
        self._last_v = None
        self._pristine = True
        #: λ of the system matrix OpenDSS holds (None: built at the next solve, at its λ).
        self._matrix_lam: float | None = None
        self._restarted = True

    def _command(self, text: str, *, what: str | None = None) -> None:
        try:
            self._dss.Text.Command(text)
        except Exception as exc:  # OpenDSS raises its own DSSException type
            raise ConfigError(f"OpenDSS rejected {what or text!r}: {exc}") from None

    @staticmethod
    def _gen_name(bus: str) -> str:
        return "v2ghub_" + bus.replace(".", "_")

    # -- circuit facts ------------------------------------------------------------------------
    def bus_nodes(self, bus: str) -> tuple[int, ...]:
        """Phase numbers present at a bus (e.g. ``(1, 2, 3)``)."""
        if self._dss.Circuit.SetActiveBus(bus) < 0 or bus.lower() not in self._bus_set:
            raise ConfigError(f"bus {bus!r} is not in feeder {self.master.name}")
        return tuple(int(n) for n in self._dss.Bus.Nodes())

    def bus_kv_ll(self, bus: str) -> float:
        """Line-to-line base voltage of a bus in kV, read from the circuit."""
        self.bus_nodes(bus)
        kv = float(self._dss.Bus.kVBase()) * np.sqrt(3.0)
        if kv <= 0:
            raise ConfigError(f"bus {bus!r} has no voltage base in feeder {self.master.name}")
        return kv

    def node_indices(self, bus: str) -> np.ndarray:
        """Positions of a bus's nodes in the voltage vector returned by :meth:`solve`."""
        return np.array(
            [self._node_index[f"{bus.lower()}.{n}"] for n in self.bus_nodes(bus)], dtype=int
        )

    def node_base_kv_ll(self) -> np.ndarray:
        """Each node's bus base voltage, line-to-line kV, in :attr:`node_names` order."""
        bus_kv = {}
        for bus in self.bus_names:
            self._dss.Circuit.SetActiveBus(bus)
            bus_kv[bus] = float(self._dss.Bus.kVBase()) * np.sqrt(3.0)
        return np.array([bus_kv[n.split(".")[0]] for n in self.node_names])

    def three_phase_buses(self) -> tuple[str, ...]:
        """Buses with phases 1, 2 and 3: where a three-phase hub can connect."""
        return tuple(b for b in self.bus_names if set(self.bus_nodes(b)) >= {1, 2, 3})

    # -- hubs ---------------------------------------------------------------------------------
    def add_hubs(self, buses: Sequence[str], model: HubModel | None = None) -> None:
        """Add one three-phase constant-PQ generator per bus (idle until given setpoints).

        On a freshly compiled engine without hubs (the usual case) the generators are added in
        place: the same commands as a compile with hubs, so no second compile. Otherwise the
        circuit is recompiled with the new hub set.
        """
        fresh = self._pristine and not self._hub_buses
        self._hub_buses = tuple(b.lower() for b in buses)
        self._hub_model = model or HubModel()
        self._setpoints = np.zeros((len(self._hub_buses), 2))
        if fresh:
            self._new_hub_generators()
        else:
            self._build()

    def recompile(self) -> None:
        """Compile afresh into the same context (hubs idle), e.g. after the master file changed.

        To make the next solve independent of earlier ones, :meth:`flat_start` is enough and
        a thousand times cheaper.
        """
        self._setpoints = np.zeros_like(self._setpoints)
        self._build()

    def flat_start(self, *, keep_system_matrix: bool = False) -> None:
        """Make the next solve start from OpenDSS's initial (flat) state, as after a compile.

        ``init`` resets the voltages to the flat start. OpenDSS builds its system matrix at the
        first solve after a compile and keeps it when λ changes through the API, and the
        answers depend on that matrix's λ in the last bits (~1e-7 pu); so when the next solve
        runs at another λ than the matrix's, ``set loadmult`` through the text interface has
        OpenDSS rebuild it there. Together they cost microseconds where :meth:`recompile` costs
        milliseconds, and the next solve is bit-identical to a freshly compiled engine's with
        the same hubs and setpoints (tested), so a day's or an episode's numbers do not depend
        on what the engine solved before it. A day that starts at the matrix's λ (every day of
        one profile) pays for no rebuild.

        ``keep_system_matrix``: ``init`` only, the matrix of an earlier λ kept: what the
        fleet-day env did when its shipped policy was trained, so that retraining it stays
        bit-identical.
        """
        self._command("init")
        self._restarted = self._restarted or not keep_system_matrix
        self._last_v = None

    def _flat_restart(self) -> None:
        """A flat start that rebuilds the system matrix whatever its λ: a failed solve may
        have left it unusable (a flat start on it alone does not recover)."""
        self.flat_start()
        self._matrix_lam = math.nan  # equal to no λ

    def _match_fresh_matrix(self) -> None:
        """Before the first solve after a flat start: the system matrix a compile would build."""
        self._restarted = False
        if self._matrix_lam is not None and self._matrix_lam != self._load_mult:
            self._command(f"set loadmult={self._load_mult!r}")
            self._dss.Solution.LoadMult(self._load_mult)  # exactly λ, whatever the text parsed
        self._matrix_lam = self._load_mult

    @property
    def _setpoints(self) -> np.ndarray:
        """Rows of (kW, kvar) the hubs were last given."""
        return self._setpoint_array

    @_setpoints.setter
    def _setpoints(self, value: np.ndarray) -> None:
        self._setpoint_array = value
        # The same as [P list, Q list]: what set_hub_setpoints compares a request with.
        self._setpoint_lists = value.T.tolist()
        self._any_setpoint = any(value.ravel().tolist())

    @property
    def hubs_idle(self) -> bool:
        """Whether every hub's setpoint is zero (either sign): setting zeros changes nothing,
        and the hubs deliver nothing."""
        return not self._any_setpoint

    @property
    def hub_buses(self) -> tuple[str, ...]:
        return self._hub_buses

    @property
    def load_multiplier(self) -> float:
        return self._load_mult

    def set_load_multiplier(self, value: float) -> None:
        """Scale every load's P and Q (the paper's λ)."""
        if float(value) != self._load_mult:
            self._last_v = None
        self._load_mult = float(value)
        self._set_lam(self._load_mult)

    def set_hub_setpoints(self, p_kw: Sequence[float], q_kvar: Sequence[float]) -> None:
        """Active (kW) and reactive (kvar) setpoint of every hub; positive = into the grid."""
        # Unchanged setpoints (idle hubs, a settled controller) are the common case: Python
        # lists compare a few hubs several times faster than numpy, with the same == (-0.0 ==
        # 0.0, nan != nan); anything else (a scalar to broadcast, a bad shape) goes on below.
        p, q = np.asarray(p_kw, dtype=float), np.asarray(q_kvar, dtype=float)
        asked = [p.tolist(), q.tolist()]
        if asked == self._setpoint_lists:
            return
        if p.shape == q.shape == (len(self._gen_order),):
            # One value per hub: lists that differ hold a value whose == differs, so the
            # arrays differ too. The lists kept are these; the generators get their floats.
            new = np.empty_like(self._setpoints)
            new[:, 0], new[:, 1] = p, q
            self._last_v = None
            self._setpoint_array, self._setpoint_lists = new, asked
            self._any_setpoint = any(asked[0]) or any(asked[1])
            write = self._write_gen
            for idx, p_one, q_one in zip(self._gen_order, *asked, strict=True):
                write(idx, p_one, q_one)
            return
        new = np.empty_like(self._setpoints)
        new[:, 0], new[:, 1] = p_kw, q_kvar
        if (new == self._setpoints).all():
            return
        self._last_v = None
        self._setpoints = new
        self._apply(new)

    def set_hub_setpoint(self, index: int, p_kw: float, q_kvar: float) -> None:
        """One hub's active and reactive setpoint, the others unchanged: a finite-difference
        probe moves one hub at a time, and writing one generator costs a fifth of five."""
        if self._setpoints[index, 0] == p_kw and self._setpoints[index, 1] == q_kvar:
            return
        self._last_v = None
        new = self._setpoints.copy()
        new[index] = p_kw, q_kvar
        self._setpoints = new  # through the setter: the kept lists and hubs_idle follow
        self._write_gen(self._gen_order[index], float(p_kw), float(q_kvar))

    def solve_probe(self, index: int, p_kw: float, q_kvar: float) -> np.ndarray:
        """The voltages with hub ``index`` at (``p_kw``, ``q_kvar``) for one solve, its
        setpoint then back: a finite-difference probe. The same OpenDSS calls as
        :meth:`set_hub_setpoint` there, :meth:`solve` and back (so the same bits, and the
        next solve starts from the probe's state), without their bookkeeping: a Jacobian
        is one probe per hub and quantity, most of the oracle's solves."""
        p0, q0 = self._setpoint_lists[0][index], self._setpoint_lists[1][index]
        if p_kw == p0 and q_kvar == q0:  # nothing moves: solve()'s own path (it may not solve)
            return self.solve()
        self._last_v = None
        gen = self._gen_order[index]
        self._write_gen(gen, float(p_kw), float(q_kvar))
        v = self._voltages() if self._try_solve() else np.array([])
        if not v.size:  # the recovery ramps to the probe: it must be the setpoint
            self.set_hub_setpoint(index, p_kw, q_kvar)
            v = self._recover()
            self.set_hub_setpoint(index, p0, q0)
            return v
        self._write_gen(gen, float(p0), float(q0))
        return v

    def _apply(self, setpoints: np.ndarray) -> None:
        # Python floats from one tolist: iterating numpy rows made a step's setpoints cost
        # as much as the floor's whole API calls.
        write = self._write_gen
        for idx, (p, q) in zip(self._gen_order, setpoints.tolist(), strict=True):
            write(idx, p, q)

    def hub_output(self) -> np.ndarray:
        """What each hub really delivers after the last solve: rows of (kW, kvar) into the grid."""
        out = np.zeros((len(self._hub_buses), 2))
        if not self._any_setpoint:  # np.any, cheaper for a few hubs
            return out  # idle generators inject exactly nothing
        for i, bus in enumerate(self._hub_buses):
            self._dss.Circuit.SetActiveElement(f"Generator.{self._gen_name(bus)}")
            powers = self._dss.CktElement.Powers()
            out[i, 0] = -sum(powers[0:6:2])
            out[i, 1] = -sum(powers[1:6:2])
        return out

    # -- solving ------------------------------------------------------------------------------
    def _try_solve(self) -> bool:
        self._pristine = False
        if self._restarted:
            self._match_fresh_matrix()
        try:
            self._solve()
        except Exception:  # control-loop overflow (#485) is the one failure that raises
            return False
        return self._converged()

    def _voltages(self) -> np.ndarray:
        v = self._read_pu()
        # A finite sum proves every entry finite (nan and inf propagate); only an overflow of
        # huge finite values needs the elementwise check.
        if not (math.isfinite(_add(v)) or np.isfinite(v).all()):
            return np.array([])
        return v

    def solve(self) -> np.ndarray:
        """Solve the power flow and return every node's voltage magnitude in per unit.

        The order is :attr:`node_names`. Nothing changed since the last solve: the last
        voltages are returned without solving again. A failed solve is retried by recompiling the
        circuit and ramping the hub setpoints up from zero at the same load multiplier;
        if that fails too a :class:`SolveError` names the load multiplier and setpoints.
        """
        if self._last_v is not None:
            return self._last_v.copy()
        if self._try_solve():
            v = self._voltages()
            if v.size:
                self._last_v = v
                return v.copy()
        v = self._recover()
        self._last_v = v
        return v.copy()

    def _recover(self) -> np.ndarray:
        """Restart and ramp the setpoints up from zero: first from the flat start (bit-identical
        to a fresh compile, and a thousand times cheaper), then, should that fail too, from a
        real recompile."""
        target = self._setpoints.copy()
        for restart in (self._flat_restart, self._build):
            restart()
            if self._ramp_to(target):
                self._setpoints = target
                self.recoveries += 1
                return self._voltages()
        setpoints = ", ".join(
            f"{bus}: {p:.1f} kW / {q:.1f} kvar"
            for bus, (p, q) in zip(self._hub_buses, target, strict=True)
        )
        # Leave the engine usable: a fresh circuit with idle hubs.
        self._build()
        self._setpoints = np.zeros_like(target)
        raise SolveError(
            f"power flow did not converge at load multiplier {self._load_mult:g}"
            + (f" with hub setpoints {setpoints}" if setpoints else "")
            + f" (after recompiling and ramping; max_iterations={self.max_iterations}, "
            f"max_control_iterations={self.max_control_iterations})"
        )

    def _ramp_to(self, target: np.ndarray) -> bool:
        """Solve at rising fractions of ``target`` (zero first); False at the first failure."""
        for fraction in (0.0, *RECOVERY_RAMP):
            self._apply(target * fraction)
            if not self._try_solve() or not self._voltages().size:
                return False
        return True


#: ``ndarray.sum()`` without its Python layer (the same reduction).
_add = np.add.reduce


def _solution_calls(
    dss: Any,
) -> tuple[Callable[[float], Any], Callable[[], Any], Callable[[], bool]]:
    """(set λ, solve, converged?) of the context ``dss``: the engine library's calls with its
    error check, as opendssdirect's ``Solution.LoadMult``, ``Solve`` and ``Converged`` make
    them, without their argument handling (a day makes a hundred of each). Falls back to the
    public calls where the internals differ."""
    solution = dss.Solution
    try:
        lib, check = solution._lib, solution._check_for_error
        set_lam, solve, converged = (
            lib.Solution_Set_LoadMult,
            lib.Solution_Solve,
            lib.Solution_Get_Converged,
        )
    except AttributeError:
        return solution.LoadMult, solution.Solve, lambda: bool(solution.Converged())
    return (
        lambda value: check(set_lam(value)),
        lambda: check(solve()),
        lambda: check(converged()) != 0,
    )


def _generator_writer(dss: Any) -> Callable[[int, float, float], None]:
    """``write(idx, kW, kvar)``: generator ``idx`` made active and given its kW, then its
    kvar, as opendssdirect's ``Generators.Idx``, ``kW`` and ``kvar`` make them (the same
    library calls and error checks) without their argument handling. Falls back to the
    public calls where the internals differ."""
    gens = dss.Generators
    try:
        lib, check = gens._lib, gens._check_for_error
        set_idx, set_kw, set_kvar = gens._Set_idx, lib.Generators_Set_kW, lib.Generators_Set_kvar
    except AttributeError:

        def public(idx: int, p: float, q: float) -> None:
            gens.Idx(idx)
            gens.kW(p)
            gens.kvar(q)

        return public

    def write(idx: int, p: float, q: float) -> None:
        check(set_idx(idx))
        check(set_kw(p))
        check(set_kvar(q))

    return write


def _voltage_reader(dss: Any) -> Callable[[], np.ndarray]:
    """``Circuit.AllBusMagPu()`` as a float64 array, read straight from the engine's result
    buffer (a copy): opendssdirect's public call builds a Python list of it first, which cost
    ~5 µs of a ~40 µs solve. Falls back to the public call where its internals differ."""
    circuit = dss.Circuit
    try:
        fill, check = circuit._lib.Circuit_Get_AllBusVmagPu_GR, circuit._check_for_error
        read = circuit._api_util.get_float64_gr_array
    except AttributeError:
        return lambda: np.asarray(circuit.AllBusMagPu(), dtype=float)

    def read_pu() -> np.ndarray:
        check(fill())
        return read()

    return read_pu
