"""Bad input to every command: one line on stderr naming the value, a documented exit code.

Each case is what a user could plausibly type or have on disk; none may show a traceback.
"""

from __future__ import annotations

import json
import shutil

import pytest
from click.testing import CliRunner

from v2gctl.cli import main, one_line
from v2gctl.resources import shipped_dir

POLICY = shipped_dir("policies") / "ieee34-890.json"


def invoke(args: list[str]):
    return CliRunner().invoke(main, [str(a) for a in args], prog_name="v2gctl")


def assert_one_line_error(result, code: int, *needles: str, progress: bool = False) -> None:
    """The error is stderr's one line (its last, after progress lines where ``progress``)."""
    assert result.exit_code == code, (result.exit_code, result.output, result.exception)
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    lines = result.stderr.splitlines()[-1:] if progress else result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("v2gctl: error: "), result.stderr
    assert "Traceback" not in result.output
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


@pytest.fixture
def files(tmp_path):
    """Broken inputs on disk: a feeder that does not compile, policies that cannot be used."""
    (tmp_path / "broken.dss").write_text("clear\nnew line.l1 bus1=a bus2=b\n")
    (tmp_path / "fleet.toml").write_text("[fleet\n")
    for name, edit in {
        "nohubs": lambda m: m.pop("hubs"),
        "badarch": lambda m: m["hyperparameters"].update(net_arch="big"),
        "badobs": lambda m: m.update(observation="magic"),
    }.items():
        meta = json.loads(POLICY.read_text())
        edit(meta)
        (tmp_path / f"{name}.json").write_text(json.dumps(meta))
        shutil.copy(POLICY.with_suffix(".pt"), tmp_path / f"{name}.pt")
    (tmp_path / "alist.json").write_text("[1, 2]")
    (tmp_path / "notjson.json").write_text("{not json")
    shutil.copy(POLICY, tmp_path / "truncated.json")
    (tmp_path / "truncated.pt").write_bytes(POLICY.with_suffix(".pt").read_bytes()[:1000])
    return tmp_path


SIM = ["simulate", "--no-ev-constraints", "--force"]


@pytest.mark.parametrize(
    "args, needles",
    [
        (["--feeder", "{d}/broken.dss"], ["OpenDSS rejected", "broken.dss"]),
        (["--seed", "-1"], ["'--seed': -1", "x>=0"]),
        (["--q-max", "nan"], ["q_max_kvar nan must be in (0, 1e6)"]),
        (["--hubs", "890,,844"], ["empty entry"]),
        (["--hub-vminpu", "1.5"], ["vminpu 1.5", "(0, 1)"]),
        (["--format", "xml"], ["'xml' is not one of"]),
        (["--controller", "droop", "--option", "vv=off", "--option", "bogus=1"], ["'bogus'"]),
        (["--controller", "sac", "--option", "policy={d}/nohubs.json"], ["hubs is missing"]),
        (["--controller", "sac", "--option", "policy={d}/badarch.json"], ["net_arch"]),
        (["--controller", "sac", "--option", "policy={d}/badobs.json"], ["observation is 'magic'"]),
        (["--controller", "sac", "--option", "policy={d}/alist.json"], ["not a JSON object"]),
        (["--controller", "sac", "--option", "policy={d}/notjson.json"], ["not valid JSON"]),
        (["--controller", "sac", "--option", "policy={d}/truncated.json"], ["truncated.pt"]),
        (["--controller", "sac", "--option", "policy={d}/missing.json"], ["does not exist"]),
        (["--controller", "sac", "--hubs", "844"], ["no shipped SAC policy", "hubs 844"]),
        (["--controller", "sac", "--option", f"policy={POLICY}", "--hubs", "844"],
         ["trained for hubs 890, not 844"]),
        (["--controller", "sac", "--feeder", "ieee34mod2"], ["ieee34Mod2.dss"]),
    ],
)  # fmt: skip
def test_simulate_bad_input(files, args, needles):
    args = [a.replace("{d}", str(files)) for a in args]
    result = invoke([*SIM, "--output", files / "out", *args])
    assert_one_line_error(result, 2, *needles)


def test_bad_fleet_file_is_a_config_error_for_simulate_and_compare(files):
    for command in (["simulate"], ["compare", "--controllers", "none"]):
        result = invoke([*command, "--fleet", files / "fleet.toml", "--output", files / "o"])
        assert_one_line_error(result, 2, "fleet.toml: not valid TOML")


def test_compare_bad_input(files):
    out = ["--output", files / "c", "--force"]
    assert_one_line_error(
        invoke(["compare", *out, "--feeder", files / "broken.dss"]), 2, "OpenDSS rejected"
    )
    assert_one_line_error(invoke(["compare", *out, "--controllers", "dropo"]), 2, "'dropo'")
    assert_one_line_error(invoke(["compare", *out, "--seed", "-3"]), 2, "--seed")
    missing = invoke(["compare", *out, "--controllers", "none,nosuchmod:Ctrl"])
    assert_one_line_error(missing, 2, "no module named 'nosuchmod'")
    assert_one_line_error(invoke(["compare", *out, "--controllers", ":"]), 2, "package.module")


def test_compare_exit_4_only_when_no_run_succeeded(files, plugin_dist):
    """A plugin that crashes in act() fails its rows; with nothing else, compare exits 4."""
    source = (
        "class Broken:\n    def __init__(self, ctx, **kw): pass\n    def reset(self, s): pass\n"
    )
    source += "    def act(self, obs): raise RuntimeError('boom')\n"
    plugin_dist("broken-ctrl", "0.1", {"brokenctrl": source}, {})
    out = ["--output", files / "c", "--force"]
    failed = invoke(["compare", *out, "--controllers", "brokenctrl:Broken"])
    assert_one_line_error(failed, 4, "no run of the comparison succeeded", progress=True)
    assert "boom" in failed.stderr
    mixed = invoke(["compare", *out, "--controllers", "none,brokenctrl:Broken", "--format", "json"])
    assert mixed.exit_code == 0, mixed.output
    rows = json.loads(mixed.stdout)
    assert {r["controller"]: r["summary"] is None for r in rows} == {
        "none": False,
        "brokenctrl:Broken": True,
    }


def test_sweep_bad_input(files):
    out = ["--output", files / "s", "--ev-constraints", "off", "--workers", "1"]
    bad_option = invoke(["sweep", *out, "--controllers", "droop", "--option", "droop.vv=maybe"])
    assert_one_line_error(bad_option, 2, "options of droop", "'maybe'")
    assert not (files / "s" / "tasks.jsonl").exists()  # nothing ran
    assert_one_line_error(
        invoke(["sweep", *out, "--feeder", files / "broken.dss"]), 2, "OpenDSS rejected"
    )
    assert_one_line_error(invoke(["sweep", *out, "--workers", "0"]), 2, "'--workers': 0")
    assert_one_line_error(invoke(["sweep", *out, "--seeds", "-1"]), 2, "--seeds = '-1'")


@pytest.mark.parametrize(
    "args, needles",
    [
        (["--steps", "0"], ["steps=0", ">= 1"]),
        (["--seed", "-1"], ["--seed"]),
        (["--reward", "nope"], ["unknown reward 'nope'", "paper"]),
        (["--observation", "nope"], ["unknown observation 'nope'"]),
        (["--tau", "5"], ["tau=5.0", "(0, 1]"]),
        (["--gamma", "nan"], ["gamma=nan"]),
        (["--learning-starts", "-5"], ["learning_starts=-5"]),
        (["--net-arch", "0"], ["net_arch='0'"]),
        (["--net-arch", "a,b"], ["--net-arch 'a,b'"]),
        (["--hubs", "999"], ["'999'", "valid buses"]),
        (["--feeder", "{d}/broken.dss"], ["OpenDSS rejected"]),
        (["--lam-min", "5", "--lam-max", "1"], ["(5.0, 1.0)"]),
        (["--episode-length", "0"], ["episode length 0"]),
        (["--resume"], ["config.json is missing"]),
    ],
)
def test_train_bad_input(files, args, needles):
    args = [a.replace("{d}", str(files)) for a in args]
    result = invoke(["train", "--phase1", "--steps", "5", "--output", files / "t", *args])
    assert_one_line_error(result, 2, *needles)
    assert not (files / "t" / "model.zip").exists()


def test_report_bad_input_and_existing_output(tmp_path):
    assert_one_line_error(invoke(["report", tmp_path / "nope"]), 2, "does not exist")
    assert_one_line_error(invoke(["report", tmp_path]), 2, "holds neither compare.json")
    run = tmp_path / "run"
    assert invoke([*SIM, "--output", run]).exit_code == 0
    taken = tmp_path / "taken"
    taken.mkdir()
    (taken / "mine.txt").write_text("keep")
    refused = invoke(["report", run, "--output", taken])
    assert_one_line_error(refused, 2, "--force")
    assert sorted(p.name for p in taken.iterdir()) == ["mine.txt"]
    assert invoke(["report", run, "--output", taken, "--force"]).exit_code == 0
    assert (taken / "report.html").is_file()
    assert invoke(["report", run, "--output", run]).exit_code == 0  # its own folder: default


def test_usage_errors_are_one_line():
    assert_one_line_error(invoke(["simulat"]), 2, "No such command 'simulat'", "v2gctl --help")
    assert_one_line_error(invoke(["--bogus"]), 2, "'--bogus'")
    assert_one_line_error(invoke(["train"]), 2, "'--phase1'", "v2gctl train --help")
    assert_one_line_error(invoke(["report"]), 2, "'RUN_DIR'")


def test_one_line_joins_library_messages():
    assert one_line("compile failed\n  [file: x.dss, line: 1]\n") == (
        "compile failed [file: x.dss, line: 1]"
    )


def test_unsolvable_hour_names_hour_and_load_multiplier(monkeypatch, tmp_path):
    """A power flow that never converges is exit 3 with the hour and λ, never a stale value."""
    from v2gctl.engine import FeederEngine

    monkeypatch.setattr(FeederEngine, "_try_solve", lambda self: False)
    result = invoke([*SIM, "--output", tmp_path / "x"])
    assert_one_line_error(result, 3, "hour 0:", "did not converge at load multiplier 0.45")
    assert not (tmp_path / "x" / "hourly.csv").exists()


def test_collapsed_hours_are_flagged_and_warned(tmp_path):
    """λ=20 converges (loads fall back to constant impedance): flagged, on stderr too."""
    rows = ["hour,load_multiplier,participation,v2g_active"]
    rows += [f"{h},{20 if h == 5 else 1},0.5,0" for h in range(24)]
    profile = tmp_path / "heavy.csv"
    profile.write_text("\n".join(rows) + "\n")
    result = invoke([*SIM, "--profile", profile, "--format", "json", "--output", tmp_path / "o"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)["summary"]
    assert summary["collapse_hours"] == 1 and summary["node_min_pu"] < 0.1
    assert "v2gctl: warning: a node is below 0.5 pu in hour(s) 5 (λ 20 to 20" in result.stderr
    calm = invoke([*SIM, "--format", "json", "--output", tmp_path / "calm"])
    assert json.loads(calm.stdout)["summary"]["collapse_hours"] == 0
    assert calm.stderr == ""


def test_compare_warns_once_per_distinct_collapse(tmp_path):
    """Every run that shares the same collapsed hours is named on one warning line."""
    rows = ["hour,load_multiplier,participation,v2g_active"]
    rows += [f"{h},{20 if h == 5 else 1},0.5,0" for h in range(24)]
    profile = tmp_path / "heavy.csv"
    profile.write_text("\n".join(rows) + "\n")
    result = invoke(["compare", "--profile", profile, "--controllers", "none,droop",
                     "--format", "json", "--output", tmp_path / "c"])  # fmt: skip
    assert result.exit_code == 0, result.output
    warnings = [line for line in result.stderr.splitlines() if "warning" in line]
    assert len(warnings) == 1, warnings
    assert warnings[0].startswith("v2gctl: warning: 4 runs (") and "hour(s) 5 (λ 20" in warnings[0]


@pytest.mark.parametrize(
    "args",
    [
        ["compare", "--controllers", "none", "--profile", "~0"],
        ["simulate", "--controller", "none", "--feeder", "~nosuchuser0/master.dss"],
        ["simulate", "--controller", "none", "--output", "~nosuchuser0/out"],
    ],
)
def test_a_tilde_that_names_no_user_is_a_one_line_error(args):
    from click.testing import CliRunner

    from v2gctl.cli import main

    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2, (result.output, result.exception)
    assert "names no user's home folder" in result.output
    assert "Traceback" not in result.output
