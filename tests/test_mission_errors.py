"""Invalid missions: every problem is one MissionError line ``file:line:col: message``, never a traceback,
and ``iauv check`` exits 2 with it."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from iauv.errors import MissionError
from iauv.executive.loader import load_mission, parse_mission
from iauv.tools.cli import main

SUB = "subtrees:\n  s:\n    parameters: {a: {type: int}}\n    tree: {succeed: }\n"

CASES = [
    ("bad YAML", "mission: m\ntree: {sequence: [\n", "m.yaml:3:1: invalid YAML"),
    ("empty file", "", "m.yaml:1:1: the file is empty"),
    ("non-mapping document", "- 1\n", "m.yaml:1:1: expected a mapping at the top of the file, got list"),
    (
        "unknown behaviour",
        "mission: m\ntree:\n  sequence:\n    - aproach: {}\n",
        "m.yaml:4:7: unknown behaviour or construct 'aproach'",
    ),
    (
        "misspelt construct",
        "mission: m\ntree:\n  sequense: [{succeed: }]\n",
        "m.yaml:3:3: unknown behaviour or construct 'sequense'; did you mean 'sequence'?",
    ),
    (
        "unknown parameter",
        "mission: m\ntree:\n  wait: {duration_s: 1, speed: 2}\n",
        "m.yaml:3:25: wait: unknown parameter 'speed' (parameters: duration_s)",
    ),
    (
        "missing parameter",
        "mission: m\ntree:\n  wait: {}\n",
        "m.yaml:3:9: wait: missing parameter 'duration_s'",
    ),
    (
        "wrong type",
        "mission: m\ntree:\n  wait: {duration_s: soon}\n",
        "m.yaml:3:22: wait: 'duration_s': Input should be a valid number",
    ),
    (
        "a number YAML reads as text",
        "mission: m\ntree:\n  wait: {duration_s: 5e1}\n",
        "m.yaml:3:22: wait: 'duration_s': Input should be a valid number (YAML reads 5e1 as text: write "
        "a '.' in the number and a sign after the 'e', as in 1.0e-3 or 1.0e+8)",
    ),
    (
        "a number YAML reads as text although it has a '.'",
        "mission: m\ntree:\n  wait: {duration_s: 5.0e1}\n",
        "m.yaml:3:22: wait: 'duration_s': Input should be a valid number (YAML reads 5.0e1 as text: write "
        "a '.' in the number and a sign after the 'e', as in 1.0e-3 or 1.0e+8)",
    ),
    (
        "undeclared $param",
        "mission: m\ntree:\n  wait: {duration_s: $later}\n",
        "m.yaml:3:22: undeclared parameter '$later' in mission 'm'",
    ),
    (
        "$param of the wrong type for the behaviour",
        "mission: m\nparameters:\n  t: {type: str, default: abc}\ntree:\n  wait:\n    duration_s: $t\n",
        "m.yaml:6:17: wait: 'duration_s' (from $t): Input should be a valid number",
    ),
    (
        "retry attempts below one",
        "mission: m\ntree:\n  sequence:\n    - retry:\n        attempts: 0\n        child: {succeed: }\n",
        "m.yaml:5:19: retry: 'attempts' must be >= 1",
    ),
    (
        "two kinds in one node",
        "mission: m\ntree:\n  wait: {duration_s: 1}\n  succeed:\n",
        "m.yaml:4:3: node has more than one kind: 'wait' and 'succeed'",
    ),
    ("node without kind", "mission: m\ntree:\n  name: x\n", "m.yaml:3:3: node has no kind"),
    ("missing tree", "mission: m\n", "m.yaml:1:1: mission file: missing required key 'tree'"),
    (
        "unknown top-level key",
        "mission: m\ntree: {succeed: }\nextra: 1\n",
        "m.yaml:3:1: mission file: unknown key",
    ),
    (
        "unknown condition key",
        "mission: m\ntree:\n  condition: {key: nav.deep, op: '<', value: 3}\n",
        "m.yaml:3:20: condition: unknown key 'nav.deep'",
    ),
    (
        "unknown condition op",
        "mission: m\ntree:\n  condition: {key: nav.z_m, op: '=~', value: 3}\n",
        "m.yaml:3:33: condition: unknown op '=~'",
    ),
    (
        "condition value of the wrong type",
        "mission: m\ntree:\n  condition: {key: nav.z_m, op: '<', value: deep}\n",
        "m.yaml:3:45: condition: op '<' needs a number 'value'",
    ),
    (
        "on_failure outside a selector",
        "mission: m\ntree:\n  sequence:\n    - on_failure: X\n      succeed:\n",
        "m.yaml:4:7: 'on_failure' is only allowed on a child of a selector",
    ),
    (
        "call of an unknown subtree",
        "mission: m\ntree:\n  call: {subtree: nope}\n",
        "m.yaml:3:19: call: unknown subtree 'nope'",
    ),
    (
        "subtree argument of the wrong type",
        f"mission: m\n{SUB}tree:\n  call: {{subtree: s, args: {{a: 1.5}}}}\n",
        "m.yaml:7:32: call s: argument 'a' must be of type int",
    ),
    (
        "missing subtree argument",
        f"mission: m\n{SUB}tree:\n  call: {{subtree: s}}\n",
        "m.yaml:7:9: call s: missing argument 'a'",
    ),
    (
        "unknown subtree argument",
        f"mission: m\n{SUB}tree:\n  call: {{subtree: s, args: {{a: 1, b: 2}}}}\n",
        "m.yaml:7:35: call s: unknown argument 'b'",
    ),
    (
        "recursive subtree",
        "mission: m\nsubtrees:\n  s:\n    tree: {call: {subtree: s}}\ntree:\n  call: {subtree: s}\n",
        "m.yaml:4:28: call: subtree 's' calls itself (s -> s)",
    ),
    (
        "parallel policy",
        "mission: m\ntree:\n  parallel: {success: most, children: [{succeed: }]}\n",
        "m.yaml:3:23: parallel: 'success': Input should be 'all' or 'one'",
    ),
    (
        "negative timeout",
        "mission: m\ntree:\n  timeout: {timeout_s: -1, child: {succeed: }}\n",
        "m.yaml:3:24: timeout: 'timeout_s' must be > 0",
    ),
    (
        "empty sequence",
        "mission: m\ntree:\n  sequence: []\n",
        "m.yaml:3:13: sequence: expected a non-empty list",
    ),
    (
        "child that is not a mapping",
        "mission: m\ntree:\n  sequence: [succeed]\n",
        "m.yaml:3:14: a node must be a mapping",
    ),
    ("duplicate key", "mission: m\nmission: n\ntree: {succeed: }\n", "m.yaml:2:1: duplicate key 'mission'"),
    (
        "parameter default of the wrong type",
        "mission: m\nparameters:\n  n: {type: int, default: 1.5}\ntree: {succeed: }\n",
        "m.yaml:3:27: parameter 'n' default must be of type int",
    ),
    (
        "subtree used as a behaviour",
        "mission: m\nsubtrees:\n  go:\n    tree: {succeed: }\ntree:\n  go: {}\n",
        "m.yaml:6:3: 'go' is a subtree; call it with 'call: {subtree: go}'",
    ),
    (
        "reason code not upper case",
        "mission: m\ntree:\n  fail: {reason: lowercase}\n",
        "m.yaml:3:18: fail: 'reason'",
    ),
    ("python object tag", "mission: m\ntree: !!python/object:os.system ls\n", "m.yaml:2:7: invalid YAML"),
]


@pytest.mark.parametrize(("what", "text", "expected"), CASES, ids=[c[0] for c in CASES])
def test_invalid_mission_gives_one_located_line(what, text, expected):
    with pytest.raises(MissionError) as info:
        parse_mission(text, "m.yaml")
    message = str(info.value)
    assert message.startswith(expected), message
    assert "\n" not in message


@pytest.mark.parametrize(("what", "text", "expected"), CASES[:12], ids=[c[0] for c in CASES[:12]])
def test_iauv_check_exits_2_with_one_error_line(what, text, expected, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("m.yaml").write_text(text, encoding="utf-8")
    assert main(["check", "m.yaml"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(expected)
    assert err.count("\n") == 1 and "Traceback" not in err


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def test_include_outside_the_mission_folder_is_an_error(tmp_path):
    write(tmp_path / "lib.yaml", "subtrees:\n  s:\n    tree: {succeed: }\n")
    mission = write(
        tmp_path / "m" / "mission.yaml", "mission: m\ninclude:\n  - ../lib.yaml\ntree: {call: {subtree: s}}\n"
    )
    with pytest.raises(MissionError) as info:
        load_mission(mission)
    assert re.match(
        r".*mission\.yaml:3:5: include '\.\./lib\.yaml' leaves the mission's folder", str(info.value)
    )


def test_include_cycle_is_an_error_naming_the_chain(tmp_path):
    write(tmp_path / "a.yaml", "include: [b.yaml]\nsubtrees:\n  sa:\n    tree: {succeed: }\n")
    write(tmp_path / "b.yaml", "include: [a.yaml]\nsubtrees:\n  sb:\n    tree: {succeed: }\n")
    mission = write(tmp_path / "m.yaml", "mission: m\ninclude: [a.yaml]\ntree: {call: {subtree: sa}}\n")
    with pytest.raises(MissionError) as info:
        load_mission(mission)
    assert str(info.value).endswith("b.yaml:1:11: include cycle: a.yaml -> b.yaml -> a.yaml")


def test_missing_include_file_is_an_error(tmp_path):
    mission = write(tmp_path / "m.yaml", "mission: m\ninclude: [nope.yaml]\ntree: {succeed: }\n")
    with pytest.raises(MissionError, match=r"m\.yaml:2:11: include 'nope\.yaml': no such file"):
        load_mission(mission)


def test_error_in_an_included_file_names_that_file(tmp_path):
    write(tmp_path / "lib" / "dock.yaml", "subtrees:\n  s:\n    tree:\n      wait: {duration_s: x}\n")
    mission = write(tmp_path / "m.yaml", "mission: m\ninclude: [lib/dock.yaml]\ntree: {call: {subtree: s}}\n")
    with pytest.raises(MissionError) as info:
        load_mission(mission)
    assert re.search(r"lib/dock\.yaml:4:26: wait: 'duration_s'", str(info.value))


def test_subtree_defined_twice_is_an_error(tmp_path):
    write(tmp_path / "lib.yaml", "subtrees:\n  s:\n    tree: {succeed: }\n")
    mission = write(
        tmp_path / "m.yaml",
        "mission: m\ninclude: [lib.yaml]\nsubtrees:\n  s:\n"
        "    tree: {succeed: }\ntree: {call: {subtree: s}}\n",
    )
    with pytest.raises(MissionError, match=r"subtree 's' is already defined at"):
        load_mission(mission)


def test_unknown_file_is_an_error_with_its_name():
    with pytest.raises(MissionError, match=r"^nowhere/m\.yaml: no such file"):
        load_mission("nowhere/m.yaml")


# --- property test: malformed documents raise only MissionError, always located -------------------

WORDS = [
    "sequence",
    "reactive_selector",
    "selector",
    "parallel",
    "retry",
    "timeout",
    "guard",
    "try",
    "inverter",
    "repeat",
    "once",
    "condition",
    "call",
    "wait",
    "fail",
    "succeed",
    "idle",
    "log",
    "set_blackboard",
    "stop_vehicle",
    "children",
    "child",
    "body",
    "cleanup",
    "attempts",
    "timeout_s",
    "times",
    "success",
    "key",
    "op",
    "value",
    "all",
    "not",
    "subtree",
    "args",
    "name",
    "phase",
    "on_failure",
    "reason",
    "duration_s",
    "message",
    "mission",
    "tree",
    "parameters",
    "subtrees",
    "include",
    "type",
    "default",
    "$p",
    "$q",
]
scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-3, 5),
    st.floats(allow_nan=True),
    st.sampled_from(WORDS),
    st.sampled_from(["<", "==", "forever", "all", "one", "PANEL_LOST"]),
)
keys = st.one_of(st.sampled_from(WORDS), st.integers(0, 3))
documents = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(keys, inner, max_size=4)),
    max_leaves=25,
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tree=documents, params=st.booleans())
def test_generated_malformed_documents_raise_only_located_mission_errors(tree, params):
    doc = {"mission": "m", "tree": tree}
    if params:
        doc["parameters"] = {"p": {"type": "float", "default": 1.0}}
    text = yaml.safe_dump(doc, sort_keys=False)
    try:
        parse_mission(text, "m.yaml")
    except MissionError as exc:
        assert exc.file == "m.yaml" and exc.line is not None and exc.column is not None
        assert "\n" not in str(exc)


@settings(max_examples=200, deadline=None)
@given(text=st.text(alphabet=st.sampled_from(list("{}[]:-,'\"\t\n #&*!|>%@`abc$0.1")), max_size=60))
def test_generated_broken_yaml_text_raises_only_located_mission_errors(text):
    try:
        parse_mission("mission: m\ntree: " + text, "m.yaml")
    except MissionError as exc:
        assert exc.file == "m.yaml" and exc.line is not None
        assert "\n" not in str(exc)


def _node_strategy():
    kinds = st.sampled_from(WORDS[:20])
    fields = st.sampled_from(
        [
            "child",
            "children",
            "body",
            "cleanup",
            "attempts",
            "timeout_s",
            "times",
            "success",
            "condition",
            "reason",
            "subtree",
            "args",
            "attempt_key",
            "duration_s",
            "key",
            "op",
            "value",
            "message",
        ]
    )
    leaf = st.builds(lambda k: {k: None}, st.sampled_from(["succeed", "idle", "fail", "wait"]))

    def extend(inner):
        kids = st.lists(inner, max_size=3)
        cond = st.dictionaries(
            st.sampled_from(["key", "op", "value", "all", "any", "not"]), st.one_of(scalars, kids), max_size=3
        )
        body = st.dictionaries(fields, st.one_of(inner, kids, scalars, cond), max_size=4)
        return st.one_of(
            st.builds(lambda k, b: {k: b}, kinds, st.one_of(body, kids, scalars)),
            st.builds(lambda k, b, n: {k: b, "name": n}, kinds, body, scalars),
            st.builds(
                lambda k, b, r: {k: b, "on_failure": r}, kinds, body, st.one_of(scalars, st.lists(scalars))
            ),
        )

    return st.recursive(leaf, extend, max_leaves=12)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tree=_node_strategy(), subtree=_node_strategy())
def test_generated_near_valid_trees_raise_only_located_mission_errors(tree, subtree):
    doc = {
        "mission": "m",
        "parameters": {"p": {"type": "float", "default": 1.0}},
        "subtrees": {"s": {"parameters": {"a": {"type": "int", "default": 1}}, "tree": subtree}},
        "tree": tree,
    }
    try:
        parse_mission(yaml.safe_dump(doc, sort_keys=False), "m.yaml")
    except MissionError as exc:
        assert exc.file == "m.yaml" and exc.line is not None and exc.column is not None
        assert "\n" not in str(exc)


@pytest.mark.parametrize("case", ["outside", "cycle"])
def test_iauv_check_exits_2_on_bad_includes(case, tmp_path, capsys):
    if case == "outside":
        write(tmp_path / "lib.yaml", "subtrees:\n  s:\n    tree: {succeed: }\n")
        mission = write(
            tmp_path / "m" / "mission.yaml", "mission: m\ninclude: [../lib.yaml]\ntree: {succeed: }\n"
        )
        expected = ("mission.yaml:2:11: include '../lib.yaml' leaves the mission's folder "
                    "(includes must stay under the top mission file's directory)")
    else:
        write(tmp_path / "a.yaml", "include: [m.yaml]\n")
        mission = write(tmp_path / "m.yaml", "mission: m\ninclude: [a.yaml]\ntree: {succeed: }\n")
        expected = "a.yaml:1:11: include cycle: m.yaml -> a.yaml -> m.yaml"
    assert main(["check", str(mission)]) == 2
    err = capsys.readouterr().err
    assert err.rstrip("\n").endswith(expected) and err.count("\n") == 1
