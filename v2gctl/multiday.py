"""Multi-day runs: consecutive days on one fleet, and their day-by-day table.

:meth:`v2gctl.simulation.DaySimulator.run_days` simulates the days (the fleet's SOH and wear
carry over; each EV recharges overnight, behind the meter, to its first morning's SOC).
``v2gctl simulate --days N`` writes :func:`days_frame` as ``days.csv``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import pandas as pd

    from v2gctl.simulation import DayResult

#: Longest multi-day run: ten years of days (a droop day at one hub takes ~40 ms).
MAX_DAYS = 3650


def days_frame(results: Sequence[DayResult]) -> pd.DataFrame:
    """One row per day: its number, then every summary figure of that day."""
    import pandas as pd

    rows: list[dict[str, Any]] = [
        {"day": r.meta.get("day", i + 1), **r.summary} for i, r in enumerate(results)
    ]
    return pd.DataFrame(rows)
