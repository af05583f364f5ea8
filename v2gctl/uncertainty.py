"""Forecast error: the actual day a scenario runs, drawn around its nominal profile.

The profile is the forecast every controller sees (``context.profile``). With noise the
simulator runs a different *actual* day::

    actual λ_h             = nominal λ_h · max(0, 1 + σ_load · ε_h)
    actual participation_h = clip(nominal_h · (1 + σ_part · η_h), 0, 1)

where ε_h and η_h are independent standard normal draws per hour, each clipped to
[-:data:`CLIP`, +:data:`CLIP`] (so a 5 % forecast error never becomes a 40 % one), and λ is
kept within the profile file's range [0, 20]. Hours outside the V2G window (participation 0)
stay 0: nobody is offered to the grid there, with or without noise.

The draws come from their own streams, seeded from the scenario seed and a fixed tag, never
from the fleet's generator: a noise level of 0 returns the nominal profile itself, so every
noise-free number is bit-identical to a run without this module, and a given seed gives the
same ε whatever σ is (σ only scales them).
"""

from __future__ import annotations

import numpy as np

from v2gctl.errors import ConfigError
from v2gctl.profiles import DayProfile

#: Standard normal draws are clipped to ±CLIP (three standard deviations).
CLIP = 3.0
#: A noise level is a relative standard deviation in [0, MAX_SIGMA).
MAX_SIGMA = 1.0
#: Stream tags: ``SeedSequence([seed, tag])``, apart from the fleet's ``default_rng(seed)``.
LOAD_STREAM = 0x4C4F4144  # "LOAD"
PARTICIPATION_STREAM = 0x50415254  # "PART"
#: The profile file's bound on λ.
MAX_LOAD_MULTIPLIER = 20.0


def check_noise(name: str, sigma: object) -> float:
    """``sigma`` as a float in [0, 1), or a :class:`ConfigError` naming ``name``."""
    try:
        value = float(sigma)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        value = float("nan")
    if isinstance(sigma, bool) or not 0.0 <= value < MAX_SIGMA:
        raise ConfigError(
            f"{name} {sigma!r} is not valid; give a relative standard deviation in [0, 1) "
            "(0 = the forecast is exact)"
        )
    return value


def hourly_errors(seed: int, stream: int, hours: int) -> np.ndarray:
    """ε_h for ``hours`` hours: standard normal, clipped to ±:data:`CLIP`."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), stream]))
    return np.clip(rng.standard_normal(hours), -CLIP, CLIP)


def actual_day(
    profile: DayProfile, seed: int, load_noise: float = 0.0, participation_noise: float = 0.0
) -> DayProfile:
    """The day that actually happens around the forecast ``profile`` (module docstring).

    Returns ``profile`` itself when both noise levels are 0.
    """
    load_noise = check_noise("load noise", load_noise)
    participation_noise = check_noise("participation noise", participation_noise)
    if load_noise == 0.0 and participation_noise == 0.0:
        return profile
    n = len(profile.load_multiplier)
    lam = np.asarray(profile.load_multiplier, dtype=float)
    part = np.asarray(profile.participation, dtype=float)
    if load_noise:
        factor = np.maximum(1.0 + load_noise * hourly_errors(seed, LOAD_STREAM, n), 0.0)
        lam = np.minimum(lam * factor, MAX_LOAD_MULTIPLIER)
    if participation_noise:
        eta = hourly_errors(seed, PARTICIPATION_STREAM, n)
        part = np.clip(part * (1.0 + participation_noise * eta), 0.0, 1.0)
    return DayProfile(profile.name, lam, part, profile.v2g_active, profile.source)
