import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from v2gctl.metrics import day_summary, hourly_metrics

NODES = ("a.1", "a.2", "b.1")


def test_paper_figures_from_hourly_means():
    v = np.array([[1.0, 1.0, 1.0], [0.9, 0.9, 0.9], [1.06, 0.94, 1.0]])
    s = day_summary(v, NODES)
    assert s["mean"] == pytest.approx((1.0 + 0.9 + 1.0) / 3)
    assert s["min"] == pytest.approx(0.9)
    assert s["max"] == pytest.approx(1.0)
    assert s["violation_hours"] == 1
    assert s["node_hours_outside"] == 5
    assert s["hours_with_node_outside"] == 2
    assert (s["worst_node"], s["worst_bus"], s["worst_hour"]) == ("a.1", "a", 1)


# Values a hair from a threshold make a float mean of equal values fall under it; keep clear.
_volts = st.floats(0.3, 1.3).filter(lambda x: abs(x - 0.95) > 1e-9 and abs(x - 1.05) > 1e-9)


@given(arrays(float, (24, 3), elements=_volts))
def test_summary_invariants(v):
    s = day_summary(v, NODES)
    assert s["min"] <= s["mean"] <= s["max"]
    assert s["node_min_pu"] <= s["min"] and s["max"] <= s["node_max_pu"]
    assert 0 <= s["violation_hours"] <= 24
    assert s["violation_hours"] <= s["hours_with_node_outside"]
    h = hourly_metrics(v, NODES)
    assert (h["nodes_below"] + h["nodes_above"]).sum() == s["node_hours_outside"]
