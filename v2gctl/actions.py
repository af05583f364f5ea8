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
_FLOAT = np.dtype(float)
_ONE_F = 1.0


class ActionError(PluginError, ValueError):
    """An action of the wrong shape or type, or with NaN/inf: a broken controller contract
    (exit code 4 on the CLI) and a ``ValueError`` to Gymnasium code that steps an env."""


def checked_action(action: object, n_hubs: int, *, flat: bool = False) -> np.ndarray:
    """``action`` as a float ``(n_hubs, 2)`` array clipped to [-1, 1], or an ``ActionError``.

    ``flat=False`` (controllers) accepts ``(n_hubs, 2)``, and ``(2,)`` for one hub;
    ``flat=True`` (the Gym envs) accepts only their action space's hub-major ``(2*n_hubs,)``.
    """
    if type(action) is np.ndarray and action.dtype == _FLOAT and action.size == 2 * n_hubs:
        # The common case, a float array already inside [-1, 1] (an idle or a settled
        # controller): the clip would return a copy of the same values, -0.0 included; a
        # Python comparison of a few floats is far cheaper than the checks and the clip (nan
        # and inf fail it and go on below).
        # |x| <= 1 for each, compared in C: nan and inf fail it (min/max would skip nan).
        inside = all(map(_ONE_F.__ge__, map(abs, action.ravel().tolist())))
        if inside and _shape_ok(action.shape, n_hubs, flat):
            return action.reshape(n_hubs, 2).copy()
    try:
        a = np.asarray(action)
    except Exception:  # ragged lists, objects whose __array__ raises
        a = np.empty(0, dtype=object)
    ok = _shape_ok(a.shape, n_hubs, flat)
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


def _shape_ok(shape: tuple[int, ...], n_hubs: int, flat: bool) -> bool:
    """Whether ``shape`` is one :func:`checked_action` accepts."""
    if flat:
        return shape == (2 * n_hubs,)
    return shape == (n_hubs, 2) or (n_hubs == 1 and shape == (2,))


def _expected(n_hubs: int, flat: bool) -> str:
    """What :func:`checked_action` accepts (built for the error only: a day checks hundreds)."""
    if flat:
        return f"expected a real array of shape (2*n_hubs,) = ({2 * n_hubs},)"
    return f"expected a real array of shape ({n_hubs}, 2)" + (" or (2,)" if n_hubs == 1 else "")


def _shown(value: object) -> str:
    """A short ``repr`` for an error message."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
