"""Fleet TOML loading and validation."""

from __future__ import annotations

import pytest

from v2gctl.errors import ConfigError
from v2gctl.fleet import FleetConfig, load_fleet, parse_fleet


def test_default_fleet_has_the_papers_evs():
    cfg = load_fleet("default")
    assert cfg == FleetConfig()  # the file and the dataclass defaults agree
    assert (cfg.capacity_kwh, cfg.c_rate, cfg.soh_initial_min) == (75.0, 0.5, 0.95)
    assert (cfg.soc_initial_min, cfg.soc_initial_max) == (0.2, 0.9)
    assert cfg.charge_efficiency == cfg.discharge_efficiency == 0.96
    assert cfg.reactive_power == "battery"


def test_capacity_ah_makes_a_new_full_pack_store_its_rating():
    cfg = FleetConfig()
    v_mean = cfg.cells_series * (cfg.ocv_a + cfg.ocv_b / 2)
    assert cfg.capacity_ah * v_mean / 1000 == pytest.approx(cfg.capacity_kwh)


def test_user_file_overrides_defaults(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text("[fleet]\nevs_per_hub = 7\n[hub]\nreactive_power = 'inverter'\n")
    cfg = load_fleet(str(path))
    assert cfg.evs_per_hub == 7 and cfg.reactive_power == "inverter"
    assert cfg.capacity_kwh == 75.0


@pytest.mark.parametrize(
    ("data", "words"),
    [
        ({"battery": {"c_rate": 0}}, ["battery.c_rate", "(0, 10]"]),
        ({"battery": {"soc_min": 1.5}}, ["battery.soc_min", "[0, 1]"]),
        ({"fleet": {"evs_per_hub": 2.5}}, ["fleet.evs_per_hub", "integer"]),
        ({"fleet": {"evs_per_hub": True}}, ["fleet.evs_per_hub"]),
        ({"battery": {"capacity_kwh": "75"}}, ["battery.capacity_kwh", "number"]),
        ({"battery": {"colour": 1}}, ["battery.colour", "valid: capacity_kwh"]),
        ({"fleet": {"c_rate": 0.5}}, ["fleet.c_rate"]),
        ({"wheels": {}}, ["[wheels]", "valid: fleet"]),
        ({"hub": {"reactive_power": "magic"}}, ["'magic'", "battery, inverter"]),
        ({"battery": {"soc_min": 0.6, "soc_max": 0.5}}, ["battery.soc_min", "battery.soc_max"]),
        ({"battery": {"cell_v_max": 3.0, "cell_v_min": 2.0}}, ["no usable window"]),
    ],
)
def test_bad_fields_name_the_file_field_and_range(data, words):
    with pytest.raises(ConfigError) as err:
        parse_fleet(data, source="my.toml")
    message = str(err.value)
    assert "my.toml" in message
    for word in words:
        assert word in message


def test_missing_and_broken_files_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="default"):
        load_fleet("no-such-fleet")
    bad = tmp_path / "bad.toml"
    bad.write_text("[fleet\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_fleet(str(bad))
