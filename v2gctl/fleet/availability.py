"""Which EVs are plugged in each hour.

Each day every hub's EVs get a random *stay rank* (a permutation drawn from the seed). In an
hour with participation rate ``r`` the ``round(r * N)`` lowest-ranked EVs are plugged in and
the others are out on their rounds. So as participation falls (0.85 in the morning to 0.45 at
noon) EVs leave in rank order, and as it rises they come back in reverse order: an EV's stay
is one contiguous block, and the same EVs are at the depot for the same hours on a given seed.

An EV that is away keeps its SOC and drives: it uses ``driving_kw`` from its battery each hour
away, never going below ``soc_floor``. Hours with participation 0 are outside the V2G window:
all EVs are parked and not offered to the grid, and their SOC is held (overnight charging for
the next day's driving happens behind the meter and is not part of the grid results).
"""

from __future__ import annotations

import math

import numpy as np


def stay_ranks(rng: np.random.Generator, n_hubs: int, evs_per_hub: int) -> np.ndarray:
    """A random permutation of ``0..N-1`` per hub, shape ``(n_hubs, N)``."""
    return np.stack([rng.permutation(evs_per_hub) for _ in range(n_hubs)])


def plugged_count(participation: float, evs_per_hub: int) -> int:
    """EVs plugged in at a participation rate: round half up, within [0, N]."""
    x = participation * evs_per_hub + 0.5
    # math.floor is np.floor for a finite x, without numpy's scalar overhead.
    return int(min(evs_per_hub, max(0, math.floor(x) if math.isfinite(x) else np.floor(x))))


def plugged_mask(ranks: np.ndarray, participation: float) -> np.ndarray:
    """Boolean ``(n_hubs, N)``: True where the EV is plugged in this hour."""
    return ranks < plugged_count(participation, ranks.shape[1])
