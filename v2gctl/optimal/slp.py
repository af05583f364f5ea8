"""One hour's optimal dispatch by successive linear programming (SLP) on OpenDSS.

Decision: every hub's setpoints ``x = [P_1..P_n, Q_1..Q_n]`` (kW, kvar, into the grid).
Lexicographic objective, both stages linear programmes solved by HiGHS around the present
point with the sensitivities of :mod:`~v2gctl.optimal.sensitivity`:

1. the *violation*: the hourly feeder mean's shortfall below ``target`` (the paper's
   violation hour is defined by that mean) plus every node's excess over its cap
   (``max(1.05, its idle voltage)``: a node the hubs did not push up is not their doing);
2. the *cost*: the battery energy the dispatch draws (:class:`HourLimits` says how).

Each iterate is checked with a full OpenDSS solve and kept only if it is really better
(a trust region shrinks otherwise), so what is returned is what OpenDSS delivers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from v2gctl.engine import FeederEngine
from v2gctl.errors import SolveError
from v2gctl.optimal.sensitivity import jacobian, solve_at

#: Facets of the polygon that stands in for the apparent-power circle (inscribed for the
#: limit, so the supply never has to scale a request down; circumscribed for the cost).
POLYGON = 16
#: Violation differences below this (pu) count as equal, so energy can be saved.
VIOLATION_TOL = 2e-5
#: Weight of |Q| in the cost when vars cost no battery energy (makes the optimum unique).
FREE_Q_WEIGHT = 1e-3
_ANGLES = np.linspace(0.0, 2.0 * np.pi, POLYGON, endpoint=False)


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

    @property
    def n(self) -> int:
        return len(self.p_lo)

    def box(self) -> tuple[np.ndarray, np.ndarray]:
        return np.concatenate([self.p_lo, -self.q_max]), np.concatenate([self.p_hi, self.q_max])

    def cost(self, x: np.ndarray) -> float:
        """Battery energy (kWh for one hour) of setpoints ``x``."""
        p, q = x[: self.n], x[self.n :]
        if self.apparent:
            return float(np.hypot(p, q).sum() / self.eta)
        return float(np.abs(p).sum() / self.eta + FREE_Q_WEIGHT * np.abs(q).sum())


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
    return float(max(0.0, target - v.mean()) + np.clip(v - v_cap, 0.0, None).sum())


def solve_hour(
    engine: FeederEngine,
    limits: HourLimits,
    target: float,
    v_cap: np.ndarray,
    x0: np.ndarray | None = None,
    *,
    max_iterations: int = 25,
    min_step: float = 0.05,
) -> HourSolution:
    """The hour's optimum from ``x0`` (default idle); the engine is left at the answer."""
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
        return HourSolution(x, v, float(v.mean()), f, c, 0, solves)
    f_best = f
    radius = float(np.max(hi - lo))
    it = 0
    for it in range(1, max_iterations + 1):  # noqa: B007 - reported
        jac = jacobian(engine, x, v, lo, hi)
        solves += len(x)
        step_lo, step_hi = np.maximum(lo, x - radius), np.minimum(hi, x + radius)
        x_new = _lp_step(limits, jac, v, x, target, v_cap, step_lo, step_hi)
        step = 0.0 if x_new is None else float(np.max(np.abs(x_new - x)))
        if x_new is None or step < min_step:
            break
        solves += 1
        try:
            v_new = solve_at(engine, x_new)
        except SolveError:
            v_new = None
        if v_new is not None:
            f_new, c_new = violation(v_new, target, v_cap), limits.cost(x_new)
            better = f_new < f - 1e-9 or (f_new <= f + 1e-9 and c_new < c - 1e-6)
            if better and f_new <= f_best + VIOLATION_TOL:
                x, v, f, c = x_new, v_new, f_new, c_new
                f_best = min(f_best, f)
                radius = max(radius, 2.0 * step)
                continue
        radius = 0.3 * step
        if radius < min_step:
            break
        solve_at(engine, x)
    solve_at(engine, x)
    return HourSolution(x, v, float(v.mean()), f, c, it, solves)


def _lp_step(
    limits: HourLimits,
    jac: np.ndarray,
    v: np.ndarray,
    x: np.ndarray,
    target: float,
    v_cap: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
) -> np.ndarray | None:
    """Both lexicographic stages on the linear model ``v + jac (y - x)`` within [lo, hi]."""
    n, m = limits.n, 2 * limits.n
    grad = jac.mean(axis=0)
    # Only nodes that could reach their cap inside the box need a row.
    reach = v + np.abs(jac) @ np.maximum(hi - x, x - lo)
    near = np.flatnonzero(reach > v_cap)
    k = len(near)
    # Variables: y (m), s (1), o (k), c (n).
    nv = m + 1 + k + n
    rows, rhs = [], []

    def row() -> np.ndarray:
        return np.zeros(nv)

    r = row()  # target - mean(y) <= s
    r[:m], r[m] = -grad, -1.0
    rows.append(r)
    rhs.append(v.mean() - target - grad @ x)
    for j, i in enumerate(near):  # v_i(y) - o_j <= cap_i
        r = row()
        r[:m], r[m + 1 + j] = jac[i], -1.0
        rows.append(r)
        rhs.append(v_cap[i] - v[i] + jac[i] @ x)
    cos, sin = np.cos(_ANGLES), np.sin(_ANGLES)
    for h in range(n):
        c_col = m + 1 + k + h
        if limits.s_cap is not None:
            for a, b in zip(cos, sin, strict=True):
                r = row()
                r[h], r[n + h] = a, b
                rows.append(r)
                rhs.append(limits.s_cap[h] * np.cos(np.pi / POLYGON))
        if limits.apparent:
            pairs = [(a / limits.eta, b / limits.eta) for a, b in zip(cos, sin, strict=True)]
        else:
            w = FREE_Q_WEIGHT
            e = 1.0 / limits.eta
            pairs = [(e, w), (e, -w), (-e, w), (-e, -w)]
        for a, b in pairs:  # a P + b Q <= c
            r = row()
            r[h], r[n + h], r[c_col] = a, b, -1.0
            rows.append(r)
            rhs.append(0.0)
    a_ub, b_ub = np.array(rows), np.array(rhs)
    bounds = [(float(a), float(b)) for a, b in zip(lo, hi, strict=True)]
    bounds += [(0.0, None)] * (1 + k) + [(None, None)] * n
    first = np.zeros(nv)
    first[m : m + 1 + k] = 1.0
    res = linprog(first, A_ub=a_ub, b_ub=b_ub, bounds=bounds, method="highs")
    if res.status != 0:
        return None
    # Stage 2: the cheapest point whose violation is within a hair of stage 1's optimum.
    cap_row = first.copy()
    second = np.zeros(nv)
    second[m + 1 + k :] = 1.0
    res2 = linprog(
        second,
        A_ub=np.vstack([a_ub, cap_row]),
        b_ub=np.append(b_ub, res.fun + 1e-9),
        bounds=bounds,
        method="highs",
    )
    y = res2.x if res2.status == 0 else res.x
    return np.clip(y[:m], lo, hi)
