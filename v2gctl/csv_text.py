"""CSV text of a result table, formatted a row at a time: pandas' bytes, several times faster.

``DataFrame.to_csv(float_format=...)`` formats every cell through its own Python call; for the
IEEE 8500-node feeder writing a day took longer than simulating it. Here each column gets one
``%`` conversion (``%.10g`` for floats, ``%d`` for integers, ``%s`` for booleans and plain
strings) and a whole row is one ``format % row``. The result is byte-identical to
``to_csv(index=..., float_format=..., lineterminator="\\n")`` (tested with hypothesis); a table
this fast path does not cover exactly (strings that need quoting or are missing, other
dtypes) is handed to pandas.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

#: Characters that make pandas (the csv module, minimal quoting) quote a field.
_NEEDS_QUOTES = frozenset(',"\n\r')


def frame_to_csv(frame: pd.DataFrame, *, index: bool = False, float_format: str = "%.10g") -> str:
    """``frame.to_csv(index=index, float_format=float_format, lineterminator="\\n")``."""
    fast = _fast_csv(frame, index, float_format)
    if fast is not None:
        return fast
    return frame.to_csv(index=index, float_format=float_format, lineterminator="\n")


def _fast_csv(frame: pd.DataFrame, index: bool, float_format: str) -> str | None:
    if isinstance(frame.columns, pd.MultiIndex) or isinstance(frame.index, pd.MultiIndex):
        return None
    names: list[Any] = list(frame.columns)
    if not names or not frame.columns.is_unique:
        return None
    block = frame.to_numpy() if _all_float64(frame) else None
    if block is not None and not np.isnan(block).any():
        # A wide numeric table (hours x nodes): one conversion for the whole block.
        formats, values = [float_format] * len(names), block.T.tolist()
    else:
        formats, values = [], []
        for name in names:
            converted = _column(frame[name], float_format)
            if converted is None:
                return None
            formats.append(converted[0])
            values.append(converted[1])
    if index:
        converted = _column(frame.index.to_series(index=frame.index), float_format)
        if converted is None:
            return None
        names.insert(0, "" if frame.index.name is None else frame.index.name)
        formats.insert(0, converted[0])
        values.insert(0, converted[1])
    return _joined(names, formats, values)


def columns_to_csv(columns: Mapping[str, np.ndarray], float_format: str = "%.10g") -> str | None:
    """``pd.DataFrame(columns)``'s :func:`frame_to_csv` text (no index) from the arrays
    themselves, or ``None`` where that needs pandas: a day's hourly table is written without
    building a DataFrame (a ``compare`` writes a dozen)."""
    arrays = list(columns.values())
    if not arrays or any(type(a) is not np.ndarray or a.ndim != 1 for a in arrays):
        return None
    if any(len(a) != len(arrays[0]) for a in arrays):
        return None  # pandas refuses it: let it say so
    formats, values = [], []
    for array in arrays:
        converted = _array_column(array, float_format)
        if converted is None:
            return None
        formats.append(converted[0])
        values.append(converted[1])
    return _joined(list(columns), formats, values)


def matrix_to_csv(
    matrix: np.ndarray, names: Sequence[str], index_name: str, float_format: str = "%.10g"
) -> str | None:
    """:func:`frame_to_csv` (``index=True``) of ``pd.DataFrame(matrix, columns=names)`` whose
    index (0, 1, ...) is named ``index_name``, from the matrix itself (``None``: pandas)."""
    if type(matrix) is not np.ndarray or matrix.ndim != 2 or matrix.dtype != np.float64:
        return None
    names = list(names)
    if len(names) != matrix.shape[1] or len(set(names)) != len(names):
        return None
    if not np.isnan(matrix).any():
        formats, values = [float_format] * len(names), matrix.T.tolist()
    else:
        formats, values = [], []
        for column in matrix.T:
            converted = _array_column(column, float_format)
            if converted is None:
                return None
            formats.append(converted[0])
            values.append(converted[1])
    index = list(range(matrix.shape[0]))
    return _joined([index_name, *names], ["%d", *formats], [index, *values])


def _joined(names: list[Any], formats: list[str], values: list[list[Any]]) -> str | None:
    """The header and one ``format % row`` per row (``None`` for names pandas would quote)."""
    if len(names) < 2 or not all(isinstance(n, str) and _plain(n) for n in names):
        return None  # the csv module quotes a row's only field when it is empty
    header = ",".join(names) + "\n"
    row = ",".join(formats) + "\n"
    return header + "".join([row % cells for cells in zip(*values, strict=True)])


def _all_float64(frame: pd.DataFrame) -> bool:
    dtypes = frame.dtypes
    return bool((dtypes == np.float64).all())


def _column(column: pd.Series, float_format: str) -> tuple[str, list[Any]] | None:
    """The ``%`` conversion and the Python values of one column, or None for pandas."""
    dtype = column.dtype
    if isinstance(dtype, np.dtype) and dtype.kind in "fiub":
        return _array_column(column.to_numpy(), float_format)
    if dtype.kind == "O" or isinstance(dtype, pd.StringDtype):
        return _strings(column.to_numpy(dtype=object).tolist())
    return None


def _array_column(data: np.ndarray, float_format: str) -> tuple[str, list[Any]] | None:
    """:func:`_column` of a column's numpy array (what a DataFrame built from it holds)."""
    dtype = data.dtype
    if dtype == np.float64:
        missing = np.isnan(data)
        if missing.any():  # pandas writes a missing value as an empty field
            cells = [float_format % v for v in data.tolist()]
            for i in np.flatnonzero(missing).tolist():
                cells[i] = ""
            return "%s", cells
        return float_format, data.tolist()
    if dtype.kind in "iu":
        return "%d", data.tolist()
    if dtype == np.bool_:
        return "%s", data.tolist()
    if dtype.kind == "O":
        return _strings(data.tolist())
    return None


def _strings(data: list[Any]) -> tuple[str, list[Any]] | None:
    """Plain strings as they are; anything else (quoting, missing values) for pandas."""
    if all(type(v) is str and _plain(v) for v in data):
        return "%s", data
    return None


def _plain(text: str) -> bool:
    """A string pandas writes as it is (no quoting; not empty, which the csv module may quote)."""
    return bool(text) and _NEEDS_QUOTES.isdisjoint(text)
