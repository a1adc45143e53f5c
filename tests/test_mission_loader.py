"""Loading missions: parameters and overrides, includes, subtrees called with arguments, names and phases,
and the JSON Schema of the format (validated against every bundled and test mission)."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest
import yaml
from test_runner import FakeVehicle

from iauv.errors import MissionError
from iauv.executive import registry
from iauv.executive.loader import load_mission, parse_mission
from iauv.executive.model import mission_json_schema
from iauv.executive.runner import MissionRunner
from iauv.tools.cli import bundled_missions_dir

DATA = Path(__file__).parent / "data" / "missions"


def test_parameters_take_their_defaults_and_are_substituted_with_the_behaviour_types():
    mission = load_mission(DATA / "basic.yaml")
    assert mission.parameters == {"settle_s": 2.0, "attempts": 2}
    settle = mission.tree.children[0]
    assert settle.behaviour == "wait" and settle.params.duration_s == 2.0
    assert settle.name == "settle" and settle.phase == "Settling"  # named after the subtree it came from
    assert mission.tree.children[1].children[0].options == {"attempts": 2}


def test_overrides_replace_parameter_defaults_and_are_type_checked():
    mission = load_mission(DATA / "basic.yaml", overrides={"attempts": 5, "settle_s": 3})
    assert mission.tree.children[1].children[0].options["attempts"] == 5
    assert mission.tree.children[0].params.duration_s == 3.0
    with pytest.raises(MissionError, match="parameter 'attempts' override must be of type int"):
        load_mission(DATA / "basic.yaml", overrides={"attempts": "many"})
    with pytest.raises(MissionError, match="unknown parameter 'speed'"):
        load_mission(DATA / "basic.yaml", overrides={"speed": 1})


def test_includes_resolve_relative_to_the_including_file_and_nest():
    mission = load_mission(DATA / "intervention.yaml")
    names = [Path(f).name for f in mission.files]
    assert names == ["intervention.yaml", "docking.yaml", "common.yaml"]


def test_the_same_subtree_serves_docking_and_redocking_with_different_arguments():
    mission = load_mission(DATA / "intervention.yaml")
    dock, _, redock = mission.tree.children[:3]
    assert (dock.kind, dock.name, dock.phase, dock.options["attempts"]) == ("retry", "Dock", "Docking", 2)
    assert (redock.kind, redock.name, redock.phase, redock.options["attempts"]) == (
        "retry",
        "Redock",
        "Redocking",
        1,
    )
    push = [n for n in dock.walk() if n.phase == "Push"][0]
    push_again = [n for n in redock.walk() if n.phase == "Push"][0]
    assert (push.params.duration_s, push_again.params.duration_s) == (1.0, 0.5)
    marks = [n.params.key for n in mission.tree.walk() if n.behaviour == "set_blackboard"]
    assert marks == ["docked_once", "docked_twice"]
    assert push.file.endswith("docking.yaml") and push.line == 30


def test_double_dollar_is_a_literal_dollar():
    mission = load_mission(DATA / "intervention.yaml")
    assert mission.tree.children[-1].params.message == "$0 is a literal dollar"


def test_subtree_parameters_are_not_visible_outside_and_mission_parameters_not_inside():
    text = (
        "mission: m\nparameters:\n  x: {type: float, default: 1}\nsubtrees:\n  s:\n"
        "    tree: {wait: {duration_s: $x}}\ntree: {call: {subtree: s}}\n"
    )
    with pytest.raises(MissionError, match=r"m\.yaml:6:31: undeclared parameter '\$x' in subtree 's'"):
        parse_mission(text, "m.yaml")


def test_intervention_mission_runs_docks_twice_and_records_its_phases():
    mission = load_mission(DATA / "intervention.yaml")
    vehicle = FakeVehicle()
    result = MissionRunner(mission, vehicle, np.random.default_rng(0), simulation=vehicle).run()
    assert result.status == "SUCCESS"
    names = [p["name"] for p in result.summary["phases"]]
    assert names == [
        "Docking",
        "Approach",
        "Homing",
        "Push",
        "Valve",
        "Redocking",
        "Approach",
        "Homing",
        "Push",
    ]
    assert all(p["status"] == "SUCCESS" for p in result.summary["phases"])


def test_docking_stand_in_backs_off_and_retries_when_the_guard_fails():
    vehicle = FakeVehicle(depth_m=25.0)  # the guard's condition never holds
    text = (
        "mission: m\ninclude: [lib/docking.yaml]\ntree:\n  call: {subtree: dock, args: {attempts: 2, "
        "tag: t}}\n"
    )
    mission = parse_mission(text, DATA / "m.yaml")
    config = MissionRunner(mission, vehicle, np.random.default_rng(0), simulation=vehicle).config
    unwatched = config.model_copy(
        update={"watchdogs": config.watchdogs.model_copy(update={"max_depth_m": 50})}
    )
    result = MissionRunner(mission, vehicle, np.random.default_rng(0), simulation=vehicle,
                           config=unwatched).run()
    assert result.status == "FAILURE"
    assert [f["reason"] for f in result.summary["failures"]] == ["PANEL_LOST", "PANEL_LOST"]
    assert vehicle.safe_stops == 3  # two back-offs and the final safe stop


def test_recovery_mission_takes_the_branch_for_the_recorded_reason():
    vehicle = FakeVehicle()
    result = MissionRunner(load_mission(DATA / "recovery.yaml"), vehicle, np.random.default_rng(0),
                           simulation=vehicle).run()
    assert result.status == "SUCCESS"
    assert [f["reason"] for f in result.summary["failures"]] == ["TIMEOUT"]


def mission_files() -> list[Path]:
    bundled = sorted(bundled_missions_dir().rglob("*.yaml"))
    tests = sorted(p for p in DATA.rglob("*.yaml"))
    return bundled + tests


@pytest.fixture(scope="module")
def validator():
    schema = mission_json_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


@pytest.mark.parametrize("path", mission_files(), ids=lambda p: p.name)
def test_every_bundled_and_test_mission_validates_against_the_json_schema(path, validator):
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    errors = sorted(validator.iter_errors(data), key=lambda e: e.path)
    assert not errors, errors[0].message


@pytest.mark.parametrize("path", sorted(bundled_missions_dir().glob("*.yaml")), ids=lambda p: p.name)
def test_every_bundled_mission_loads(path):
    assert load_mission(path).tree is not None


def test_json_schema_rejects_what_the_loader_rejects(validator):
    assert not validator.is_valid(
        {"mission": "m", "tree": {"retry": {"attempts": 0, "child": {"succeed": None}}}}
    )
    assert not validator.is_valid({"mission": "m", "tree": {"wait": {"duration_s": 1, "speed": 2}}})
    assert not validator.is_valid({"mission": "m", "tree": {"wait": {}, "succeed": None}})
    assert validator.is_valid({"mission": "m", "tree": {"wait": {"duration_s": "$t"}}})


def test_json_schema_lists_every_registered_behaviour_with_its_parameters():
    schema = json.loads(json.dumps(mission_json_schema()))
    kinds = {next(k for k in v["required"]) for v in schema["$defs"]["node"]["oneOf"]}
    assert set(registry.behaviours()) <= kinds
    wait = next(v for v in schema["$defs"]["node"]["oneOf"] if v["required"] == ["wait"])
    assert "duration_s" in wait["properties"]["wait"]["properties"]


@pytest.fixture
def fresh_registry(monkeypatch):
    monkeypatch.setattr(registry, "_REGISTRY", dict(registry.behaviours()))
    return registry


def test_register_behaviour_makes_a_class_usable_in_missions(fresh_registry):
    from py_trees.common import Status
    from pydantic import BaseModel, ConfigDict, Field

    from iauv.behaviours.base import IauvBehaviour

    @fresh_registry.register_behaviour("count_up")
    class CountUp(IauvBehaviour):
        """Succeed after n ticks."""

        class Params(BaseModel):
            model_config = ConfigDict(extra="forbid")
            n: int = Field(ge=1, description="ticks to count")

        def initialise(self):
            self.count = 0

        def update(self):
            self.count += 1
            return Status.SUCCESS if self.count >= self.params.n else Status.RUNNING

    mission = parse_mission("mission: m\ntree: {count_up: {n: 3}}\n", "m.yaml")
    vehicle = FakeVehicle()
    assert MissionRunner(mission, vehicle, np.random.default_rng(0),
                         simulation=vehicle).run().summary["ticks"] == 3
    assert fresh_registry.describe("count_up")["parameters"]["n"]["description"] == "ticks to count"
    with pytest.raises(MissionError, match=r"m\.yaml:2:22: count_up: 'n' must be >= 1"):
        parse_mission("mission: m\ntree: {count_up: {n: 0}}\n", "m.yaml")


@pytest.mark.parametrize(
    ("name", "make", "error"),
    [
        ("sequence", "good", "keyword of the mission language"),
        ("Bad-Name", "good", "lower_snake_case"),
        ("plain", "not_a_behaviour", "does not derive from IauvBehaviour"),
        ("no_params", "no_params", "needs a pydantic 'Params' model"),
        ("wait", "good", "already taken"),
    ],
)
def test_register_behaviour_rejects_bad_registrations(fresh_registry, name, make, error):
    from iauv.behaviours.base import IauvBehaviour

    classes = {
        "good": type("Good", (IauvBehaviour,), {}),
        "not_a_behaviour": type("Plain", (), {}),
        "no_params": type("NoParams", (IauvBehaviour,), {"Params": dict}),
    }
    with pytest.raises((TypeError, ValueError), match=error):
        fresh_registry.register_behaviour(name)(classes[make])


def test_builtin_module_not_written_yet_is_skipped_but_a_broken_one_raises(
    fresh_registry, monkeypatch, tmp_path
):
    monkeypatch.setattr(registry, "_loaded", False)
    monkeypatch.setattr(registry, "BUILTIN_MODULES",
                        ("iauv.behaviours.common", "iauv.behaviours.not_written_yet"))
    assert "wait" in registry.behaviours()
    (tmp_path / "iauv_test_broken_behaviours.py").write_text("import iauv_test_missing_dependency\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(registry, "_loaded", False)
    monkeypatch.setattr(registry, "BUILTIN_MODULES", ("iauv_test_broken_behaviours",))
    with pytest.raises(ModuleNotFoundError, match="iauv_test_missing_dependency"):
        registry.behaviours()


def test_a_behaviour_ticked_without_a_vehicle_is_a_clear_error():
    from iauv.behaviours.base import MissionContext
    from iauv.behaviours.common import StopVehicle
    from iauv.executive.report import RunReport

    node = StopVehicle(
        "stop", StopVehicle.Params(), MissionContext(None, np.random.default_rng(0), RunReport())
    )
    with pytest.raises(RuntimeError, match="without a vehicle"):
        node.tick_once()
