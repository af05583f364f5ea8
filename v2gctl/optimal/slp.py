"""One hour's optimal dispatch by successive linear programming (SLP) on OpenDSS.

Decision: every hub's setpoints ``x = [P_1..P_n, Q_1..Q_n]`` (kW, kvar, into the grid).
Lexicographic objective, both stages linear programmes solved by HiGHS around the present
point with the sensitivities of :mod:`~v2gctl.optimal.sensitivity`:

1. the *violation*: the hourly feeder mean's shortfall below ``target`` (the paper's
   violation hour is defined by that mean) plus every node's excess over its cap
   (``max(1.05, its idle voltage)``: a node the hubs did not push up is not their doing);
2. the *cost*: the battery energy the dispatch draws (:class:`HourLimits` says how).

Each iterate is checked with a full OpenDSS solve and kept only if it is really better
(a trust region shrinks otherwise), so what is returned is what OpenDSS delivers. A step the
check rejects gets one second-order correction first (:func:`solve_hour` says why).
"""

from __future__ import annotations

from dataclasses import dataclass

import highspy
import numpy as np

from v2gctl.engine import FeederEngine
from v2gctl.errors import SolveError
from v2gctl.optimal.sensitivity import SecantJacobian, SensitivityCache, solve_at

#: Facets of the polygon that stands in for the apparent-power circle (inscribed for the
#: limit, so the supply never has to scale a request down; circumscribed for the cost).
POLYGON = 16
#: Violations closer than this (pu) count as equal, so energy can be saved. A power flow
#: warm-started from another point lands ~1e-7 pu away (the simulator's solve from the
#: planner's) and HiGHS meets each row to 1e-7: a finer difference is noise. With 1e-9 here
#: (before) the SLP paid kWh for such noise and took them back, and crawled (see
#: :func:`solve_hour`). Twice the noise: at 1e-6 a maximised hour lost its sixth decimal.
EQUAL_TOL = 2e-7
#: The cost LP's room above the least linearised violation: half the accept test's, so that
#: a step may trade what the test counts as equal for energy, with half left for the model's
#: error (with 1e-9 it paid kWh for violations the test then counted as equal, and zigzagged).
LP_SLACK = 0.5 * EQUAL_TOL
#: The capped rule's tolerance (``converge=False``): a step may raise the violation this far
#: above the best seen, and the SLP stops at its iteration cap (see :func:`solve_hour`).
CAPPED_TOL = 2e-5
#: Weight of |Q| in the cost when vars cost no battery energy (makes the optimum unique).
FREE_Q_WEIGHT = 1e-3
_ANGLES = np.linspace(0.0, 2.0 * np.pi, POLYGON, endpoint=False)
INF = highspy.kHighsInf
_MINUS_INF, _PLUS_INF = np.array([-INF]), np.array([INF])
_NO_INDEX, _NO_VALUE = np.zeros(0, np.int32), np.zeros(0)


@dataclass(frozen=True)
class HourLimits:
    """What the hubs may do this hour, and what it costs, per hub (arrays of n)."""

    p_lo: np.ndarray
    p_hi: np.ndarray
    q_max: np.ndarray
    #: Bound on ``hypot(P, Q)`` (kVA), or ``None``; from the fleet's battery power.
    s_cap: np.ndarray | None = None
    #: Battery discharge efficiency: battery kW per grid kW (cost = grid / eta).
    eta: float = 1.0
    #: True: the cost is ``hypot(P, Q) / eta`` (vars cost battery power, the paper's model);
    #: False: ``|P| / eta`` (plus a tiny weight on |Q|).
    apparent: bool = False
    #: What a battery kWh of each hub is worth (``None``: every hub's kWh alike). A planner
    #: prices the hubs whose energy later hours need higher (:func:`~v2gctl.optimal.plan.
    #: scarcity_price`), so the hour spends the kWh that are spare first.
    price: np.ndarray | None = None

    @property
    def n(self) -> int:
        return len(self.p_lo)

    def box(self) -> tuple[np.ndarray, np.ndarray]:
        return np.concatenate([self.p_lo, -self.q_max]), np.concatenate([self.p_hi, self.q_max])

    def cost(self, x: np.ndarray) -> float:
        """Battery energy (kWh for one hour) of setpoints ``x``, each hub's at its price."""
        p, q = x[: self.n], x[self.n :]
        if self.price is not None:
            return float(self.price @ self.hub_cost(p, q))
        if self.apparent:
            return float(np.hypot(p, q).sum() / self.eta)
        return float(np.abs(p).sum() / self.eta + FREE_Q_WEIGHT * np.abs(q).sum())

    def hub_cost(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Each hub's battery energy (kWh for one hour), unpriced."""
        if self.apparent:
            return np.hypot(p, q) / self.eta
        return np.abs(p) / self.eta + FREE_Q_WEIGHT * np.abs(q)


@dataclass(frozen=True)
class HourSolution:
    x: np.ndarray
    voltages: np.ndarray
    mean: float
    violation: float
    cost: float
    iterations: int
    solves: int


def violation(v: np.ndarray, target: float, v_cap: np.ndarray) -> float:
    """Mean shortfall below ``target`` plus the nodes' excess over their caps (pu)."""
    return float(max(0.0, target - mean(v)) + np.maximum(v - v_cap, 0.0).sum())


def mean(v: np.ndarray) -> float:
    """``v.mean()`` to the bit (numpy's mean is this sum and division) at half its overhead:
    the planner takes a few thousand means of small arrays per day."""
    return float(v.sum() / v.size)


def solve_hour(
    engine: FeederEngine,
    limits: HourLimits,
    target: float,
    v_cap: np.ndarray,
    x0: np.ndarray | None = None,
    *,
    max_iterations: int = 25,
    min_step: float = 0.05,
    sensitivities: SensitivityCache | None = None,
    converge: bool = True,
) -> HourSolution:
    """The hour's optimum from ``x0`` (default idle); the engine is left at the answer.

    ``sensitivities`` keeps the Jacobians measured (pass one per engine to reuse them
    between calls; a fresh one by default, which still reuses a Jacobian after a rejected
    step).

    An iterate is accepted when it is lexicographically better: a violation lower by more
    than :data:`EQUAL_TOL`, or one within :data:`EQUAL_TOL` of the best seen at less cost.
    The cost LP puts its step on the linearised boundary (the mean at the target, a node at
    its cap), and the mean is concave in the injections: OpenDSS then finds the step a hair
    outside (1e-7 pu for a step of a few kW), the check rejected it, the trust region shrank,
    and the SLP crawled along the boundary in steps of a few kW until the iteration cap
    (most iterations of a five-hub no-EV day). So a rejected step is corrected once before
    the region shrinks: the same LP on the model shifted by the observed error
    ``v(x_new) - v_lin(x_new)`` (exact at ``x_new``), whose answer lands inside.
    The correction only adds candidates, each checked by the same test on a full solve, so
    every accepted iterate is still better than the last (and the violation never rises
    more than EQUAL_TOL above the best seen): the answer is never worse than the start. It
    need not end where the old, capped crawl ended (the problem is not convex), so tests
    hold it to a 500-iteration run of itself.

    ``converge=False`` keeps the capped rule (no correction, a 1e-9 pu accept test within
    :data:`CAPPED_TOL` of the best seen): the planner's choice for hours a fleet couples.
    There the least-energy hour is myopic: the converged hour draws the most effective hub
    first and leaves it short in a later hour, and the greedy day plan did worse (five hubs
    aggressive EV, seed 0: Min 0.8164 -> 0.8149; 60 fleet-aware days: oracle +1 violation
    hour on 4, ``mpc`` on 7).
    """
    lo, hi = limits.box()
    x = np.zeros(2 * limits.n) if x0 is None else np.clip(x0, lo, hi)
    solves = 1
    try:
        v = solve_at(engine, x)
    except SolveError:
        x = np.zeros_like(x)
        v = solve_at(engine, x)
    f, c = violation(v, target, v_cap), limits.cost(x)
    if f == 0.0 and not x.any():
        return HourSolution(x, v, mean(v), f, c, 0, solves)
    cache = SensitivityCache() if sensitivities is None else sensitivities
    # The capped rule (hours a fleet couples) measures every Jacobian: its day plans are
    # main's to the bit, and carried Jacobians move a capped crawl's end point.
    secant = SecantJacobian(cache, carry=converge)
    with HourLP(limits) as lp:
        f_best = f
        radius = float(np.max(hi - lo))

        def better(v_new: np.ndarray | None, x_new: np.ndarray) -> bool:
            if v_new is None:
                return False
            f_new, c_new = violation(v_new, target, v_cap), limits.cost(x_new)
            if not converge:
                lower = f_new < f - 1e-9 or (f_new <= f + 1e-9 and c_new < c - 1e-6)
                return lower and f_new <= f_best + CAPPED_TOL
            return f_new < f - EQUAL_TOL or (f_new <= f_best + EQUAL_TOL and c_new < c - 1e-6)

        slack = LP_SLACK if converge else 1e-9  # the capped rule: stage 1's optimum

        it = 0
        for it in range(1, max_iterations + 1):  # noqa: B007 - reported
            misses = cache.misses
            jac = secant.at(engine, x, v, lo, hi)
            solves += len(x) * (cache.misses - misses)
            step_lo, step_hi = np.maximum(lo, x - radius), np.minimum(hi, x + radius)
            best = f_best if converge else None
            x_new = lp.step(jac, v, x, target, v_cap, step_lo, step_hi, slack, best)
            step = 0.0 if x_new is None else float(np.max(np.abs(x_new - x)))
            if x_new is None or step < min_step:
                if secant.remeasure():
                    continue  # a stop stands only on a measured Jacobian
                break
            solves += 1
            v_new = _solve_or_none(engine, x_new)
            if converge and v_new is not None and not better(v_new, x_new):
                shifted = v_new - jac @ (x_new - x)  # v + e: the model through v(x_new)
                x_soc = lp.step(jac, shifted, x, target, v_cap, step_lo, step_hi, slack, best)
                if x_soc is not None and np.any(x_soc != x_new):
                    solves += 1
                    v_soc = _solve_or_none(engine, x_soc)
                    if better(v_soc, x_soc):
                        x_new, v_new = x_soc, v_soc
                        step = float(np.max(np.abs(x_new - x)))
            if better(v_new, x_new):
                x_old, v_old = x, v
                x, v = x_new, v_new
                f, c = violation(v, target, v_cap), limits.cost(x)
                secant.moved(x - x_old, v - v_old, f)
                f_best = min(f_best, f)
                radius = max(radius, 2.0 * step)
                continue
            if secant.remeasure():
                continue  # rejected on a carried Jacobian: measure here before shrinking
            radius = 0.3 * step
            if radius < min_step:
                break
    solve_at(engine, x)
    return HourSolution(x, v, mean(v), f, c, it, solves)


def _solve_or_none(engine: FeederEngine, x: np.ndarray) -> np.ndarray | None:
    """The voltages at ``x``, or ``None`` where the power flow has no solution."""
    try:
        return solve_at(engine, x)
    except SolveError:
        return None


def _polygon_rows(limits: HourLimits, n_cols: int) -> tuple[np.ndarray, np.ndarray]:
    """The rows that depend on the limits only (dense, ``A r <= b``): per hub, the inscribed
    apparent-power polygon, then the cost epigraph ``a P + b Q <= c``."""
    n, m = limits.n, 2 * limits.n
    cos, sin = np.cos(_ANGLES), np.sin(_ANGLES)
    if limits.apparent:
        pairs = np.column_stack([cos, sin]) / limits.eta
    else:
        e, w = 1.0 / limits.eta, FREE_Q_WEIGHT
        pairs = np.array([(e, w), (e, -w), (-e, w), (-e, -w)])
    hubs, k = np.arange(n), len(pairs)
    polygon = 0 if limits.s_cap is None else POLYGON
    per_hub = polygon + k
    a, b = np.zeros((n * per_hub, n_cols)), np.zeros(n * per_hub)
    if polygon:
        rows = (hubs[:, None] * per_hub + np.arange(POLYGON)).ravel()
        hub = np.repeat(hubs, POLYGON)
        a[rows, hub], a[rows, n + hub] = np.tile(cos, n), np.tile(sin, n)
        b[rows] = np.repeat(limits.s_cap * np.cos(np.pi / POLYGON), POLYGON)
    rows = (hubs[:, None] * per_hub + polygon + np.arange(k)).ravel()
    hub = np.repeat(hubs, k)
    a[rows, hub], a[rows, n + hub] = np.tile(pairs[:, 0], n), np.tile(pairs[:, 1], n)
    a[rows, m + 1 + hub] = -1.0
    return a, b


def _csr(a: np.ndarray) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """Dense rows as HiGHS wants them: nonzeros, row starts, column indices, values."""
    rows, cols = np.nonzero(a)
    starts = np.searchsorted(rows, np.arange(a.shape[0])).astype(np.int32)
    return len(cols), starts, cols.astype(np.int32), a[rows, cols]


#: Solver instances given back by finished LPs: a new one costs more than a small LP's run.
_IDLE_SOLVERS: list[highspy.Highs] = []


def _highs() -> highspy.Highs:
    """An empty HiGHS model with the options every hour LP uses."""
    if _IDLE_SOLVERS:
        h = _IDLE_SOLVERS.pop()
        h.clearModel()  # the model, its solution and basis go; the options stay
        return h
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("simplex_strategy", 1)  # dual simplex, as scipy's "highs" runs it
    # Presolve took about 3/4 of each run's time on these few rows and columns; without
    # it, reduced costs of ~1e-7 (pu per kW) must still count as improving.
    h.setOptionValue("presolve", "off")
    h.setOptionValue("dual_feasibility_tolerance", 1e-10)
    return h


class HourLP:
    """Both lexicographic stages of one hour's LP in one HiGHS model, built once per
    :func:`solve_hour` and updated at every iterate (each stage is still solved cold: see
    :meth:`_stage`).

    Columns: ``y`` (m setpoints), ``s`` (the mean's shortfall), ``c`` (n hub costs, >= 0 as
    every cost row implies), then one excess ``o`` per node that has been near its cap at
    some iterate (a node no longer near keeps its ``o``: free of rows, 0 in stage 1,
    harmless in 2). Rows: the stage-2 cap ``s + sum(o) <= f1``; the linearisation (the mean
    row and one row per node near its cap), replaced each iterate; and the limits' polygon
    and cost rows, added lazily: a row enters the model once an optimum violates it, and
    stays. An optimum that violates none of the rows left out is the full LP's optimum, and
    HiGHS's time grows with the rows (a few instead of 160 for five EV hubs).
    """

    def __init__(self, limits: HourLimits) -> None:
        self.n, self.m = limits.n, 2 * limits.n
        n, m = self.n, self.m
        self.price = 1.0 if limits.price is None else limits.price  # stage 2's weights
        h = _highs()
        lo, hi = limits.box()
        n_cols = m + 1 + n
        col_lo = np.concatenate([lo, np.zeros(1 + n)])
        col_hi = np.concatenate([hi, np.full(1 + n, INF)])
        empty_i, empty_f = np.zeros(n_cols, dtype=np.int32), np.array([])
        h.addCols(n_cols, np.zeros(n_cols), col_lo, col_hi, 0, empty_i, empty_i[:0], empty_f)
        h.addRows(1, np.array([-INF]), np.array([INF]), 1, np.zeros(1, np.int32),
                  np.array([m], np.int32), np.ones(1))  # fmt: skip
        self.cap_row = 0
        self.fixed_a, self.fixed_b = _polygon_rows(limits, n_cols)
        self.left_out = np.ones(len(self.fixed_b), dtype=bool)
        self._left_out_rows()
        #: Per model row: -1 the cap, -2 a linearisation row, k >= 0 fixed row k.
        self.rows: list[int] = [-1]
        self.n_excess = 0  # o columns so far (each node's is in _column_of)
        #: Nodes whose cap row some iterate needed (they start in the next iterates' model).
        self.watched: set[int] = set()
        #: Which stage's costs the model holds (None: none yet); see :meth:`_costs`.
        self._costs_of: bool | None = None
        self._column_of: np.ndarray | None = None
        self._setpoint_cols = np.arange(m, dtype=np.int32)
        self._cap_index = np.array([self.cap_row], np.int32)
        self.highs = h

    def __enter__(self) -> HourLP:
        return self

    def __exit__(self, *exc: object) -> None:
        """Give the solver back for the next LP (this one is not used again)."""
        _IDLE_SOLVERS.append(self.highs)
        del self.highs

    def _excess_columns(self, nodes: np.ndarray) -> np.ndarray:
        """The ``o`` columns of ``nodes``, added for the nodes that have none yet."""
        cols = self._column_of[nodes]
        new = nodes[cols < 0]
        if len(new):
            h = self.highs
            for i in new.tolist():
                col = self.m + 1 + self.n + self.n_excess
                # The cost stage 1 gives every o (stage 2 none): set at once, not per run.
                h.addCol(1.0 if self._costs_of else 0.0, 0.0, INF, 0, _NO_INDEX, _NO_VALUE)
                h.changeCoeff(self.cap_row, col, 1.0)
                self._column_of[i] = col
                self.n_excess += 1
            cols = self._column_of[nodes]
        return cols

    def _linearisation(
        self, dense: np.ndarray, index: np.ndarray, rhs: np.ndarray, *, replace: bool
    ) -> None:
        """Add linearisation rows (``replace``: instead of the last iterate's): row ``r``
        has ``dense[r]`` in columns ``index[r]`` (ascending; its zeros are left out)."""
        h = self.highs
        if replace and -2 in self.rows:
            old = [k for k, kind in enumerate(self.rows) if kind == -2]
            h.deleteRows(len(old), np.array(old, dtype=np.int32))
            self.rows = [kind for kind in self.rows if kind != -2]
        kept = dense != 0.0
        if kept.all():  # the usual case: every node feels every hub
            width = dense.shape[1]
            starts = np.arange(0, dense.size, width, dtype=np.int32)
            values, columns = dense.ravel(), index.ravel()
        else:
            starts = np.zeros(len(rhs), dtype=np.int32)
            np.cumsum(np.count_nonzero(kept, axis=1)[:-1], out=starts[1:])
            values, columns = dense[kept], index[kept]
        h.addRows(len(rhs), np.full(len(rhs), -INF), rhs, len(values), starts, columns, values)
        self.rows += [-2] * len(rhs)

    def _cap_rows(self, nodes: np.ndarray, *, replace: bool, mean_row: bool = False) -> None:
        """The rows ``v_i(y) - o_i <= cap_i`` of ``nodes`` on this iterate's model (and,
        with ``mean_row``, ``target - mean(y) <= s`` first)."""
        jac, v, x, target, v_cap = self._model
        m = self.m
        cols = self._excess_columns(nodes)
        first = 1 if mean_row else 0
        # Each row: its m setpoint coefficients, then its one -1 (the mean's s, a node's o).
        dense = np.empty((first + len(nodes), m + 1))
        index = np.empty(dense.shape, dtype=np.int32)
        index[:, :m] = self._setpoint_cols
        jac_nodes = jac[nodes]
        dense[first:, :m] = jac_nodes
        dense[:, m] = -1.0
        index[first:, m] = cols
        rhs = v_cap[nodes] - v[nodes] + jac_nodes @ x
        if mean_row:
            grad = jac.sum(axis=0) / len(jac)  # jac.mean(axis=0) to the bit, cheaper
            dense[0, :m], index[0, m] = -grad, m
            rhs = np.concatenate([[mean(v) - target - grad @ x], rhs])
        self._linearisation(dense, index, rhs, replace=replace)
        self.watched.update(nodes.tolist())
        self.in_block[nodes] = True
        pending = self.near[~self.in_block[self.near]]
        #: The near nodes without a row yet, with their model's terms (for each check).
        self._pending = (pending, v[pending], jac[pending], v_cap[pending] + 1e-9)

    def _left_out_rows(self) -> None:
        """The fixed rows not in the model yet (indices, rows, bounds), kept between checks."""
        self._out = np.flatnonzero(self.left_out)
        self._out_a, self._out_b = self.fixed_a[self._out], self.fixed_b[self._out] + 1e-9

    def _add_broken(self, sol: np.ndarray) -> bool:
        """Add the left-out rows that ``sol`` violates; False when it violates none."""
        h, m, n = self.highs, self.m, self.n
        broken = self._out[self._out_a @ sol[: m + 1 + n] > self._out_b]
        if len(broken):
            a, b = self.fixed_a[broken], self.fixed_b[broken]
            h.addRows(len(b), np.full(len(b), -INF), b, *_csr(a))
            self.left_out[broken] = False
            self.rows += broken.tolist()
            self._left_out_rows()
        pending, v_near, jac_near, cap_near = self._pending
        if not len(pending):
            return bool(len(broken))
        over = pending[v_near + jac_near @ (sol[:m] - self._model[2]) > cap_near]
        if len(over):
            self._cap_rows(over, replace=False)
        return bool(len(broken) or len(over))

    def _stage(self, first: bool) -> np.ndarray | None:
        """Stage 1 (minimise ``s + sum(o)``) or 2 (minimise ``sum(c)``): the optimum over
        every row (the left-out rows it violates added until it violates none)."""
        h = self.highs
        self._costs(first)
        while True:
            # Cold: after rows are deleted and added, HiGHS's hot start reported a stale
            # point optimal (tests/test_oracle_solver.py found one at 1.5e-5 pu above the
            # optimum); the model itself is still built once and updated.
            h.clearSolver()
            h.run()
            if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
                return None
            sol = np.array(h.getSolution().col_value)
            if not self._add_broken(sol):
                return sol

    def _costs(self, first: bool) -> None:
        """Give the model stage 1's costs (``s + sum(o)``) or stage 2's (``sum(c)``), where it
        holds the other's (an ``o`` added later gets its stage's cost as it is added)."""
        if self._costs_of is first:
            return
        m, n = self.m, self.n
        n_cols = m + 1 + n + self.n_excess
        cost = np.zeros(n_cols)
        if first:
            cost[m] = 1.0
            cost[m + 1 + n :] = 1.0
        else:
            cost[m + 1 : m + 1 + n] = self.price
        h = self.highs
        h.changeColsCost(n_cols, np.arange(n_cols, dtype=np.int32), cost)
        self._costs_of = first

    def step(
        self,
        jac: np.ndarray,
        v: np.ndarray,
        x: np.ndarray,
        target: float,
        v_cap: np.ndarray,
        lo: np.ndarray,
        hi: np.ndarray,
        slack: float = 1e-9,
        equal_to: float | None = None,
    ) -> np.ndarray | None:
        """Both lexicographic stages on the linear model ``v + jac (y - x)`` within [lo, hi]:
        the least violation, then the cheapest point within ``slack`` of it. With
        ``equal_to`` (the best violation so far), a least violation that does not beat it by
        twice the accept test's tolerance counts as that one, so stage 2 does not pay energy
        for a difference the test counts as equal."""
        h, m = self.highs, self.m
        # Only nodes that could reach their cap inside the box may need a row; of those,
        # the ones that needed one before start in the model, the rest enter when violated.
        reach = v + np.abs(jac) @ np.maximum(hi - x, x - lo)
        self.near = np.flatnonzero(reach > v_cap)
        self._model = (jac, v, x, target, v_cap)
        if self._column_of is None:  # each node's o column (-1: none yet)
            self._column_of = np.full(len(v), -1, dtype=np.int32)
        self.in_block = np.zeros(len(v), dtype=bool)
        watched = np.array([i for i in self.near.tolist() if i in self.watched], dtype=int)
        self._cap_rows(watched, replace=True, mean_row=True)
        h.changeColsBounds(m, self._setpoint_cols, lo, hi)
        h.changeRowsBounds(1, self._cap_index, _MINUS_INF, _PLUS_INF)
        sol = self._stage(first=True)
        if sol is None:
            return None
        # Stage 2: the cheapest point whose violation is within ``slack`` of stage 1's optimum.
        f1 = float(sol[m] + sol[m + 1 + self.n :].sum())
        if equal_to is not None and f1 > equal_to - 2.0 * EQUAL_TOL:
            f1 = max(f1, equal_to)
        h.changeRowsBounds(1, self._cap_index, _MINUS_INF, np.array([f1 + slack]))
        sol2 = self._stage(first=False)
        return np.clip((sol if sol2 is None else sol2)[:m], lo, hi)
