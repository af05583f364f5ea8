"""Fuzz the CLI options: whatever the user types, only clean one-line errors come out."""

import subprocess
import sys

from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from v2gctl.cli import main

_text = st.text(
    st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=20
)
_option_values = st.one_of(
    st.tuples(st.just("--hubs"), st.one_of(_text, st.sampled_from(["890", "890,844", "800,"]))),
    st.tuples(st.just("--profile"), st.one_of(_text, st.sampled_from(["mild", "/etc/passwd"]))),
    st.tuples(st.just("--feeder"), st.one_of(_text, st.sampled_from(["ieee34", "/etc/hosts"]))),
    st.tuples(st.just("--p-max"), st.one_of(_text, st.sampled_from(["0", "-1", "nan", "1e9"]))),
    st.tuples(st.just("--hub-vminpu"), st.one_of(_text, st.sampled_from(["0.5", "2", "inf"]))),
    st.tuples(st.just("--seed"), st.one_of(_text, st.sampled_from(["-3", "1.5"]))),
    st.tuples(st.just("--controller"), st.one_of(_text, st.sampled_from(["none", "x:y"]))),
    st.tuples(st.just("--format"), _text),
)


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.lists(_option_values, min_size=1, max_size=3))
def test_simulate_options_fuzz(tmp_path, pairs):
    args = ["simulate", "--no-ev-constraints", "--output", str(tmp_path / "out"), "--force"]
    for flag, value in pairs:
        args += [flag, value]
    result = CliRunner().invoke(main, args)
    assert result.exit_code in (0, 2), (args, result.output, result.exception)
    if result.exit_code == 2:
        assert "Traceback" not in result.output
        assert result.exception is None or isinstance(result.exception, SystemExit)


def test_shell_completion_does_not_import_heavy_modules():
    code = (
        "import os, sys; os.environ.update({'_V2GCTL_COMPLETE': 'bash_complete',"
        " 'COMP_WORDS': 'v2gctl sim', 'COMP_CWORD': '1'});"
        "from v2gctl.cli import main\n"
        "try:\n    main(prog_name='v2gctl')\nexcept SystemExit:\n    pass\n"
        "heavy = [m for m in ('torch', 'stable_baselines3', 'opendssdirect', 'pandas',"
        " 'matplotlib', 'gymnasium') if m in sys.modules]; print('HEAVY', heavy)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "simulate" in out.stdout
    assert "HEAVY []" in out.stdout
