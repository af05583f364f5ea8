"""The paper's hub allocation, and the split of a hub's battery power over its EVs.

Hub level (vectorised over hubs), for a request (P_req, Q_req) clipped to the hub rating::

    S_req   = sqrt(P_req**2 + Q_req**2)
    P_fleet = S_req / eta_dis          (battery power the request needs, discharging)
    rho     = min(1, P_avail / P_fleet)
    P_sup   = rho * P_req,  Q_sup = rho * Q_req     (what the grid gets)

The paper writes ``P_sup = rho * P_fleet`` and ``Q_sup = rho * Q_fleet`` without defining
``Q_fleet``. We read P_sup/Q_sup as grid-side deliveries, ``rho * P_req`` and ``rho * Q_req``:
``rho * P_fleet`` is battery-side power (it includes the inverter loss and the reactive part of
S_req), so delivering it as grid P would inject more real power than was asked for, and more
than the batteries give after losses; that reading is not kept as an option because it breaks
the energy balance. What the batteries give is ``rho * P_fleet`` (the paper's model: reactive
power costs battery power, ``reactive_power = "battery"``). With ``reactive_power =
"inverter"`` the converter supplies vars without battery energy: ``P_fleet = |P_req|/eta`` and
only P is scaled by rho.

Charging (P_req < 0): the batteries absorb ``eta_ch * |P_sup|``; rho compares the charge
capability with ``eta_ch * S_req`` (battery mode; ``eta_ch * |P_req|`` in inverter mode), so
vars still use converter headroom but no battery energy is created from them.

EV level: the hub's battery power goes to its plugged-in EVs greedily, healthier batteries
first (the paper's SOH-ordered participation); among equal SOH, the fullest first when
discharging and the emptiest first when charging. Each EV gives at most its capability.
"""

from __future__ import annotations

import numpy as np

from v2gctl.fleet.config import FleetConfig
from v2gctl.supply import is_idle


def hub_dispatch(
    cfg: FleetConfig,
    p_req_kw: np.ndarray,
    q_req_kvar: np.ndarray,
    p_max_kw: np.ndarray,
    q_max_kvar: np.ndarray,
    p_dis_avail_kw: np.ndarray,
    p_ch_avail_kw: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(P_sup kW, Q_sup kvar, rho) per hub for a request; positive P into the grid."""
    p, q = np.asarray(p_req_kw, dtype=float), np.asarray(q_req_kvar, dtype=float)
    if is_idle(p, q):  # nothing asked: clipping would keep the zeros
        return p.copy(), q.copy(), np.ones(p.shape)
    # np.minimum(np.maximum(...)) is np.clip (signed zeros and nan alike), at a third of the cost.
    p = np.minimum(np.maximum(p, -p_max_kw), p_max_kw)
    q = np.minimum(np.maximum(q, -q_max_kvar), q_max_kvar)
    battery_q = cfg.reactive_power == "battery"
    s = np.hypot(p, q) if battery_q else np.abs(p)
    if not s.any():  # no battery power needed (vars alone in inverter mode): rho = 1
        return p, q, np.ones(s.shape)
    discharging = p >= 0
    if discharging.all():  # np.where(True, a, b) is a
        need, avail = s / cfg.discharge_efficiency, p_dis_avail_kw
    else:
        need = np.where(discharging, s / cfg.discharge_efficiency, s * cfg.charge_efficiency)
        avail = np.where(discharging, p_dis_avail_kw, p_ch_avail_kw)
    short = need > avail  # implies need > 0
    if not short.any():  # rho = 1 everywhere, and 1.0 * x is x
        return p, q, np.ones(s.shape)
    # np.clip(x, 0.0, 1.0) but for -0.0, which cannot occur: avail >= +0.0 and need > 0.
    rho = np.minimum(
        np.maximum(np.divide(avail, need, out=np.ones_like(need), where=short), 0.0), 1.0
    )
    return rho * p, (rho * q if battery_q else q), rho


def battery_power_kw(cfg: FleetConfig, p_sup_kw: np.ndarray, q_sup_kvar: np.ndarray) -> np.ndarray:
    """Battery-side power of a delivery, kW: positive out of the batteries, negative in."""
    p = np.asarray(p_sup_kw, dtype=float)
    s = np.hypot(p, q_sup_kvar) if cfg.reactive_power == "battery" else np.abs(p)
    return np.where(p >= 0, s / cfg.discharge_efficiency, cfg.charge_efficiency * p)


def split_over_evs(
    p_hub_kw: np.ndarray,
    cap_dis_kw: np.ndarray,
    cap_ch_kw: np.ndarray,
    soc: np.ndarray,
    soh: np.ndarray,
) -> np.ndarray:
    """Per-EV battery power, shape ``(n_hubs, N)``; capabilities are 0 for absent EVs."""
    discharging = (p_hub_kw >= 0)[:, None]
    cap = np.where(discharging, cap_dis_kw, cap_ch_kw)
    # Sort key: SOH descending, then SOC descending (discharge) or ascending (charge).
    soc_key = np.where(discharging, -soc, soc)
    order = np.lexsort((soc_key, -soh), axis=-1)
    # Plain fancy indexing: what take/put_along_axis do, without their Python index building
    # (a day planner commits this split a thousand times a day).
    rows = _ROWS[: len(order)] if len(order) <= len(_ROWS) else np.arange(len(order))[:, None]
    cap_sorted = cap[rows, order]
    before = np.cumsum(cap_sorted, axis=1) - cap_sorted
    want = np.abs(p_hub_kw)[:, None]
    share = np.clip(want - before, 0.0, cap_sorted)
    out = np.empty_like(share)
    out[rows, order] = share
    return np.where(discharging, out, -out)


#: Row indices (a column) for :func:`split_over_evs`'s fancy indexing, up to this many hubs.
_ROWS = np.arange(64)[:, None]
_ROWS.flags.writeable = False
