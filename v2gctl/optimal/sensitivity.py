"""Voltage sensitivities dV/dP and dV/dQ of every node to every hub, from OpenDSS itself.

Finite differences on a private :class:`~v2gctl.engine.FeederEngine` (the same hub model as the
simulator's, so a hub that sags below ``vminpu`` shows its smaller real gain): one extra solve
per hub and quantity (a solve costs ~0.06 ms). :class:`SensitivityCache` keeps what was
measured, since a day planner asks for the same Jacobian many times.
"""

from __future__ import annotations

import numpy as np

from v2gctl.engine import FeederEngine

#: Finite-difference step as a share of each hub's rating.
STEP_SHARE = 0.01


def solve_at(engine: FeederEngine, x: np.ndarray) -> np.ndarray:
    """Node voltages (pu) with hub setpoints ``x = [P_1..P_n, Q_1..Q_n]`` (kW, kvar)."""
    n = len(x) // 2
    engine.set_hub_setpoints(x[:n], x[n:])
    return engine.solve()


def jacobian(
    engine: FeederEngine,
    x: np.ndarray,
    v: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    *,
    restore: bool = True,
) -> np.ndarray:
    """(nodes x 2n) dV/dx at ``x`` (where the voltages are ``v``), pu per kW / kvar.

    Each step points into the box ``[lower, upper]`` so that a probe never asks more than
    the rating; the engine is left at ``x`` (``restore=False``: at the last probe, which
    saves a solve when the next one moves it anyway).
    """
    span = np.maximum(upper - lower, 1e-9)
    jac = np.empty((len(v), len(x)))
    n = len(x) // 2
    solve_at(engine, x)  # usually a no-op: the engine is at x
    for k in range(len(x)):
        h = STEP_SHARE * span[k]
        if x[k] + h > upper[k]:
            h = -h
        probe = x.copy()
        probe[k] += h
        hub = k % n
        jac[:, k] = (engine.solve_probe(hub, probe[hub], probe[n + hub]) - v) / h
    if restore:
        solve_at(engine, x)
    return jac


#: Bytes of Jacobians a :class:`SensitivityCache` keeps before it starts again.
CACHE_BYTES = 64 * 2**20


class SensitivityCache:
    """Jacobians already measured on one engine, by (λ, point, box).

    A day planner solves the same hour from the same point again and again (each replay of
    the day, each greedy and bisection step; an ``mpc`` re-plan every hour): most
    Jacobians it asks for were measured before (about three in four on a five-hub EV day),
    and each costs one OpenDSS solve per hub and quantity. Keep one cache per engine.
    """

    def __init__(self, max_bytes: int = CACHE_BYTES) -> None:
        self.max_bytes = max_bytes
        self._store: dict[tuple, np.ndarray] = {}
        self._bytes = 0
        self.hits = self.misses = 0

    def jacobian(
        self,
        engine: FeederEngine,
        x: np.ndarray,
        v: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
    ) -> np.ndarray:
        """:func:`jacobian`, measured once per (λ, ``x``, box). The engine is left anywhere
        (at the last probe, or untouched on a hit): the caller's next solve moves it."""
        jac = self.known(engine, x, v, lower, upper)
        if jac is not None:
            self.hits += 1
            return jac
        self.misses += 1
        key = (engine.load_multiplier, x.tobytes(), lower.tobytes(), upper.tobytes())
        jac = jacobian(engine, x, v, lower, upper, restore=False)
        if self._bytes + jac.nbytes > self.max_bytes:
            self._store.clear()
            self._bytes = 0
        self._store[key] = jac
        self._bytes += jac.nbytes
        return jac

    def known(
        self,
        engine: FeederEngine,
        x: np.ndarray,
        v: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
    ) -> np.ndarray | None:
        """The Jacobian measured before at (λ, ``x``, box), or ``None`` (nothing measured)."""
        key = (engine.load_multiplier, x.tobytes(), lower.tobytes(), upper.tobytes())
        jac = self._store.get(key)
        return jac if jac is not None and jac.shape[0] == len(v) else None


#: A carried Jacobian serves the next point while its prediction of the step that got there
#: erred by at most this share of the predicted change (largest node, pu). Looser (0.3, 1.0)
#: saved few more measurements and cost more LP steps (five hubs, aggressive, no EV).
SECANT_TOLERANCE = 0.1
#: ... and while the point's violation exceeds this (pu): the hour is still far from its
#: target (the planner's maximised-mean hours, hours that cannot reach it). Near the target
#: the cost LP trades hubs along a curved boundary, and the hours that crawl there to the
#: SLP's iteration cap end elsewhere when the path to the target changes: with 1e-4 here
#: five hubs, mild, no EV moved (mpc 958.13 -> 959.19 kWh, oracle (hours) 958.12 -> 950.89);
#: with 1e-2 those rows are what measuring everywhere gives, to the cent.
SECANT_VIOLATION = 1e-2


class SecantJacobian:
    """One hour solve's Jacobian along its iterates: measured where it must be, carried to the
    next point by Broyden's rank-1 update where the last step showed it still predicts well.

    Each accepted step is a full OpenDSS solve the SLP makes anyway: ``dv = v(x + dx) - v(x)``
    is real, and Broyden's update ``J + (dv - J dx) dx^T / (dx^T dx)`` is the least change of
    ``J`` that reproduces it (a secant along the step, unchanged across it). A measured
    Jacobian costs one solve per hub and quantity (most of an oracle day's solves); a carried
    one costs nothing. The SLP still checks every iterate on a full solve, and
    :meth:`remeasure` lets it stop or shrink its trust region only on a measured Jacobian, so
    the answer meets the same test as with a measured Jacobian at every point.
    """

    def __init__(
        self, cache: SensitivityCache, tolerance: float = SECANT_TOLERANCE, *, carry: bool = True
    ) -> None:
        """``carry=False``: every point's Jacobian is measured (through the cache), as
        before the updates existed."""
        self.cache, self.tolerance, self.carry = cache, tolerance, carry
        self.jac: np.ndarray | None = None
        self.measured = False
        self.carried = 0  # points served by an update instead of a measurement

    def at(
        self,
        engine: FeederEngine,
        x: np.ndarray,
        v: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
    ) -> np.ndarray:
        """The Jacobian at ``x``: the carried one, or one measured (through the cache)."""
        if not self.measured:  # one measured here before (a replay) beats a carried one
            known = self.cache.known(engine, x, v, lower, upper)
            if known is not None:
                self.cache.hits += 1
                self.jac, self.measured = known, True
            elif self.jac is None:
                self.jac, self.measured = self.cache.jacobian(engine, x, v, lower, upper), True
        assert self.jac is not None
        return self.jac

    def moved(self, dx: np.ndarray, dv: np.ndarray, violation: float) -> None:
        """The SLP accepted the step ``dx``, whose full solve changed the voltages by ``dv``,
        to a point of ``violation``: carry the Jacobian there if it predicted ``dv`` well and
        the hour still climbs (:data:`SECANT_VIOLATION`), else drop it."""
        jac = self.jac
        assert jac is not None, "moved() before at()"
        self.measured = False
        predicted = jac @ dx
        error = dv - predicted
        if (
            self.carry
            and violation > SECANT_VIOLATION
            and np.max(np.abs(error)) <= self.tolerance * np.max(np.abs(predicted))
        ):
            self.jac = jac + np.outer(error, dx / (dx @ dx))
            self.carried += 1
        else:
            self.jac = None

    def remeasure(self) -> bool:
        """Before the SLP stops or shrinks on this Jacobian: True (and it is dropped, so the
        next :meth:`at` measures) when it was carried, False when it was measured here."""
        if self.measured:
            return False
        self.jac = None
        return True
