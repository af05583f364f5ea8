"""The sweep grid: axis parsing, the TOML file, overrides, validation and the task list."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given
from hypothesis import strategies as st

from v2gctl.errors import ConfigError
from v2gctl.sweep import grid as g


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("0-9", tuple(range(10))),
        ("3", (3,)),
        ("0-2,5,1", (0, 1, 2, 5)),
        ([4, 2, 4], (4, 2)),
        (["0-1", 7], (0, 1, 7)),
    ],
)
def test_parse_seeds(text, expected):
    assert g.parse_seeds("--seeds", text) == expected


@pytest.mark.parametrize("bad", ["3-1", "-1", "a", "1-b", "", "0,,1", [True], [1.5], 7])
def test_parse_seeds_refuses_with_the_field_and_what_is_valid(bad):
    with pytest.raises(ConfigError, match=r"--seeds = .* is not valid; give "):
        g.parse_seeds("--seeds", bad)


@given(st.integers(0, 50), st.integers(0, 50), st.lists(st.integers(0, 200), max_size=5))
def test_parse_seeds_ranges_and_singles_cover_exactly_their_integers(lo, span, singles):
    text = ",".join([f"{lo}-{lo + span}", *map(str, singles)])
    seeds = g.parse_seeds("--seeds", text)
    assert set(seeds) == set(range(lo, lo + span + 1)) | set(singles)
    assert len(seeds) == len(set(seeds))


def test_switches_numbers_and_hub_sets():
    assert g.parse_switches("x", "on,off") == (True, False)
    assert g.parse_switches("x", [False, "yes"]) == (False, True)
    assert g.parse_load_scales("x", "0.9,1,1.1") == (0.9, 1.0, 1.1)
    assert g.parse_fleet_sizes("x", [10, "20"]) == (10, 20)
    assert g.parse_hub_sets("x", ["890", "890,844"]) == (("890",), ("890", "844"))
    assert g.parse_hub_sets("x", "890") == (("890",),)
    for parse, bad, valid in [
        (g.parse_switches, "maybe", "use on, off"),
        (g.parse_load_scales, "0", r"\(0, 10\]"),
        (g.parse_load_scales, "11", r"\(0, 10\]"),
        (g.parse_fleet_sizes, "0", r"\[1, 100000\]"),
        (g.parse_fleet_sizes, [2.5], r"\[1, 100000\]"),
    ]:
        with pytest.raises(ConfigError, match=valid):
            parse(f"--{parse.__name__}", bad)
    with pytest.raises(ConfigError, match="listed twice"):
        g.parse_hub_sets("--hubs", ["890,890"])


def test_option_pairs():
    pairs = ["droop.curve=ieee1547-b", "pkg.mod:Ctl.gain = 2", "droop.k=1"]
    assert g.parse_option_pairs(pairs) == {
        "droop": {"curve": "ieee1547-b", "k": "1"},
        "pkg.mod:Ctl": {"gain": "2"},
    }
    with pytest.raises(ConfigError, match=r"CONTROLLER\.KEY=VALUE"):
        g.parse_option_pairs(["curve=ieee"])


GRID_TOML = """
[grid]
profiles = ["mild", "aggressive"]
hubs = ["890", "890,844,832,830,860"]
controllers = "none,droop"
ev_constraints = [true, false]
seeds = "0-2"
load_scale = [0.9, 1.1]
fleet_size = [10, 20]

[scenario]
feeder = "ieee34"
hub_vminpu = 0.5
regulators = false

[options.droop]
curve = "ieee1547-b"
"""


def test_load_grid_reads_every_section(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(GRID_TOML)
    grid = g.load_grid(path)
    assert grid.profiles == ("mild", "aggressive")
    assert grid.hubs == (("890",), ("890", "844", "832", "830", "860"))
    assert grid.controllers == ("none", "droop")
    assert grid.seeds == (0, 1, 2)
    assert grid.fixed["hub_vminpu"] == 0.5 and grid.fixed["fleet"] == "default"
    assert grid.options == {"droop": {"curve": "ieee1547-b"}}
    assert grid.source == f"grid {path}"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[grids]\nseeds = 1", r"unknown section \[grids\]; valid: grid, scenario, options"),
        ("[grid]\nseed = 1", r"unknown field grid.seed; valid: profiles, hubs, controllers"),
        ("[grid]\nseeds = 'x'", r"grid.seeds = 'x' is not valid"),
        ("[grid]\nfleet_size = [0]", r"grid.fleet_size = 0 is not valid; give integers"),
        ("[scenario]\nload = 1", r"unknown field scenario.load; valid: feeder, p_max_kw"),
        ("[scenario]\np_max_kw = -5", r"scenario.p_max_kw = -5 is not valid; give a positive"),
        ("[scenario]\nregulators = 'yes'", r"scenario.regulators = 'yes' is not valid; use true"),
        ("[options]\ndroop = 1", r"options.droop = 1 is not valid; give KEY = VALUE"),
        ("[grid\n", r"not valid TOML"),
    ],
)
def test_load_grid_errors_name_the_file_the_field_and_what_is_valid(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message) as info:
        g.load_grid(path)
    assert str(path) in str(info.value)


def test_relative_profile_paths_are_taken_from_the_grid_folder(tmp_path):
    from v2gctl.resources import shipped_dir

    (tmp_path / "data").mkdir()
    csv = tmp_path / "data" / "day.csv"
    csv.write_text((shipped_dir("profiles") / "mild.csv").read_text())
    path = tmp_path / "sweep.toml"
    path.write_text('[grid]\nprofiles = ["data/day.csv", "mild"]\n')
    assert g.load_grid(path).profiles == (str(tmp_path / "data" / "day.csv"), "mild")


def test_command_line_overrides_the_file(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(GRID_TOML)
    grid = g.with_overrides(
        g.load_grid(path),
        {"seeds": "5", "profiles": None, "hubs": ["844"]},
        {"hub_vminpu": 0.9},
        {"droop": {"k": "1"}},
    )
    assert grid.seeds == (5,) and grid.profiles == ("mild", "aggressive")
    assert grid.hubs == (("844",),)
    assert grid.fixed["hub_vminpu"] == 0.9
    assert grid.options == {"droop": {"curve": "ieee1547-b", "k": "1"}}
    with pytest.raises(ConfigError, match="command line: --seeds = 'x'"):
        g.with_overrides(grid, {"seeds": "x"}, {}, {})


def test_tasks_are_the_product_without_duplicates(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(GRID_TOML)
    grid = g.load_grid(path)
    tasks = grid.tasks()
    # EV on: every fleet size; EV off: the fleet size does not matter, so once.
    per_ev = {True: len(grid.fleet_size), False: 1}
    expected = 2 * 2 * 2 * 3 * 2 * sum(per_ev.values())
    assert len(tasks) == expected == len({t.task_id for t in tasks})
    assert all(t.fleet_size is None for t in tasks if not t.scenario.ev_constraints)
    assert {t.fleet_size for t in tasks if t.scenario.ev_constraints} == {10, 20}
    droop = [t for t in tasks if t.controller == "droop"]
    assert all(dict(t.options) == {"curve": "ieee1547-b"} for t in droop)
    assert all(t.options == () for t in tasks if t.controller == "none")
    assert all(t.scenario.hub_vminpu == 0.5 for t in tasks)
    # Controllers innermost, then seeds: a scenario's tasks are adjacent.
    assert [t.controller for t in tasks[:4]] == ["none", "droop", "none", "droop"]
    assert [t.scenario.seed for t in tasks[:4]] == [0, 0, 1, 1]
    combos = {
        (t.scenario.profile, t.scenario.hubs, t.scenario.load_scale, t.scenario.seed) for t in tasks
    }
    assert combos == set(itertools.product(grid.profiles, grid.hubs, grid.load_scale, grid.seeds))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"profiles": ("mildd",)}, r"command line: profiles: profile 'mildd' is neither"),
        ({"hubs": (("999",),)}, r"command line: hubs: hub bus '999' .* valid buses: 800"),
        ({"controllers": ("dro",)}, r"command line: controllers: unknown controller 'dro'"),
        ({"options": {"sac": {"a": "1"}}}, r"options given for sac, which the grid does not"),
    ],
)
def test_validate_grid_fails_fast_with_the_valid_choices(change, message):
    grid = g.SweepGrid(ev_constraints=(False,))
    for key, value in change.items():
        setattr(grid, key, value)
    with pytest.raises(ConfigError, match=message):
        g.validate_grid(grid)


def test_validate_grid_accepts_the_defaults():
    g.validate_grid(g.SweepGrid())


def test_huge_grids_are_refused_before_building_tasks():
    from v2gctl.sweep.grid import MAX_SEEDS, MAX_TASKS, SweepGrid, parse_seeds

    with pytest.raises(ConfigError, match=f"at most {MAX_SEEDS}"):
        parse_seeds("--seeds", "0-1000000")
    grid = SweepGrid(
        profiles=("mild", "aggressive"),
        seeds=tuple(range(MAX_SEEDS)),
        controllers=tuple(f"c{i}" for i in range(6)),
    )
    with pytest.raises(ConfigError, match=f"more than {MAX_TASKS}"):
        grid.tasks()
