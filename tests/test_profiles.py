import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from v2gctl.errors import ConfigError
from v2gctl.profiles import COLUMNS, load_profile, parse_profile


def _csv(rows):
    return "hour,load_multiplier,participation,v2g_active\n" + "\n".join(rows) + "\n"


def _good_rows():
    return [f"{h},1.0,{0.5 if 6 <= h <= 22 else 0},{1 if 6 <= h <= 22 else 0}" for h in range(24)]


@pytest.mark.parametrize("name, peak", [("mild", 1.5), ("aggressive", 3.0)])
def test_shipped_profiles(name, peak):
    profile = load_profile(name)
    assert profile.load_multiplier.max() == pytest.approx(peak)
    assert profile.load_multiplier.min() == pytest.approx(peak / 6, rel=0.01)
    window = profile.v2g_active
    assert window.tolist() == [6 <= h <= 22 for h in range(24)]
    assert np.all(profile.participation[window] >= 0.45)
    assert np.all(profile.participation[window] <= 0.85)
    assert np.all(profile.participation[~window] == 0)


def test_user_profile_by_path(tmp_path):
    path = tmp_path / "day.csv"
    path.write_text("# a comment\n" + _csv(_good_rows()))
    profile = load_profile(path)
    assert profile.load_multiplier.tolist() == [1.0] * 24


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda r: r[:-1], "23 data rows, expected 24"),
        (lambda r: [*r[:3], "3,abc,0,0", *r[4:]], "row 5, column load_multiplier: 'abc' is not"),
        (lambda r: [*r[:3], "3,-1,0,0", *r[4:]], "row 5, column load_multiplier: -1 is outside"),
        (lambda r: [*r[:3], "3,,0,0", *r[4:]], "row 5, column load_multiplier: missing value"),
        (lambda r: [*r[:3], "3,1,1.5,0", *r[4:]], "row 5, column participation: 1.5 is outside"),
        (lambda r: [*r[:3], "3,1,0,2", *r[4:]], "row 5, column v2g_active: 2 must be 0 or 1"),
        (lambda r: [*r[:3], "7,1,0,0", *r[4:]], "row 5, column hour: hour 7 out of order"),
        (lambda r: [*r[:3], "3,1,0", *r[4:]], "row 5: 3 fields, expected 4"),
        (lambda r: [*r[:3], "3,nan,0,0", *r[4:]], "not a finite number"),
    ],
)
def test_bad_profiles_name_file_row_and_column(tmp_path, mutate, message):
    path = tmp_path / "bad.csv"
    path.write_text(_csv(mutate(_good_rows())))
    with pytest.raises(ConfigError) as info:
        load_profile(path)
    assert str(path) in str(info.value)
    assert message in str(info.value)


def test_missing_column_and_unknown_name():
    with pytest.raises(ConfigError, match="missing column"):
        parse_profile("hour,load_multiplier\n0,1\n")
    with pytest.raises(ConfigError, match="mild"):
        load_profile("no-such-profile")


@given(st.text(max_size=300))
def test_parser_fuzz_only_clean_errors(text):
    try:
        profile = parse_profile(text)
    except ConfigError as exc:
        assert "\n" not in str(exc)
    else:
        assert len(profile.load_multiplier) == 24


@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=24, max_size=24))
def test_parser_fuzz_numbers(values):
    rows = [f"{h},{v!r},0,0" for h, v in enumerate(values)]
    try:
        profile = parse_profile(",".join(COLUMNS) + "\n" + "\n".join(rows))
    except ConfigError as exc:
        assert "column load_multiplier" in str(exc)
    else:
        assert np.all((profile.load_multiplier >= 0) & (profile.load_multiplier <= 20))
