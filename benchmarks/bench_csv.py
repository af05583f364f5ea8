"""Writing result tables: the row-at-a-time CSV writer against pandas' ``to_csv``.

Run: ``python benchmarks/bench_csv.py [--nodes 8500] [--repeats 30]``. Both produce the same
bytes (checked here too); timed in this one process, interleaved, by CPU time: a day's
voltage table of an IEEE 8500-node-sized feeder (24 hours x ``--nodes`` random per-unit
voltages) and a real IEEE 34 day's ``hourly.csv`` (five hubs, EV fleet). Target: the writer
takes at most half of pandas' time on the wide table.
"""

from __future__ import annotations

import argparse

import numpy as np
import pandas as pd
from _timing import clock, typical

from v2gctl.csv_text import frame_to_csv
from v2gctl.simulation import DaySimulator, Scenario

TARGET = 0.5


def compare(frame: pd.DataFrame, index: bool, repeats: int) -> tuple[float, float]:
    """Typical seconds of (this writer, pandas) for ``frame``."""
    ours, theirs = [], []
    expected = frame.to_csv(index=index, float_format="%.10g", lineterminator="\n")
    assert frame_to_csv(frame, index=index) == expected, "not pandas' bytes"
    for _ in range(repeats):
        t0 = clock()
        frame_to_csv(frame, index=index)
        t1 = clock()
        frame.to_csv(index=index, float_format="%.10g", lineterminator="\n")
        t2 = clock()
        ours.append(t1 - t0)
        theirs.append(t2 - t1)
    return typical(ours), typical(theirs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, default=8500)
    parser.add_argument("--repeats", type=int, default=30)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    wide = pd.DataFrame(
        rng.uniform(0.9, 1.1, (24, args.nodes)), columns=[f"n{i}.1" for i in range(args.nodes)]
    )
    wide.index.name = "hour"
    sim = DaySimulator(Scenario(hubs=("890", "844", "832", "830", "860"), profile="aggressive"))
    hourly = sim.run(sim.make_controller("droop"), name="droop").hourly
    ours, theirs = compare(wide, True, args.repeats)
    print(
        f"voltages, 24 x {args.nodes}: {ours * 1e3:.1f} ms vs pandas {theirs * 1e3:.1f} ms; "
        f"ratio {ours / theirs:.2f}x (target <= {TARGET}x)"
    )
    ours, theirs = compare(hourly, False, args.repeats)
    print(
        f"hourly.csv, IEEE 34 five hubs with EVs ({len(hourly)} rows): {ours * 1e3:.2f} ms vs "
        f"pandas {theirs * 1e3:.2f} ms; ratio {ours / theirs:.2f}x"
    )


if __name__ == "__main__":
    main()
