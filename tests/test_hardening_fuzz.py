"""Fuzz the file parsers and the compare and sweep options: only clean ConfigErrors come out.

"Clean" means a :class:`ConfigError` whose message is one line; anything else (a KeyError, a
TypeError from comparing a string with a float...) would reach the user as a traceback.
"""

from __future__ import annotations

import dataclasses
import json
import math

from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from v2gctl.cli import main, one_line
from v2gctl.errors import ConfigError
from v2gctl.fleet.config import FleetConfig, load_fleet, parse_fleet
from v2gctl.resources import shipped_dir
from v2gctl.rl.policy_files import read_metadata
from v2gctl.sweep.grid import AXES, FIXED, SECTIONS, load_grid, parse_grid

FUZZ = settings(
    max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
_text = st.text(st.characters(blacklist_categories=("Cs",)), max_size=12)
_scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**12), 10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    _text,
    st.sampled_from(["0-9", "on", "mild", "890,844", "droop", "-1", "1e9", "off,on"]),
)
_values = st.recursive(_scalars, lambda inner: st.lists(inner, max_size=3), max_leaves=5)
_FLEET_KEYS = [f.name for f in dataclasses.fields(FleetConfig)]


def _clean(call) -> object:
    """Run ``call``: it returns, or raises a ConfigError with a message (the CLI prints it on
    one line, see ``test_one_line_joins_library_messages``). The result or the error."""
    try:
        return call()
    except ConfigError as exc:
        assert one_line(str(exc)), repr(exc)
        return exc


def _tables(sections: list[str], keys: list[str]):
    """A TOML-like document: known and unknown sections holding known and unknown keys."""
    key = st.one_of(st.sampled_from(keys), _text)
    table = st.dictionaries(key, _values, max_size=4)
    return st.dictionaries(
        st.one_of(st.sampled_from(sections), _text), st.one_of(table, _values), max_size=3
    )


@FUZZ
@given(_tables(["fleet", "battery", "ageing", "hub"], _FLEET_KEYS))
def test_parse_fleet_fuzz(data):
    out = _clean(lambda: parse_fleet(data, source="fuzz.toml"))
    if isinstance(out, FleetConfig):
        assert out.soc_min <= out.soc_max and out.evs_per_hub >= 1
        assert all(
            math.isfinite(v) for v in dataclasses.asdict(out).values() if isinstance(v, float)
        )


_toml_lines = st.lists(
    st.one_of(
        st.sampled_from(["[fleet]", "[battery]", "[hub]", "[ageing]", "[x]", "[fleet", "= 1"]),
        st.builds("{} = {}".format, st.sampled_from(_FLEET_KEYS), st.sampled_from(
            ["1", "-1", "0.5", "nan", "inf", '"a"', "[1, 2]", "true", "1e400", "{a = 1}"]
        )),
        _text,
    ),
    max_size=6,
)  # fmt: skip


@FUZZ
@given(_toml_lines)
def test_load_fleet_fuzz(tmp_path, lines):
    path = tmp_path / "fleet.toml"
    path.write_text("\n".join(lines), encoding="utf-8")
    _clean(lambda: load_fleet(path))


@FUZZ
@given(_tables(list(SECTIONS), [*AXES, *FIXED]))
def test_parse_grid_fuzz(data):
    _clean(lambda: parse_grid(data, source="grid fuzz.toml"))


@FUZZ
@given(st.binary(max_size=40) | _text.map(str.encode))
def test_load_grid_fuzz_bytes(tmp_path, blob):
    path = tmp_path / "grid.toml"
    path.write_bytes(b"[grid]\n" + blob)
    _clean(lambda: load_grid(path))


_SHIPPED = json.loads((shipped_dir("policies") / "ieee34-890.json").read_text())


@FUZZ
@given(
    st.dictionaries(st.sampled_from(sorted(_SHIPPED)), _values, max_size=4),
    st.lists(st.sampled_from(sorted(_SHIPPED)), max_size=3),
)
def test_read_policy_metadata_fuzz(tmp_path, changes, dropped):
    """The shipped metadata with fields replaced by junk or removed."""
    meta = {**_SHIPPED, **changes}
    for key in dropped:
        meta.pop(key, None)
    path = tmp_path / "policy.json"
    path.write_text(json.dumps(meta), encoding="utf-8")
    out = _clean(lambda: read_metadata(path))
    if isinstance(out, dict):
        assert out["observation"] in ("paper", "centered") and out["hubs"]


@FUZZ
@given(st.binary(max_size=60))
def test_read_policy_metadata_fuzz_bytes(tmp_path, blob):
    path = tmp_path / "policy.json"
    path.write_bytes(blob)
    _clean(lambda: read_metadata(path))


_option_text = st.text(
    st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=12
)


def _pairs(choices: dict[str, list[str]]):
    return st.lists(
        st.one_of(
            *(
                st.tuples(st.just(flag), st.one_of(_option_text, st.sampled_from(values)))
                for flag, values in choices.items()
            )
        ),
        min_size=1,
        max_size=3,
    )


def _assert_clean_cli(args: list[str]) -> None:
    result = CliRunner().invoke(main, args)
    assert result.exit_code in (0, 2), (args, result.output, result.exception)
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    if result.exit_code == 2:
        assert result.stderr.startswith("v2gctl: error: ") and result.stderr.count("\n") == 1


@settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    _pairs({
        "--hubs": ["890", "890,890", "844,"], "--profile": ["aggressive", "/etc/hosts"],
        "--p-max": ["0", "nan", "1e7"], "--seed": ["-1", "3", "x"],
        "--fleet": ["default", "/etc/hosts"], "--controllers": ["none", "none,", ",", "a:b"],
    })
)  # fmt: skip
def test_compare_options_fuzz(tmp_path, pairs):
    args = ["compare", "--controllers", "none", "--output", str(tmp_path / "c"), "--force"]
    for flag, value in pairs:
        args += [flag, value]
    _assert_clean_cli(args)


@settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    _pairs({
        "--seeds": ["0-2", "3-1", "-1", "0,,1"], "--hubs": ["890", "999", ""],
        "--load-scale": ["0", "1,nan", "2"], "--ev-constraints": ["on,off", "maybe"],
        "--fleet-size": ["0", "3", "1.5"], "--controllers": ["none", "droop", "nope"],
        "--option": ["droop.vv=off", "droop.x=1", "none", ".a=b"], "--workers": ["0", "1"],
    })
)  # fmt: skip
def test_sweep_options_fuzz(tmp_path, pairs):
    args = ["sweep", "--workers", "1", "--ev-constraints", "off", "--output", str(tmp_path / "s")]
    for flag, value in pairs:
        args += [flag, value]
    _assert_clean_cli([*args, "--force"])
