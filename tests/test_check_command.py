"""``iauv check`` reports every problem of a file (up to a limit), checks scenario files (by content or
with --scenario, including what only the world can check), and ``iauv schema --scenario`` prints the
JSON Schema scenario files follow."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest
import yaml

from iauv import limits
from iauv.tools.cli import main

ROOT = Path(__file__).resolve().parents[1]


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def test_check_reports_the_errors_of_every_branch_of_a_mission(tmp_path, capsys):
    path = write(tmp_path / "m.yaml", "mission: m\ntree:\n  sequence:\n    - wait: {duration_s: -1}\n"
                 "    - aproach: {}\n    - push: {force_n: true}\n"
                 "    - retry: {attempts: 0, child: {succeed: }}\n")
    assert main(["check", str(path)]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert [line.split(": ")[0] for line in lines] == [f"{path}:4:26", f"{path}:5:7", f"{path}:6:23",
                                                        f"{path}:7:25"]


def test_check_stops_at_the_error_limit(tmp_path, capsys):
    n = limits.MAX_REPORTED_ERRORS + 5
    children = "".join(f"    - wait: {{duration_s: -{i + 1}}}\n" for i in range(n))
    path = write(tmp_path / "m.yaml", "mission: m\ntree:\n  sequence:\n" + children)
    assert main(["check", str(path)]) == 2
    assert len(capsys.readouterr().err.splitlines()) == limits.MAX_REPORTED_ERRORS


def test_check_recognises_a_scenario_by_its_content(capsys):
    path = ROOT / "vehicles/stub/scenarios/tank_current.yaml"
    assert main(["check", str(path)]) == 0
    assert "ok (scenario" in capsys.readouterr().out


@pytest.mark.parametrize(("text", "expected"), [
    ("name: s\nstart: {frame: world, x_m: 500, y_m: 0, z_m: 2}\n", ":2:8: start pose"),
    ("name: s\nfaults:\n  - {kind: thruster_failure, at_s: 1, params: {thruster: 99}}\n",
     ":3:5: faults.0 (thruster_failure): thruster index 99 out of range"),
    ("name: s\nseed: true\n", ":2:7: 'seed': Input should be a valid integer"),
])
def test_check_scenario_reports_what_the_run_would_refuse(text, expected, tmp_path, capsys):
    path = write(tmp_path / "s.yaml", text)
    assert main(["check", "--scenario", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(str(path)) and expected in err and err.count("\n") == 1


def test_check_scenario_reports_every_problem_of_the_file_in_file_order(tmp_path, capsys):
    path = write(tmp_path / "s.yaml", (
        "name: several\n"
        "seed: true\n"
        "colour: blue\n"
        "start: {frame: world, x_m: 1.0e+12, y_m: 0, z_m: 2}\n"
        "faults:\n"
        "  - {kind: depth_spike, at_s: 5.0, params: {offset_m: '1', bogus: 2}}\n"
        "  - {kind: no_such_fault, at_s: 1.0}\n"))
    assert main(["check", "--scenario", str(path)]) == 2
    lines = capsys.readouterr().err.splitlines()
    where = [line.split(": ", 1)[0].removeprefix(str(path)) for line in lines]
    assert where == [":2:7", ":3:1", ":4:28", ":6:55", ":6:60", ":7:12"], lines
    assert "'seed'" in lines[0] and "unknown key 'colour'" in lines[1]
    assert "faults.0 (depth_spike) params: 'offset_m'" in lines[3] and "'bogus'" in lines[4]
    assert "'faults.1.kind'" in lines[5]


def test_schema_scenario_is_a_json_schema_the_bundled_scenarios_satisfy(capsys):
    assert main(["schema", "--scenario"]) == 0
    schema = json.loads(capsys.readouterr().out)
    jsonschema.Draft202012Validator.check_schema(schema)
    for path in sorted((ROOT / "vehicles/stub/scenarios").glob("*.yaml")):
        jsonschema.validate(yaml.safe_load(path.read_text(encoding="utf-8")), schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"name": "s", "bogus": 1}, schema)


MANY_ERRORS = """\
mission: bad-name
descripton: a typo in a top-level key
parameters:
  speed: {type: flot, default: 1.0}
  count: {type: int, default: 2}
  9lives: {type: int, default: 3}
include: [42, lib.yaml]
subtrees:
  good:
    tree: {wait: {duration_s: -1}}
  broken:
    tree: 3
  bad_default:
    parameters: {x: {type: int, default: 1.5}}
    tree: {succeed: {}}
tree:
  sequence:
    - call: {subtree: broken}
    - wait: {duration_s: $speed}
    - call: {subtree: good}
    - wait: {duration_s: $count, extra: 1}
"""


def test_check_reports_every_top_level_error_of_a_file_each_at_its_place(tmp_path, capsys):
    path = write(tmp_path / "m.yaml", MANY_ERRORS)
    lib = write(tmp_path / "lib.yaml", "subtrees:\n  fine: {tree: {succeed: {}}}\n  odd: {tree: {}, x: 1}\n")
    assert main(["check", str(path)]) == 2
    lines = capsys.readouterr().err.splitlines()
    where = [line.split(": ")[0] for line in lines]
    assert where == [f"{path}:1:10", f"{path}:2:1", f"{path}:4:17", f"{path}:6:3", f"{path}:7:11",
                     f"{path}:10:31", f"{path}:12:11", f"{path}:14:42", f"{path}:21:34", f"{lib}:3:19"]
    text = "\n".join(lines)
    for expected in ("'mission'", "unknown key 'descripton'", "'parameters.speed.type'",
                     "'parameters.9lives'",
                     "'include.0': Input should be a valid string", "'duration_s' must be >= 0",
                     "'subtrees.broken.tree'", "parameter 'x' default must be of type int",
                     "unknown parameter 'extra'", "unknown key 'x'"):
        assert expected in text
    # What uses a parameter or subtree already in error is not reported again.
    assert "$speed" not in text and "unknown subtree" not in text


def test_a_run_still_stops_at_the_first_error(tmp_path, capsys):
    path = write(tmp_path / "m.yaml", MANY_ERRORS)
    write(tmp_path / "lib.yaml", "subtrees: {}\n")
    assert main(["run", str(path), "--perception", "model", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"{path}:")


def test_top_level_errors_stop_at_the_error_limit_too(tmp_path, capsys):
    n = limits.MAX_REPORTED_ERRORS + 10
    keys = "".join(f"unknown_{i}: 1\n" for i in range(n))
    path = write(tmp_path / "m.yaml", "mission: m\n" + keys + "tree: {succeed: {}}\n")
    assert main(["check", str(path)]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == limits.MAX_REPORTED_ERRORS
    assert lines[0] == f"{path}:2:1: mission file: unknown key 'unknown_0'"


def test_a_library_reports_its_errors_together(tmp_path, capsys):
    path = write(tmp_path / "lib.yaml", "subtrees:\n  a: {tree: {wait: {duration_s: -1}}}\n"
                 "  b: {parameters: {p: {type: nope}}, tree: {succeed: {}}}\n  c: {tree: {aproach: {}}}\n"
                 "extra: 1\n")
    assert main(["check", str(path)]) == 2
    where = [line.split(": ")[0] for line in capsys.readouterr().err.splitlines()]
    assert where == [f"{path}:2:33", f"{path}:3:30", f"{path}:4:14", f"{path}:5:1"]


def test_an_unreadable_include_does_not_make_its_subtrees_unknown(tmp_path, capsys):
    path = write(tmp_path / "m.yaml", "mission: m\ninclude: [missing.yaml]\n"
                 "tree:\n  sequence:\n    - call: {subtree: from_missing}\n    - wait: {duration_s: -1}\n")
    assert main(["check", str(path)]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert [line.split(": ")[0] for line in lines] == [f"{path}:2:11", f"{path}:6:26"]
    assert "no such file" in lines[0]


@pytest.mark.parametrize("command", [["check"], ["run", "--quiet"], ["show"]])
def test_a_directory_given_as_a_file_is_one_line(command, tmp_path, capsys):
    assert main([*command, str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"{tmp_path}: is a directory, not a file"


def test_a_mission_and_a_scenario_are_checked_together_as_a_run_assembles_them(tmp_path, capsys):
    # A fault's when.node_started must name a node or phase of the mission: iauv run refuses it, so
    # iauv check given both refuses it too (each file alone is fine).
    dock = str(Path(__file__).resolve().parents[1] / "missions" / "dock.yaml")
    scenario = write(tmp_path / "s.yaml", "name: s\nfaults:\n  - {kind: sensor_dropout, when: {node_started: "
                                          "NoSuchNode}, params: {sensor: dvl}}\n")
    assert main(["check", str(scenario)]) == 0
    capsys.readouterr()
    assert main(["check", dock, "--scenario", str(scenario)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{scenario}:3:5:" in err and "'NoSuchNode' names no node" in err


def test_a_mission_files_own_subtrees_are_checked_even_when_the_tree_does_not_call_them(tmp_path, capsys):
    # As a library's are: a broken subtree is found before a mission calls it (iauv run, which expands
    # only what is called, still runs the file).
    path = write(tmp_path / "m.yaml", "mission: m\nsubtrees:\n  unused:\n"
                                      "    tree: {wait: {duration_s: -1.0}}\n"
                                      "  odd:\n    tree: {nosuch: {}}\n  used:\n    tree: {succeed: {}}\n"
                                      "tree: {call: {subtree: used}}\n")
    assert main(["check", str(path)]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert [line.split(": ")[0] for line in lines] == [f"{path}:4:31", f"{path}:6:12"]
    assert "'duration_s' must be >= 0" in lines[0] and "unknown behaviour or construct 'nosuch'" in lines[1]
    assert main(["run", str(path), "--perception", "model", "--quiet"]) == 0
