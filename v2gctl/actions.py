"""The one check every action passes before it reaches the feeder: exact shape, real, finite.

A controller's output (``DaySimulator``) and an agent's action (the Gymnasium envs) are both
per-hub ``(a_P, a_Q)`` fractions of the hub rating. Reshaping any array with ``2 * n_hubs``
values would silently turn a ``(2, n_hubs)`` P-row/Q-row array into requests nobody asked
for, so only the documented shapes are accepted and everything else is refused.
"""

from __future__ import annotations

import math

import numpy as np

from v2gctl.errors import PluginError

#: The clip bounds as 0-d arrays: cheaper than Python floats in ``np.maximum`` (same bits).
_MINUS_ONE, _ONE = np.array(-1.0), np.array(1.0)


class ActionError(PluginError, ValueError):
    """An action of the wrong shape or type, or with NaN/inf: a broken controller contract
    (exit code 4 on the CLI) and a ``ValueError`` to Gymnasium code that steps an env."""


def checked_action(action: object, n_hubs: int, *, flat: bool = False) -> np.ndarray:
    """``action`` as a float ``(n_hubs, 2)`` array clipped to [-1, 1], or an ``ActionError``.

    ``flat=False`` (controllers) accepts ``(n_hubs, 2)``, and ``(2,)`` for one hub;
    ``flat=True`` (the Gym envs) accepts only their action space's hub-major ``(2*n_hubs,)``.
    """
    try:
        a = np.asarray(action)
    except Exception:  # ragged lists, objects whose __array__ raises
        a = np.empty(0, dtype=object)
    if flat:
        ok = a.shape == (2 * n_hubs,)
    else:
        ok = a.shape == (n_hubs, 2) or (n_hubs == 1 and a.shape == (2,))
    if a.dtype.kind not in "iuf":
        raise ActionError(
            f"it returned {_shown(action)} (dtype {a.dtype}); {_expected(n_hubs, flat)}"
        )
    if not ok:
        raise ActionError(f"it returned an action of shape {a.shape}; {_expected(n_hubs, flat)}")
    a = a.astype(float, copy=False).reshape(n_hubs, 2)
    # A finite a . a proves every entry finite; only huge finite values need the full check.
    if not (math.isfinite(np.vdot(a, a)) or np.isfinite(a).all()):
        raise ActionError(f"it returned a non-finite action {a.tolist()}")
    return np.minimum(np.maximum(a, _MINUS_ONE), _ONE)


def _expected(n_hubs: int, flat: bool) -> str:
    """What :func:`checked_action` accepts (built for the error only: a day checks hundreds)."""
    if flat:
        return f"expected a real array of shape (2*n_hubs,) = ({2 * n_hubs},)"
    return f"expected a real array of shape ({n_hubs}, 2)" + (" or (2,)" if n_hubs == 1 else "")


def _shown(value: object) -> str:
    """A short ``repr`` for an error message."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
