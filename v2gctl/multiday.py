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


def day_row(result: DayResult) -> dict[str, Any]:
    """A day's row of :func:`days_frame`: its number, then every figure of its summary."""
    return {"day": result.meta["day"], **result.summary}


def days_frame(rows: Sequence[dict[str, Any]]) -> pd.DataFrame:
    """The day-by-day table from :func:`day_row` rows (kept instead of whole days)."""
    import pandas as pd

    return pd.DataFrame(list(rows))
