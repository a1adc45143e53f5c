"""Input limits (iauv.limits): hostile mission files are refused with one located line, exit 2, before
the work they would cause is done; valid layouts near the limits are accepted."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from iauv import limits
from iauv.behaviours.record import RunReport
from iauv.errors import MissionError
from iauv.executive.loader import load_mission, parse_mission
from iauv.tools.cli import main
from iauv.yamlsrc import parse_yaml


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def check(capsys, path) -> tuple[int, str]:
    code = main(["check", str(path)])
    err = capsys.readouterr().err.strip()
    return code, err


def doubling_subtrees(depth: int) -> str:
    subs = "".join(f"  s{i}:\n    tree: {{sequence: [{{call: {{subtree: s{i + 1}}}}}, "
                   f"{{call: {{subtree: s{i + 1}}}}}]}}\n" for i in range(depth))
    return (f"mission: m\nsubtrees:\n{subs}  s{depth}:\n    tree: {{succeed: }}\n"
            "tree: {call: {subtree: s0}}\n")


def test_subtrees_doubling_at_each_call_are_refused_before_expansion(tmp_path, capsys):
    code, err = check(capsys, write(tmp_path / "m.yaml", doubling_subtrees(25)))
    assert code == 2
    assert f"expands to more than {limits.MAX_TREE_NODES} nodes" in err
    assert err.startswith(str(tmp_path / "m.yaml") + ":")


def test_subtrees_doubling_within_the_limit_are_expanded():
    mission = parse_mission(doubling_subtrees(10))
    assert sum(1 for _ in mission.tree.walk()) == 2**11 - 1


def test_a_long_chain_of_subtree_calls_is_refused_without_recursion_error(tmp_path, capsys):
    chain = "".join(f"  s{i}:\n    tree: {{call: {{subtree: s{i + 1}}}}}\n" for i in range(3000))
    text = (f"mission: m\nsubtrees:\n{chain}  s3000:\n    tree: {{succeed: }}\n"
            "tree: {call: {subtree: s0}}\n")
    code, err = check(capsys, write(tmp_path / "m.yaml", text))
    assert code == 2 and "subtree calls nested more than" in err


@pytest.mark.parametrize("levels", [100, 5000])
def test_deeply_nested_trees_are_refused_with_a_located_error(levels, tmp_path, capsys):
    text = "mission: m\ntree: " + "{inverter: {child: " * levels + "{succeed: }" + "}}" * levels + "\n"
    code, err = check(capsys, write(tmp_path / "m.yaml", text))
    assert code == 2
    assert "nested more than" in err or "nesting deeper than" in err
    assert err.count(":") >= 3 and "\n" not in err


def test_a_tree_just_within_the_depth_limit_loads():
    levels = limits.MAX_TREE_DEPTH - 1
    text = "mission: m\ntree: " + "{inverter: {child: " * levels + "{succeed: }" + "}}" * levels + "\n"
    assert sum(1 for _ in parse_mission(text).tree.walk()) == limits.MAX_TREE_DEPTH


def test_an_alias_bomb_is_refused_at_once(tmp_path, capsys):
    lines = ['a0: &a0 ["x", "x", "x", "x", "x", "x", "x", "x", "x", "x"]']
    for i in range(1, 12):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]")
    text = "\n".join(lines) + "\nmission: m\ntree: {succeed: }\n"
    code, err = check(capsys, write(tmp_path / "m.yaml", text))
    assert code == 2 and "expands to more than" in err


def test_flow_nesting_a_megabyte_deep_is_refused_quickly(tmp_path, capsys):
    # PyYAML's scanner is quadratic in open brackets; the limit is checked by the scanner itself.
    n = limits.MAX_FILE_BYTES // 2 - 10
    code, err = check(capsys, write(tmp_path / "m.yaml", "a: " + "[" * n + "]" * n + "\n"))
    assert code == 2 and "nesting deeper than" in err


def test_an_oversized_file_is_refused_before_it_is_read(tmp_path, capsys):
    path = tmp_path / "m.yaml"
    with path.open("w") as f:
        f.write("mission: m\ntree: {succeed: }\n#")
        f.seek(50 << 20)
        f.write("x\n")
    code, err = check(capsys, path)
    assert code == 2 and f"files are limited to {limits.MAX_FILE_BYTES} bytes" in err


def test_a_fifo_is_refused_without_blocking(tmp_path, capsys):
    fifo = tmp_path / "m.yaml"
    os.mkfifo(fifo)
    code, err = check(capsys, fifo)
    assert code == 2 and "not a regular file" in err


def test_too_many_includes_are_refused(tmp_path, capsys):
    n = limits.MAX_INCLUDES + 1
    for i in range(n):
        write(tmp_path / f"l{i}.yaml", f"subtrees:\n  s{i}:\n    tree: {{succeed: }}\n")
    text = "mission: m\ninclude: [" + ", ".join(f"l{i}.yaml" for i in range(n)) + "]\ntree: {succeed: }\n"
    code, err = check(capsys, write(tmp_path / "m.yaml", text))
    assert code == 2 and f"more than {limits.MAX_INCLUDES} files included" in err


def test_one_library_through_two_spellings_is_read_once(tmp_path):
    write(tmp_path / "c.yaml", "subtrees:\n  c:\n    tree: {succeed: }\n")
    (tmp_path / "lib").mkdir()
    text = "mission: m\ninclude: [c.yaml, lib/../c.yaml]\ntree: {call: {subtree: c}}\n"
    mission = load_mission(write(tmp_path / "m.yaml", text))
    assert mission.tree.behaviour == "succeed"


def test_a_symlink_loop_among_includes_is_a_located_error(tmp_path):
    os.symlink("b.yaml", tmp_path / "a.yaml")
    os.symlink("a.yaml", tmp_path / "b.yaml")
    path = write(tmp_path / "m.yaml", "mission: m\ninclude: [a.yaml]\ntree: {succeed: }\n")
    with pytest.raises(MissionError, match=r"m\.yaml:2:11: include 'a\.yaml'"):
        load_mission(path)


# (U+009B is C1's CSI: the recorded log refuses it, so the mission must too; tools/logcheck.py)
@pytest.mark.parametrize("text", ['"\\0"', '"\\x07"', '"\\ud800"', '"a\\0b.yaml"', '"a\\x9bb"', '"\\x85"'])
def test_control_and_surrogate_characters_in_text_are_located_errors(text):
    with pytest.raises(MissionError, match=r"^<mission>:2:\d+: text with a NUL, control, surrogate"):
        parse_mission(f"mission: m\ninclude: [{text}]\ntree: {{succeed: }}\n")


@pytest.mark.parametrize("char", ["\u202e", "\u202a", "\u2066", "\u2069"])
def test_bidirectional_override_characters_in_a_name_are_located_errors(char):
    # A node name that prints in another order than it is stored ("Trojan Source", CVE-2021-42574).
    text = f"mission: m\ntree:\n  succeed: {{}}\n  name: dock{char}kcatta\n"
    with pytest.raises(MissionError, match=r"^<mission>:4:9: text with a NUL, control, surrogate or "
                                           r"bidirectional-override character"):
        parse_mission(text)


def test_right_to_left_text_without_overrides_is_still_a_valid_name():
    mission = parse_mission("mission: m\ntree:\n  succeed: {}\n  name: \u05d0\u05d1\n")
    assert mission.tree.name == "\u05d0\u05d1"


@pytest.mark.parametrize("raw", ["\x00", "\x07", "\x1b"])
def test_raw_control_characters_are_located_errors(raw):
    with pytest.raises(MissionError, match=r"^<mission>:2:\d+: invalid YAML: character #x00"):
        parse_mission(f"mission: m\ntree: {{succeed: , name: a{raw}b}}\n")


def test_a_subtree_calling_itself_is_an_error_even_if_never_called():
    text = "mission: m\nsubtrees:\n  r:\n    tree: {call: {subtree: r}}\ntree: {succeed: }\n"
    with pytest.raises(MissionError, match=r"<mission>:4:28: call: subtree 'r' calls itself \(r -> r\)"):
        parse_mission(text)


def test_merge_keys_with_explicit_overrides_are_accepted_and_override():
    doc = parse_yaml("base: &b {x: 1, y: 2}\nc:\n  <<: *b\n  x: 3\nd: {<<: [{x: 5}, *b]}\n", "f.yaml")
    assert doc.data["c"] == {"x": 3, "y": 2}
    assert doc.data["d"] == {"x": 5, "y": 2}


def test_an_explicit_duplicate_key_is_still_an_error():
    with pytest.raises(MissionError, match=r"f\.yaml:3:3: duplicate key 'x'"):
        parse_yaml("c:\n  x: 1\n  x: 2\n", "f.yaml", error=MissionError)


@pytest.mark.parametrize("value", [".inf", "-.inf", ".nan", "1" + "0" * 400, "9223372036854775808"])
def test_non_finite_and_oversized_numbers_are_refused_where_they_are_written(value):
    with pytest.raises(MissionError, match=r"^<mission>:2:\d+: (non-finite|integer)"):
        parse_mission(f"mission: m\ntree: {{wait: {{duration_s: {value}}}}}\n")


def test_the_bundled_library_can_be_included_by_package_reference(tmp_path):
    path = write(tmp_path / "own" / "m.yaml",
                 "mission: m\ninclude: ['iauv:lib/docking.yaml']\ntree: {call: {subtree: dock}}\n")
    mission = load_mission(path)
    assert any(node.behaviour == "push" for node in mission.tree.walk())
    assert any(f.endswith("docking.yaml") for f in mission.files)


def test_a_package_reference_may_not_leave_the_bundled_missions(tmp_path):
    path = write(tmp_path / "m.yaml", "mission: m\ninclude: ['iauv:../limits.py']\ntree: {succeed: }\n")
    with pytest.raises(MissionError, match="leaves the bundled missions"):
        load_mission(path)


def test_a_run_keeps_a_bounded_number_of_failures_and_counts_the_rest():
    # A parallel of retries around failing leaves fails thousands of nodes a tick: the report keeps the
    # first MAX_REPORTED_FAILURES, counts the rest, and always keeps the runner's own (which end the run).
    report = RunReport()
    for i in range(limits.MAX_REPORTED_FAILURES + 5):
        report.add_failure(node=f"n{i}", reason="X", message="m", t_s=0.1 * i)
    report.add_failure(node="runner", reason="MISSION_TIMEOUT", message="m", t_s=1e3, keep=True)
    assert len(report.failures) == limits.MAX_REPORTED_FAILURES + 1
    assert report.failures_dropped == 5 and report.last_failure.reason == "MISSION_TIMEOUT"
    assert report.as_dict()["failures_dropped"] == 5
    assert "failures_dropped" not in RunReport().as_dict()
