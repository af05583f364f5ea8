"""Voltage sensitivities dV/dP and dV/dQ of every node to every hub, from OpenDSS itself.

Finite differences on a private :class:`~v2gctl.engine.FeederEngine` (the same hub model as the
simulator's, so a hub that sags below ``vminpu`` shows its smaller real gain): one extra solve
per hub and quantity (a solve costs ~0.06 ms).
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
    engine: FeederEngine, x: np.ndarray, v: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> np.ndarray:
    """(nodes x 2n) dV/dx at ``x`` (where the voltages are ``v``), pu per kW / kvar.

    Each step points into the box ``[lower, upper]`` so that a probe never asks more than
    the rating; the engine is left at ``x``.
    """
    span = np.maximum(upper - lower, 1e-9)
    jac = np.empty((len(v), len(x)))
    for k in range(len(x)):
        h = STEP_SHARE * span[k]
        if x[k] + h > upper[k]:
            h = -h
        probe = x.copy()
        probe[k] += h
        jac[:, k] = (solve_at(engine, probe) - v) / h
    solve_at(engine, x)
    return jac
