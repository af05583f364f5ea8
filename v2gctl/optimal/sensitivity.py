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
        key = (engine.load_multiplier, x.tobytes(), lower.tobytes(), upper.tobytes())
        jac = self._store.get(key)
        if jac is not None and jac.shape[0] == len(v):
            self.hits += 1
            return jac
        self.misses += 1
        jac = jacobian(engine, x, v, lower, upper, restore=False)
        if self._bytes + jac.nbytes > self.max_bytes:
            self._store.clear()
            self._bytes = 0
        self._store[key] = jac
        self._bytes += jac.nbytes
        return jac
