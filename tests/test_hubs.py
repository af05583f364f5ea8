import pytest
from hypothesis import given
from hypothesis import strategies as st

from v2gctl.errors import ConfigError
from v2gctl.hubs import Hub, make_hubs, parse_hub_buses


def test_parse_lists():
    assert parse_hub_buses("890") == ("890",)
    assert parse_hub_buses(" 890, 844 ,832,830,860") == ("890", "844", "832", "830", "860")


@pytest.mark.parametrize(
    "text, message",
    [
        ("890,890", "listed twice"),
        ("890,,844", "empty entry"),
        ("", "empty entry"),
        ("890;844", "not a bus name"),
    ],
)
def test_malformed_lists(text, message):
    with pytest.raises(ConfigError, match=message):
        parse_hub_buses(text)


def test_unknown_bus_lists_valid_ones():
    with pytest.raises(ConfigError) as info:
        make_hubs(("999",), ("890", "844"))
    assert "'999'" in str(info.value) and "844, 890" in str(info.value)


def test_ratings_validated():
    with pytest.raises(ConfigError, match="p_max_kw"):
        Hub("890", p_max_kw=-1)
    assert Hub("890").q_max_kvar == 400


@given(st.text(max_size=40))
def test_fuzz_hub_lists(text):
    try:
        buses = parse_hub_buses(text)
    except ConfigError as exc:
        assert "\n" not in str(exc)
    else:
        assert len(set(buses)) == len(buses) and all(buses)


@pytest.mark.parametrize("items", [[None], [["890"]], ["890", 3]])
def test_non_string_bus_entries_are_config_errors(items):
    # A grid file's `hubs = [[None]]` reached `.strip()` on None (AttributeError).
    with pytest.raises(ConfigError, match="not a bus name"):
        parse_hub_buses(items)
