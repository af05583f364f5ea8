"""The Gym envs refuse actions that are not exactly their action space's shape, or not finite.

Before, both envs reshaped any array with 2·n values: a ``(2, n)`` P-row/Q-row array was
rearranged into requests nobody asked for, and NaN reached the power flow.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from v2gctl.actions import ActionError, checked_action
from v2gctl.errors import PluginError
from v2gctl.rl.day_env import DayFleetEnv
from v2gctl.rl.env import VoltageRegulationEnv

TWO = "890,844"


@pytest.fixture(scope="module", params=["step", "day"])
def env(request):
    """Both envs with two hubs: action space (4,)."""
    if request.param == "step":
        made = VoltageRegulationEnv(hubs=TWO, episode_length=1000)
    else:
        made = DayFleetEnv(hubs=TWO)
    made.reset(seed=0)
    return made


@pytest.mark.parametrize(
    "action",
    [np.zeros((2, 2)), np.zeros((4, 1)), np.zeros((1, 4)), np.zeros(2), np.zeros(6), np.zeros(())],
    ids=["(2,2)", "(4,1)", "(1,4)", "(2,)", "(6,)", "()"],
)
def test_a_wrong_shape_is_refused_naming_both_shapes(env, action):
    with pytest.raises(ActionError) as info:
        env.step(action)
    message = str(info.value)
    assert f"shape {action.shape}" in message
    assert "expected a real array of shape (2*n_hubs,) = (4,)" in message


def test_the_p_row_q_row_layout_is_not_rearranged(env):
    """A (2, n) array [[P0, P1], [Q0, Q1]] has the right size, the wrong layout."""
    with pytest.raises(ValueError, match=r"shape \(2, 2\)"):
        env.step(np.array([[1.0, 1.0], [0.0, 0.0]], dtype=np.float32))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_actions_are_refused(env, bad):
    with pytest.raises(ActionError, match="non-finite"):
        env.step(np.array([0.5, bad, 0.0, 0.0], dtype=np.float32))


def test_strings_are_refused(env):
    with pytest.raises(ActionError, match="dtype"):
        env.step(np.array(["0.5", "0", "0", "0"]))


def test_a_refused_action_leaves_the_env_usable(env):
    with pytest.raises(ActionError):
        env.step(np.full(4, np.nan))
    _, reward, *_, info = env.step(np.array([1.0, 0.5, 0.0, 0.0], dtype=np.float32))
    assert np.isfinite(reward)
    if not info.get("solve_failed") and "hour" not in info:  # no fleet: the rating decides
        assert info["p_set_kw"][0] > 0 and info["p_set_kw"][1] == 0


def test_the_action_space_shape_is_accepted_and_clipped(env):
    _, _, *_, info = env.step(np.array([3.0, -7.0, 0.0, 0.0], dtype=np.float32))
    p_max, q_max = env.p_max, env.q_max
    assert info["p_set_kw"][0] <= p_max[0] + 1e-9 and info["q_set_kvar"][0] >= -q_max[0] - 1e-9


def test_the_day_env_passes_the_gymnasium_and_sb3_checkers():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    day = DayFleetEnv(hubs=TWO)
    check_env(day, skip_render_check=True)
    sb3_check_env(day, warn=True)


def test_an_action_error_is_a_plugin_error_and_a_value_error():
    """Exit code 4 on the CLI (a broken contract), a ValueError to Gymnasium code."""
    assert issubclass(ActionError, PluginError) and issubclass(ActionError, ValueError)


@settings(max_examples=60, deadline=None)
@given(
    n_hubs=st.integers(1, 5),
    shape=st.lists(st.integers(0, 10), min_size=0, max_size=3).map(tuple),
    values=st.floats(allow_nan=True, allow_infinity=True, width=32),
)
def test_flat_actions_are_accepted_only_at_the_action_space_shape(n_hubs, shape, values):
    action = np.full(shape, values, dtype=np.float32)
    if shape == (2 * n_hubs,) and np.isfinite(values):
        checked = checked_action(action, n_hubs, flat=True)
        assert checked.shape == (n_hubs, 2)
        assert np.array_equal(checked, np.clip(action.astype(float).reshape(n_hubs, 2), -1, 1))
    else:
        with pytest.raises(ActionError):
            checked_action(action, n_hubs, flat=True)
