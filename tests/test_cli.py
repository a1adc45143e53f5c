"""The ``iauv`` command line: exit status 0 / 1 / 2, one-line errors on stderr, JSON summary, drawings."""

from __future__ import annotations

import importlib.metadata
import json
import os
import re
import subprocess
import sys
import types
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from test_runner import FakeVehicle

from iauv.executive.registry import behaviours
from iauv.tools import cli

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).parent / "data" / "missions"
BASIC = str(DATA / "basic.yaml")


def fake_factory(calls: list | None = None):
    def make(seed, scenario=None, perception="model"):
        if calls is not None:
            calls.append((seed, scenario, perception))
        return FakeVehicle()

    return make


def test_run_succeeds_with_exit_0_and_writes_the_json_summary(tmp_path, capsys):
    out = tmp_path / "summary.json"
    calls = []
    code = cli.main(
        ["run", BASIC, "--seed", "4", "--json", str(out), "--perception", "images"],
        vehicle_factory=fake_factory(calls),
    )
    assert code == 0
    summary = json.loads(out.read_text())
    assert summary["status"] == "SUCCESS" and summary["seed"] == 4 and summary["ticks"] > 0
    assert calls == [(4, None, "images")]
    assert "mission basic: SUCCESS" in capsys.readouterr().err


def test_run_of_a_failing_mission_exits_1_and_prints_json_to_stdout(tmp_path, capsys):
    mission = tmp_path / "m.yaml"
    mission.write_text("mission: m\ntree: {fail: {reason: NOT_SEATED, message: probes not seated}}\n")
    code = cli.main(["run", str(mission), "--json", "-", "--quiet"], vehicle_factory=fake_factory())
    captured = capsys.readouterr()
    assert code == 1
    summary = json.loads(captured.out)
    assert summary["status"] == "FAILURE"
    assert summary["failures"][0]["reason"] == "NOT_SEATED"
    assert captured.err == ""  # --quiet


def test_run_timeout_option_sets_the_mission_timeout(capsys, tmp_path):
    mission = tmp_path / "m.yaml"
    mission.write_text("mission: m\ntree: {idle: }\n")
    code = cli.main(
        ["run", str(mission), "--timeout-s", "2", "--json", "-", "--quiet"], vehicle_factory=fake_factory()
    )
    summary = json.loads(capsys.readouterr().out)
    assert code == 1 and summary["failures"][0]["reason"] == "MISSION_TIMEOUT"
    assert summary["sim_time_s"] == pytest.approx(2.0)


@pytest.mark.parametrize("action", ["stop", "surface"])
def test_on_failure_surface_makes_the_stub_stack_drive_the_vehicle_up_and_stop_leaves_it_where_it_is(
        tmp_path, capsys, action):
    """``iauv run --on-failure surface`` on the stub: the failed mission leaves the stack ascending (w =
    -0.3 m/s, renewed by the stack every control cycle until within 0.5 m of the surface, stack/vehicle.py),
    so stepping the simulation on brings the vehicle up from its 3 m start; with ``stop`` it stays at its
    depth. (Before the stack renewed it, the controller's 1 s limit on an unrenewed request cut the ascent
    to a one-second kick.)"""
    from iauv.tools.simulated import make_stub_vehicle

    made = []

    def factory(seed, scenario=None, perception="model", **options):
        made.append(make_stub_vehicle(seed, scenario, perception, **options))
        return made[-1]

    mission = tmp_path / "m.yaml"
    mission.write_text("mission: m\ntree: {fail: {reason: NOT_SEATED, message: probes not seated}}\n")
    code = cli.main(["run", str(mission), "--perception", "model", "--on-failure", action, "--quiet",
                     "--json", str(tmp_path / "s.json")], vehicle_factory=factory)
    assert code == 1
    vehicle = made[0]
    start_depth_m = vehicle.truth()["vehicle"]["position_m"][2]
    assert start_depth_m > 2.0
    vehicle.advance(20.0)
    depth_m = vehicle.truth()["vehicle"]["position_m"][2]
    if action == "surface":
        assert depth_m < 0.5
    else:
        assert depth_m == pytest.approx(start_depth_m, abs=0.2)


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["run", BASIC, "--seed", "x"], "iauv run: argument --seed: invalid seed 'x'"),
        (["run", BASIC, "--seed", "-1"], "iauv run: argument --seed: invalid seed '-1'"),
        (["run", BASIC, "--perception", "sonar"], "iauv run: argument --perception: invalid choice: 'sonar'"),
        (["run", BASIC, "--timeout-s", "0"], "iauv run: argument --timeout-s: invalid duration '0'"),
        (["run", "no/such/mission.yaml"], "no/such/mission.yaml: no such file"),
        (["run", BASIC, "--scenario", "no/such/scenario.yaml"], "--scenario: no such file"),
        (["run", BASIC, "--json", "no/such/dir/out.json"], "--json: no such directory"),
        # Checked before the run, so that the summary is not lost after it.
        (["run", BASIC, "--json", "."], "--json: '.' is a directory"),
        (["run", BASIC, "--json", ""], "--json: '' is not a file name"),
        (["run", BASIC, "--json", "x" * 300], "iauv: 'xxxx"),
        # A path the system refuses, wherever it is first used: one line naming it.
        (["run", BASIC, "--scenario", "a" * 300 + ".yaml"], "iauv: 'aaaa"),
        (["replay", "b/" * 3000 + "x.mcap"], "iauv: 'b/b/"),
        (["show", BASIC, "--log", "x.mcap", "--at", "nan"], "iauv show: argument --at: invalid mission time"),
        (["run", BASIC, "--monitor", "0", "--speed", "1e-11"], "iauv run: argument --speed: invalid speed"),
        (["run", BASIC, "--live", "0", "--rate", "1e-11"], "iauv run: argument --rate: invalid rate"),
        (["show", BASIC, "--format", "png"], "iauv show: argument --format: invalid choice: 'png'"),
        (["check"], "iauv check: give at least one file"),
        (["fly"], "iauv: argument command: invalid choice: 'fly'"),
        ([], "iauv: the following arguments are required: command"),
    ],
)
def test_invalid_input_prints_one_line_and_exits_2(argv, expected, capsys):
    assert cli.main(argv, vehicle_factory=fake_factory()) == 2
    err = capsys.readouterr().err
    assert err.startswith(expected), err
    assert err.count("\n") == 1


def test_check_reports_each_invalid_file_on_its_own_line(tmp_path, capsys):
    bad1 = tmp_path / "a.yaml"
    bad1.write_text("mission: a\ntree: {wait: {}}\n")
    bad2 = tmp_path / "b.yaml"
    bad2.write_text("")
    assert cli.main(["check", BASIC, str(bad1), str(bad2)]) == 2
    captured = capsys.readouterr()
    assert captured.out.startswith(f"{BASIC}: ok (mission 'basic'")
    lines = captured.err.splitlines()
    assert len(lines) == 2
    assert lines[0].endswith("a.yaml:2:14: wait: missing parameter 'duration_s'")
    assert lines[1].endswith("b.yaml:1:1: the file is empty; expected a mapping")


def test_check_of_valid_missions_exits_0(capsys):
    assert cli.main(["check", BASIC, str(DATA / "intervention.yaml")]) == 0


@pytest.mark.parametrize("fmt", ["ascii", "unicode"])
def test_show_draws_the_tree_as_text(fmt, capsys):
    assert cli.main(["show", BASIC, "--format", fmt]) == 0
    out = capsys.readouterr().out
    assert "Work" in out and "settle" in out and "on PANEL_LOST" in out


def test_show_dot_lists_every_node_and_edge(capsys):
    assert cli.main(["show", str(DATA / "intervention.yaml"), "--format", "dot"]) == 0
    out = capsys.readouterr().out
    nodes = [line for line in out.splitlines() if "[label=" in line]
    edges = [line for line in out.splitlines() if "->" in line]
    assert out.startswith('digraph "intervention"') and len(edges) == len(nodes) - 1
    assert 'label="Redock\\nretry [phase Redocking]"' in out


def test_show_svg_is_well_formed_with_one_box_per_node_and_no_overlaps(capsys):
    assert cli.main(["show", str(DATA / "intervention.yaml"), "--format", "svg"]) == 0
    root = ET.fromstring(capsys.readouterr().out)
    ns = {"s": "http://www.w3.org/2000/svg"}
    rects = [(float(r.get("x")), float(r.get("y")), float(r.get("width")), float(r.get("height")))
             for r in root.iterfind(".//s:rect", ns)]
    edges = [p for p in root.iterfind(".//s:path", ns) if p.get("class") == "edge"]
    assert len(edges) == len(rects) - 1
    for (_, y, _, h), (_, y2, _, _) in zip(rects, rects[1:], strict=False):
        assert y2 >= y + h          # one row per node, top-down: no two boxes overlap


def test_show_svg_of_the_triton_mission_stays_narrow(capsys):
    assert cli.main(["show", str(ROOT / "missions" / "triton.yaml"), "--format", "svg"]) == 0
    root = ET.fromstring(capsys.readouterr().out)
    assert float(root.get("width")) < 1400           # the outline is as wide as its deepest label


def test_show_labels_parameters_guard_conditions_and_try_roles(capsys):
    assert cli.main(["show", str(ROOT / "missions" / "triton.yaml"), "--format", "ascii"]) == 0
    out = capsys.readouterr().out
    assert "|-- " in out and "`-- " in out and "\u2500" not in out
    assert "detection.panel.age_s < " in out and "else PANEL_LOST" in out
    assert "force_n=35" in out
    assert "body: " in out and "cleanup: " in out
    assert cli.main(["show", str(ROOT / "missions" / "triton.yaml"), "--format", "unicode"]) == 0
    assert "\u251c\u2500\u2500 " in capsys.readouterr().out


def test_behaviours_json_lists_every_behaviour_with_parameters(capsys):
    assert cli.main(["behaviours", "--json"]) == 0
    listed = {entry["name"]: entry for entry in json.loads(capsys.readouterr().out)}
    assert set(listed) == set(behaviours())
    assert listed["wait"]["parameters"]["duration_s"]["required"] is True
    assert listed["fail"]["parameters"]["reason"]["default"] == "FAILED"


def test_behaviours_text_shows_parameters_with_units(capsys):
    assert cli.main(["behaviours"]) == 0
    assert "duration_s (float, required)" in capsys.readouterr().out


def test_schema_prints_a_json_schema(capsys):
    assert cli.main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert schema["$schema"].endswith("2020-12/schema") and "node" in schema["$defs"]


def test_python_dash_m_executive_is_the_command_line():
    done = subprocess.run(
        [sys.executable, "-m", "iauv", "check", BASIC], capture_output=True, text=True, check=False
    )
    assert done.returncode == 0 and "ok" in done.stdout
    done = subprocess.run(
        [sys.executable, "-m", "iauv", "check", "missing.yaml"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 2 and done.stderr == "missing.yaml: no such file\n"


def test_default_mission_prefers_triton_then_dock(tmp_path, monkeypatch):
    monkeypatch.setattr(cli, "bundled_missions_dir", lambda: tmp_path)
    assert cli.default_mission() == tmp_path / "dock.yaml"
    (tmp_path / "triton.yaml").write_text("mission: t\ntree: {succeed: }\n")
    assert cli.default_mission() == tmp_path / "triton.yaml"


def test_run_on_the_stub_vehicle_stops_at_the_timeout_and_leaves_the_vehicle_safe(capsys):
    pytest.importorskip("iauv.tools.simulated")
    code = cli.main(
        [
            "run",
            str(cli.bundled_missions_dir() / "dock.yaml"),
            "--seed",
            "2",
            "--timeout-s",
            "3",
            "--json",
            "-",
            "--quiet",
        ]
    )
    summary = json.loads(capsys.readouterr().out)
    assert code == 1
    assert summary["failures"][-1]["reason"] == "MISSION_TIMEOUT"
    assert summary["phases"][-1]["status"] == "HALTED"  # the phase running at the timeout
    assert summary["world"]["docked"] is False
    assert summary["sim_time_s"] == pytest.approx(3.0)


def test_run_with_a_malformed_scenario_exits_2_with_one_line(tmp_path, capsys):
    pytest.importorskip("iauv.tools.simulated")
    scenario = tmp_path / "s.yaml"
    scenario.write_text("no_such_key: 1\n")
    assert cli.main(["run", BASIC, "--scenario", str(scenario), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(str(scenario)) and err.count("\n") == 1


def test_check_accepts_library_files_and_checks_their_subtrees(tmp_path, capsys):
    good = tmp_path / "lib.yaml"
    good.write_text("subtrees:\n  s:\n    tree: {succeed: }\n")
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        "subtrees:\n  s:\n    parameters: {t: {type: float, default: 1}}\n    tree:\n"
        "      retry: {attempts: 0, child: {wait: {duration_s: $t}}}\n"
    )
    assert cli.main(["check", str(good)]) == 0
    assert capsys.readouterr().out.endswith("lib.yaml: ok (library, subtrees: s)\n")
    assert cli.main(["check", str(bad)]) == 2
    assert capsys.readouterr().err.endswith("bad.yaml:5:25: retry: 'attempts' must be >= 1\n")


def test_run_hands_the_seed_scenario_and_perception_mode_to_the_vehicle_factory(tmp_path, capsys):
    scenario = tmp_path / "s.yaml"
    scenario.write_text("name: still water\n")
    calls = []
    assert (
        cli.main(
            ["run", BASIC, "--seed", "11", "--scenario", str(scenario), "--quiet"],
            vehicle_factory=fake_factory(calls),
        )
        == 0
    )
    [(seed, loaded, perception)] = calls
    assert (seed, loaded.name, perception) == (11, "still water", "images")  # images: the default


def test_version_prints_the_installed_package_version():
    done = subprocess.run([sys.executable, "-m", "iauv", "--version"], capture_output=True, text=True,
                          check=False)
    assert done.returncode == 0
    assert done.stdout == f"iauv {importlib.metadata.version('iauv')}\n"


@pytest.mark.parametrize(("command", "argument", "words"), [
    ("check", "FILE", "mission, subtree library or scenario files"),
    ("show", "mission", "mission file (YAML) whose tree to draw"),
])
def test_the_positional_arguments_are_described_in_help(command, argument, words, capsys):
    with pytest.raises(SystemExit) as done:
        cli.main([command, "--help"])
    assert done.value.code == 0
    out = " ".join(capsys.readouterr().out.split())   # argparse wraps the help text
    assert f"positional arguments: {argument} {words}" in out


def test_the_readme_command_table_lists_every_command():
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    commands = set(cli.make_parser()._subparsers._group_actions[0].choices)
    assert commands >= {"run", "replay", "check", "show", "behaviours", "schema", "campaign", "plot"}
    for command in commands:
        assert f"| `iauv {command}" in readme, command


LOGGING = ("mission: talk\ntree:\n  sequence:\n    - wait: {duration_s: 0.5}\n"
           "    - log: {message: half a second}\n    - log: {message: look out, level: warning}\n")


def test_log_lines_are_progress_lines_and_quiet_silences_both(tmp_path, capsys):
    mission = tmp_path / "talk.yaml"
    mission.write_text(LOGGING)
    assert cli.main(["run", str(mission)], vehicle_factory=fake_factory()) == 0
    lines = capsys.readouterr().err.splitlines()
    assert "[    0.5 s] log: half a second" in lines
    assert "[    0.5 s] warning: look out" in lines
    assert any(line.startswith("[    0.5 s] mission talk: SUCCESS") for line in lines)
    assert all(re.match(r"^\[ *\d+\.\d s\] ", line) for line in lines), lines   # one format
    assert cli.main(["run", str(mission), "--quiet"], vehicle_factory=fake_factory()) == 0
    assert capsys.readouterr().err == ""


def test_the_run_names_its_scenario_in_the_first_line_and_the_summary(tmp_path, capsys):
    scenario = tmp_path / "calm.yaml"
    scenario.write_text("name: calm\n")

    def make(seed, scenario_path=None, perception="model"):
        vehicle = FakeVehicle()
        vehicle.scenario = types.SimpleNamespace(name="calm")
        return vehicle

    assert cli.main(["run", BASIC, "--scenario", str(scenario), "--json", "-"], vehicle_factory=make) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["scenario"] == {"name": "calm", "file": str(scenario)}
    first = captured.err.splitlines()[0]
    assert first == f"[    0.0 s] mission basic, scenario calm ({scenario}), seed 0, perception images"


def _complete(line: str, tmp_path: Path) -> list[str]:
    """What the shell gets for a Tab at the end of ``line`` (argcomplete's own protocol, as bash uses it)."""
    out = tmp_path / "completions"
    env = {**os.environ, "_ARGCOMPLETE": "1", "_ARGCOMPLETE_SHELL": "bash", "COMP_LINE": line,
           "COMP_POINT": str(len(line)), "_ARGCOMPLETE_IFS": "\n", "_ARGCOMPLETE_STDOUT_FILENAME": str(out)}
    done = subprocess.run([sys.executable, "-m", "iauv"], env=env, capture_output=True, text=True,
                          check=False, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    return [word.rstrip() for word in out.read_text().split("\n")]   # a lone match ends with a space


def test_shell_completion_offers_commands_options_and_yaml_files(tmp_path):
    assert set(_complete("iauv c", tmp_path)) == {"campaign", "check"}
    assert "--perception" in _complete("iauv run --p", tmp_path)
    (tmp_path / "dock.yaml").write_text("mission: d\ntree: {succeed: }\n")
    (tmp_path / "notes.txt").write_text("")
    assert [w for w in _complete("iauv check ", tmp_path) if not w.startswith("-")] == ["dock.yaml"]
