"""Fuzzing the mission loader and the scenario loader (hypothesis, a bounded example count): whatever the
text, loading either succeeds or raises the project's located error (MissionError, ScenarioError with a
file; with every error collected, as ``iauv check`` does, each of them located); any other exception, a
RecursionError included, fails the test."""

from __future__ import annotations

from pathlib import Path

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from iauv import limits
from iauv.errors import MissionError, ScenarioError
from iauv.executive import registry
from iauv.executive.loader import MissionErrors, parse_mission
from iauv.executive.model import CONSTRUCTS
from iauv.vehicles.stub.scenario import parse_scenario

ROOT = Path(__file__).resolve().parents[1]
MISSION_TEXTS = [(ROOT / "missions" / name).read_text(encoding="utf-8")
                 for name in ("dock.yaml", "triton.yaml")]
SCENARIO_TEXTS = [p.read_text(encoding="utf-8")
                  for p in sorted((ROOT / "vehicles/stub/scenarios").glob("*.yaml"))]
FUZZ = settings(max_examples=250, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

# Scalars of every awkward kind: bools for numbers, strings for numbers, huge and non-finite numbers,
# control characters, parameter references, YAML-special words.
scalars = st.one_of(
    st.none(), st.booleans(), st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(["5", "true", "$x", "$$", "$", "nan"]),
    st.text(max_size=12),
)
keys = st.one_of(
    st.sampled_from([*CONSTRUCTS, *registry.behaviours(), "name", "phase", "on_failure", "child", "children",
                     "subtree", "args", "timeout_s", "attempts", "duration_s", "force_n", "x_range_m",
                     "condition", "key", "op", "value", "body", "cleanup", "times", "success"]),
    st.text(max_size=8),
)
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(keys, inner, max_size=4)),
                      max_leaves=30)


def mutate(text: str, data: st.DataObject) -> str:
    """A few random edits of a valid file: characters deleted, inserted or replaced."""
    for _ in range(data.draw(st.integers(1, 4))):
        if not text:
            break
        at = data.draw(st.integers(0, len(text) - 1))
        edit = data.draw(st.sampled_from(["delete", "insert", "replace"]))
        char = data.draw(st.sampled_from(list(":-[]{}&*!|>'\"#$\n\t 0.9e\x00\x07") + ["\ud800", "<<: *a"]))
        if edit == "delete":
            text = text[:at] + text[at + 1:]
        elif edit == "insert":
            text = text[:at] + char + text[at:]
        else:
            text = text[:at] + char + text[at + 1:]
    return text


def dump(document) -> str | None:
    try:
        return yaml.safe_dump(document, allow_unicode=True)
    except (yaml.YAMLError, ValueError, TypeError, RecursionError):
        return None


def load_mission_or_located_error(text: str) -> None:
    """As a run loads it (the first error), and as ``iauv check`` does (every error, up to the limit)."""
    for all_errors in (False, True):
        try:
            parse_mission(text, "fuzz.yaml", all_errors=all_errors)
        except MissionErrors as exc:
            assert all_errors and 1 <= len(exc.errors) <= limits.MAX_REPORTED_ERRORS
            for error in exc.errors:
                assert error.file == "fuzz.yaml" and error.line is not None and "\n" not in str(error)
        except MissionError as exc:
            assert exc.file == "fuzz.yaml" and "\n" not in str(exc)


def load_scenario_or_located_error(text: str) -> None:
    try:
        parse_scenario(text, "fuzz.yaml")
    except ScenarioError as exc:
        assert exc.file == "fuzz.yaml" and "\n" not in str(exc)


@FUZZ
@given(st.data())
def test_mutated_bundled_missions_load_or_give_a_located_error(data):
    load_mission_or_located_error(mutate(data.draw(st.sampled_from(MISSION_TEXTS)), data))


@FUZZ
@given(tree=values, parameters=st.dictionaries(st.text(max_size=6), values, max_size=3),
       subtrees=st.dictionaries(st.text(max_size=6), values, max_size=3))
def test_generated_mission_documents_load_or_give_a_located_error(tree, parameters, subtrees):
    text = dump({"mission": "fuzz", "parameters": parameters, "subtrees": subtrees, "tree": tree})
    if text is not None:
        load_mission_or_located_error(text)


@FUZZ
@given(top=st.dictionaries(st.sampled_from(["mission", "description", "parameters", "subtrees", "tree",
                                            "include", "extra"]), values, max_size=6))
def test_generated_top_levels_load_or_give_located_errors(top):
    """Every top-level section of any shape (``include`` only as a list of non-strings, which is refused
    before any path is looked at)."""
    if isinstance(top.get("include"), list):
        top["include"] = [v for v in top["include"] if not isinstance(v, str)]
    else:
        top.pop("include", None)
    text = dump(top)
    if text is not None:
        load_mission_or_located_error(text)


@FUZZ
@given(st.data())
def test_mutated_bundled_scenarios_load_or_give_a_located_error(data):
    load_scenario_or_located_error(mutate(data.draw(st.sampled_from(SCENARIO_TEXTS)), data))


scenario_keys = st.sampled_from([
    "name", "seed", "start", "currents", "sensors", "panel", "faults", "x_m", "uniform", "mean", "std",
    "frame", "yaw_rad", "kind", "at_s", "when", "duration_s", "params", "constant_ned_mps", "tank_thruster",
    "dvl", "rate_hz", "position_m", "thruster", "sensor", "node_started", "setpoint_range"])
scenario_values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(scenario_keys, inner, max_size=4)), max_leaves=25)


@FUZZ
@given(st.dictionaries(scenario_keys, scenario_values, max_size=6))
def test_generated_scenario_documents_load_or_give_a_located_error(document):
    text = dump({"name": "fuzz", **document})
    if text is not None:
        load_scenario_or_located_error(text)
