"""The row-at-a-time CSV writer gives pandas' bytes for every table it takes on."""

from __future__ import annotations

import numpy as np
import pandas as pd
from hypothesis import given, settings
from hypothesis import strategies as st

from v2gctl.csv_text import _fast_csv, columns_to_csv, frame_to_csv, matrix_to_csv
from v2gctl.simulation import DaySimulator, Scenario


def _pandas(frame: pd.DataFrame, index: bool) -> str:
    return frame.to_csv(index=index, float_format="%.10g", lineterminator="\n")


floats = st.floats(allow_nan=False, width=64) | st.sampled_from([0.0, -0.0, 1e-300, 5e-324])
cells = {
    "float": st.lists(floats, min_size=3, max_size=3),
    "int": st.lists(st.integers(-(2**62), 2**62), min_size=3, max_size=3),
    "bool": st.lists(st.booleans(), min_size=3, max_size=3),
    "str": st.lists(st.text(min_size=0, max_size=4), min_size=3, max_size=3),
    "nan": st.lists(floats | st.just(float("nan")), min_size=3, max_size=3),
}


@settings(max_examples=150, deadline=None)
@given(
    kinds=st.lists(st.sampled_from(sorted(cells)), min_size=1, max_size=5),
    data=st.data(),
    index=st.booleans(),
)
def test_bytes_equal_pandas(kinds, data, index):
    columns = {}
    for i, kind in enumerate(kinds):
        values = data.draw(cells[kind])
        columns[f"c{i}_{kind}"] = np.array(values, dtype=object) if kind == "str" else values
    frame = pd.DataFrame(columns)
    frame.index.name = "hour" if index else None
    assert frame_to_csv(frame, index=index) == _pandas(frame, index)
    if "str" not in kinds and len(kinds) + index > 1:  # pandas only for odd strings, one column
        assert _fast_csv(frame, index, "%.10g") == _pandas(frame, index)
    # The same table from its arrays (a day's hourly.csv): pandas' bytes, or None for pandas.
    arrays = {
        k: np.array(v, dtype=object) if "str" in k else np.array(v) for k, v in columns.items()
    }
    text = columns_to_csv(arrays)
    assert text is None or text == _pandas(pd.DataFrame(arrays), False)
    if "str" not in kinds and len(kinds) > 1:
        assert text is not None


@settings(max_examples=60, deadline=None)
@given(
    matrix=st.lists(
        st.lists(floats | st.just(float("nan")), min_size=3, max_size=3), min_size=1, max_size=4
    )
)
def test_a_matrix_with_its_row_numbers_is_pandas_bytes(matrix):
    """voltages.csv from the day's matrix: ``pd.DataFrame(matrix, columns=names)`` with its
    index named ``hour``, as :func:`frame_to_csv` writes it (``index=True``)."""
    values = np.array(matrix, dtype=float)
    frame = pd.DataFrame(values, columns=["a.1", "b.2", "c.3"])
    frame.index.name = "hour"
    assert matrix_to_csv(values, ("a.1", "b.2", "c.3"), "hour") == _pandas(frame, True)


def test_a_simulated_days_files_take_the_fast_path_and_equal_pandas():
    sim = DaySimulator(Scenario(hubs=("890", "844"), profile="aggressive"))
    result = sim.run(sim.make_controller("droop"), name="droop")
    for frame, index in ((result.hourly, False), (result.voltages, True)):
        fast = _fast_csv(frame, index, "%.10g")
        assert fast is not None and fast == _pandas(frame, index)
    assert columns_to_csv(result.columns) == _pandas(result.hourly, False)
    assert matrix_to_csv(result.voltage_matrix, result.node_names, "hour") == _pandas(
        result.voltages, True
    )
