"""Issue 15: one-line errors (not tracebacks) for plugin faults, damaged run folders and odd
input files, and the documentation a plugin author works from."""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from v2gctl.cli import main
from v2gctl.errors import ConfigError, PluginError, V2GError
from v2gctl.profiles import parse_profile
from v2gctl.simulation import DaySimulator, Scenario

ROOT = Path(__file__).resolve().parents[1]
SIM = ["simulate", "--no-ev-constraints", "--format", "json"]

FAULTY = """
import numpy as np
from v2gctl.controllers.base import Controller

class Raiser(Controller):
    def act(self, observation):
        raise RuntimeError("boom")

class Words(Controller):
    def act(self, observation):
        return [["0.5", "0.1"]]

class NotANumber(Controller):
    def act(self, observation):
        return np.array([[np.nan, 0.0]])
"""


def invoke(args):
    return CliRunner().invoke(main, [str(a) for a in args], prog_name="v2gctl")


def one_line_error(result, code):
    assert result.exit_code == code, (result.exit_code, result.output, result.exception)
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("v2gctl: error: "), result.stderr
    return lines[0]


@pytest.fixture
def faulty(plugin_dist):
    return plugin_dist(
        "faulty-ctl",
        "1.2",
        {"faulty_mod": FAULTY},
        {"raiser": "faulty_mod:Raiser", "words": "faulty_mod:Words"}
        | {"nan": "faulty_mod:NotANumber"},
    )


@pytest.mark.parametrize(
    ("name", "says"),
    [
        ("raiser", "failed in hour 6: RuntimeError: boom"),
        ("words", "broke its contract in hour 6: it returned [['0.5', '0.1']] (dtype <U3)"),
        ("nan", "broke its contract in hour 6: it returned a non-finite action [[nan, 0.0]]"),
    ],
)
def test_a_plugin_that_breaks_in_act_is_one_line_exit_4(faulty, name, says):
    line = one_line_error(invoke([*SIM, "--controller", name]), 4)
    assert f"controller {name!r} (faulty_mod:" in line and "from faulty-ctl 1.2)" in line
    assert says in line


# -- report on damaged folders ----------------------------------------------------------------
@pytest.fixture(scope="module")
def saved_runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    assert invoke([*SIM, "--output", root / "sim"]).exit_code == 0
    compare = ["compare", "--controllers", "none,droop", "--format", "json"]
    assert invoke([*compare, "--output", root / "cmp"]).exit_code == 0
    return root


@pytest.mark.parametrize(
    ("folder", "file", "damage", "says"),
    [
        ("sim", "hourly.csv", "cut", "is truncated (its last line is cut off)"),
        ("sim", "voltages.csv", "lines", "is truncated or damaged (20 hours, expected 24)"),
        ("sim", "hourly.csv", "lines", "is truncated or damaged (hours or hubs missing)"),
        ("sim", "voltages.csv", "delete", "is missing: the run folder is incomplete"),
        ("sim", "hourly.csv", "delete", "is missing: the run folder is incomplete"),
        ("cmp", "droop-noev-hourly.csv", "delete", "is missing: the run folder is incomplete"),
        ("cmp", "droop-ev-voltages.csv", "cut", "is truncated (its last line is cut off)"),
        ("cmp", "none-ev-hourly.csv", "empty", "is truncated (its last line is cut off)"),
    ],
)
def test_report_on_a_damaged_run_names_the_file(saved_runs, tmp_path, folder, file, damage, says):
    import shutil

    run = tmp_path / folder
    shutil.copytree(saved_runs / folder, run)
    path = run / file
    data = path.read_bytes()
    if damage == "cut":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "lines":
        path.write_bytes(b"".join(data.splitlines(keepends=True)[:21]))
    elif damage == "empty":
        path.write_bytes(b"")
    else:
        path.unlink()
    line = one_line_error(invoke(["report", run]), 2)
    assert str(path) in line and says in line


# -- a plugin whose import kills the interpreter ----------------------------------------------
SEGFAULT = "import os, signal\nos.kill(os.getpid(), signal.SIGSEGV)\n"


def test_a_plugin_whose_import_segfaults_does_not_take_v2gctl_down(plugin_dist):
    site = plugin_dist("crashy", "0.1", {"crashy_mod": SEGFAULT}, {"crashy": "crashy_mod:C"})
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(ROOT)])}
    listing = subprocess.run(
        [sys.executable, "-m", "v2gctl", "controllers", "--format", "json"],
        capture_output=True, text=True, env=env, timeout=120,
    )  # fmt: skip
    assert listing.returncode == 0, listing.stderr
    rows = {r["name"]: r for r in json.loads(listing.stdout)}
    assert rows["droop"]["loads"] and not rows["crashy"]["loads"]
    assert rows["crashy"]["error"] == (
        "controller 'crashy' from crashy 0.1 failed to load: importing crashy_mod crashed the "
        "Python process (SIGSEGV)"
    )
    code = "from v2gctl.comparison import default_controllers as d; print(repr(d()))"
    chosen = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    names, notes = eval(chosen.stdout)
    assert "droop" in names and "crashy" not in names
    assert any("'crashy' skipped" in n and "SIGSEGV" in n for n in notes)
    run = subprocess.run(
        [sys.executable, "-m", "v2gctl", *SIM, "--controller", "crashy"],
        capture_output=True, text=True, env=env, timeout=120,
    )  # fmt: skip
    assert run.returncode == 4 and "crashed the Python process (SIGSEGV)" in run.stderr


# -- profile files ----------------------------------------------------------------------------
def _profile_text(header="hour,load_multiplier,participation,v2g_active", cell="1.0"):
    rows = [f"{h},{cell if h == 3 else '1.0'},0.5,{int(6 <= h <= 22)}" for h in range(24)]
    return "\n".join([header, *rows]) + "\n"


def test_a_profile_with_a_byte_order_mark_loads(tmp_path):
    path = tmp_path / "bom.csv"
    path.write_bytes(b"\xef\xbb\xbf" + _profile_text().encode())
    result = invoke([*SIM, "--profile", path, "--output", tmp_path / "out"])
    assert result.exit_code == 0, result.output
    assert parse_profile("\ufeff" + _profile_text()).load_multiplier[3] == 1.0


def test_a_profile_column_given_twice_is_refused():
    header = "hour,load_multiplier,participation,v2g_active,load_multiplier"
    text = "\n".join([header, *(f"{h},1.0,0.5,1,2.0" for h in range(24))])
    with pytest.raises(ConfigError, match="column 'load_multiplier' appears more than once"):
        parse_profile(text, source="p.csv")


@pytest.mark.parametrize("cell", ["1_0", "١", "0x1", "1,0"])
def test_profile_numbers_are_plain_decimals(cell):
    text = _profile_text(cell=f'"{cell}"')
    with pytest.raises(ConfigError, match=rf"row 5, column load_multiplier: '{cell}' is not a"):
        parse_profile(text, source="p.csv")


# -- docs and suggestions ---------------------------------------------------------------------
def _doc_examples() -> dict[str, str]:
    text = (ROOT / "docs" / "controllers.md").read_text(encoding="utf-8")
    return dict(re.findall(r"```python\n# my_package/(\w+)\.py\n(.*?)```", text, flags=re.S))


def test_the_controller_docs_examples_run():
    examples = _doc_examples()
    assert set(examples) == {"fixed", "fleet_share"}
    namespace: dict = {}
    exec(compile(examples["fleet_share"], "fleet_share.py", "exec"), namespace)
    exec(compile(examples["fixed"], "fixed.py", "exec"), namespace)
    sim = DaySimulator(Scenario(hubs=("890", "844", "832")))
    baseline = sim.run(sim.make_controller("none")).summary
    fleet = sim.run(namespace["FleetShare"](sim.context()))
    assert fleet.hourly["p_set_kw"].max() > 0
    assert fleet.summary["violation_hours"] < baseline["violation_hours"]
    fixed = sim.run(namespace["FixedQ"](sim.context(), share="0.8"))
    active = fixed.hourly["v2g_active"].astype(bool)
    assert np.allclose(fixed.hourly.loc[active, "a_q"], 0.8)
    with pytest.raises(ConfigError, match="FixedQ has no option 'x'"):
        namespace["FixedQ"](sim.context(), x="1")


def test_the_sac_refusal_on_another_feeder_suggests_a_command_that_parses():
    from v2gctl.commands.train import train
    from v2gctl.resources import resolve_feeder

    line = one_line_error(invoke([*SIM, "--controller", "sac", "--feeder", "ieee34mod2"]), 2)
    command = re.search(r"train one: (v2gctl train [^,]+),", line).group(1)
    args = shlex.split(command)[2:]
    ctx = train.make_context("train", [a.replace("RUN", "/tmp/run") for a in args])
    assert resolve_feeder(ctx.params["feeder"]) == resolve_feeder("ieee34mod2")
    assert ctx.params["hubs"] == "890" and ctx.params["phase1"]


def test_the_readme_exit_code_table_matches_the_error_classes():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme.split("### Exit codes", 1)[1].split("###", 1)[0]
    table = dict(re.findall(r"^\| (\d+) \| (.*?) \|", section, flags=re.M))
    codes = {cls.exit_code for cls in (V2GError, ConfigError, PluginError)}
    assert codes <= {int(c) for c in table}
    assert "broke its contract" in table[str(PluginError.exit_code)]
    assert "`act` raised, or returned a wrong shape, NaN/inf" in table[str(PluginError.exit_code)]
    assert "disk full" in table[str(ConfigError.exit_code)]
    assert "truncated" in table[str(ConfigError.exit_code)]


# -- random controller outputs ----------------------------------------------------------------
FUZZ = """
from v2gctl.controllers.base import Controller

OUTPUT = None

class Fuzz(Controller):
    def act(self, observation):
        return OUTPUT
"""

_shapes = st.sampled_from([(), (0,), (1,), (2,), (3,), (1, 2), (2, 1), (1, 1, 2), (2, 2), (4,)])
_values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([0.0, -0.5, 1.0, 1e308, -1e308, 1e-320, 7.0]),
)


def _array(shape: tuple[int, ...], values: list[float], dtype: str) -> np.ndarray:
    with np.errstate(invalid="ignore", over="ignore"):  # NaN or 1e308 as int: any value
        return np.resize(np.array(values, dtype=float), shape).astype(dtype)


_arrays = st.builds(
    _array,
    _shapes,
    st.lists(_values, min_size=1, max_size=6),
    st.sampled_from(["float64", "float32", "int64", "int8", "bool", "complex128", "object"]),
)
_outputs = st.one_of(
    _arrays,
    st.lists(st.one_of(_values, st.text(max_size=3), st.none()), max_size=3),
    st.lists(st.lists(_values, max_size=3), max_size=3),
    st.sampled_from([None, "1,0", {"a_p": 1}, [[0.5, 0.5], [0.1]], b"ab"]),
)


def _valid(output) -> np.ndarray | None:
    """The clipped request a valid output stands for (``None``: the run must stop)."""
    try:
        a = np.asarray(output)
    except ValueError:
        return None
    if a.dtype.kind not in "iuf" or a.shape not in ((1, 2), (2,)):
        return None
    a = a.astype(float).reshape(1, 2)
    return np.clip(a, -1, 1) if np.isfinite(a).all() else None


def _same_request(requested: np.ndarray, wanted: np.ndarray) -> bool:
    """Every active hour's recorded request is the wanted one (hourly.csv keeps 10 digits)."""
    return np.allclose(requested, np.repeat(wanted, len(requested), 0), rtol=1e-9, atol=0)


@pytest.fixture(scope="module")
def fuzz_module(tmp_path_factory):
    root = tmp_path_factory.mktemp("fuzz")
    (root / "fuzz_ctl.py").write_text(FUZZ)
    sys.path.insert(0, str(root))
    import importlib

    module = importlib.import_module("fuzz_ctl")
    yield module, root
    sys.path.remove(str(root))
    sys.modules.pop("fuzz_ctl", None)


@settings(max_examples=30, deadline=None)
@given(output=_outputs)
def test_random_controller_outputs_through_simulate(fuzz_module, output):
    module, root = fuzz_module
    module.OUTPUT = output
    out = root / "sim"
    result = invoke([*SIM, "--controller", "fuzz_ctl:Fuzz", "--output", out, "--force"])
    wanted = _valid(output)
    assert "Traceback" not in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    if wanted is None:
        line = one_line_error(result, 4)
        assert "controller 'fuzz_ctl:Fuzz' (fuzz_ctl:Fuzz)" in line and "in hour 6" in line
    else:
        assert result.exit_code == 0, result.output
        hourly = json.loads(result.stdout)
        assert hourly["controller"] == "fuzz_ctl:Fuzz"
        import pandas as pd

        rows = pd.read_csv(out / "hourly.csv")
        active = rows[rows["v2g_active"].astype(bool)]
        requested = active[["a_p", "a_q"]].to_numpy()
        assert _same_request(requested, wanted)


@settings(max_examples=8, deadline=None)
@given(output=_outputs)
def test_random_controller_outputs_through_compare(fuzz_module, output):
    module, root = fuzz_module
    module.OUTPUT = output
    args = ["compare", "--controllers", "none,fuzz_ctl:Fuzz", "--format", "json"]
    result = invoke([*args, "--output", root / "cmp", "--force"])
    assert result.exit_code == 0, result.output  # the baseline's rows succeed
    rows = {(r["controller"], r["ev_constraints"]): r for r in json.loads(result.stdout)}
    wanted = _valid(output)
    for ev in (False, True):
        row = rows[("fuzz_ctl:Fuzz", ev)]
        if wanted is None:
            assert row["summary"] is None
            assert "controller 'fuzz_ctl:Fuzz'" in row["error"] and "hour 6" in row["error"]
        else:
            assert row["summary"] is not None, row["error"]
            import pandas as pd

            hourly = pd.read_csv(root / "cmp" / f"{row['prefix']}hourly.csv")
            active = hourly[hourly["v2g_active"].astype(bool)]
            requested = active[["a_p", "a_q"]].to_numpy()
            assert _same_request(requested, wanted)
