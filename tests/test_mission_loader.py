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

from iauv.behaviours.catalogue import BUILTIN, register_builtin
from iauv.errors import MissionError
from iauv.executive import registry
from iauv.executive.loader import load_mission, parse_mission
from iauv.executive.model import CONSTRUCTS
from iauv.executive.runner import MissionRunner
from iauv.executive.schema import mission_json_schema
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


# Find the panel (look; back away and look; turn in place and look; go near its survey position, look and
# turn), then sec. IV's steps ii-iv, with the map made again when the panel is not where the map says (forget
# it; look, back away and look, turn in place and look; approach again and face it).
DOCKING_STEPS = ["map_panel", "back_away", "map_panel", "turn_by", "map_panel", "go_near", "map_panel",
                 "turn_by", "map_panel", "go_to_approach_waypoint", "face_panel", "forget_panel", "map_panel",
                 "back_away", "map_panel", "turn_by", "map_panel", "go_to_approach_waypoint", "face_panel",
                 "home", "push"]
DOCKING_PHASES = ["Mapping", "Approach", "Approach again", "Homing", "Push"]


def _steps(mission):
    return ([n.behaviour for n in mission.tree.walk() if n.behaviour],
            [n.phase for n in mission.tree.walk() if n.phase])


def test_every_bundled_mission_is_tested_here():
    assert sorted(p.name for p in bundled_missions_dir().glob("*.yaml")) == [
        "dock.yaml", "paper_protocol.yaml", "paper_protocol_tolerance_3cm.yaml", "triton.yaml"]


@pytest.mark.parametrize("name, tolerance_m, yaw_tolerance_rad", [
    ("paper_protocol.yaml", 0.01, 0.005), ("paper_protocol_tolerance_3cm.yaml", 0.03, 0.015)])
def test_the_paper_protocol_maps_is_placed_and_runs_one_attempt_of_sec_iv(name, tolerance_m,
                                                                          yaw_tolerance_rad):
    mission = load_mission(bundled_missions_dir() / name)
    steps, phases = _steps(mission)
    assert phases == ["Mapping", "Placement", "Approach", "Homing", "Push"]
    assert steps[:4] == ["map_panel", "move_away", "go_to_approach_waypoint", "home"] and steps[-1] == "push"
    assert [n for n in mission.tree.walk() if n.kind == "retry"] == []          # one attempt
    home, = [n for n in mission.tree.walk() if n.behaviour == "home"]
    assert (home.params.tolerance_m, home.params.yaw_tolerance_rad) == (tolerance_m, yaw_tolerance_rad)
    # the abort rule: back to the approach waypoint, then the run fails
    assert steps[-3:] == ["go_to_approach_waypoint", "fail", "push"]


def test_the_bundled_dock_mission_loads_as_the_papers_docking_procedure():
    mission = load_mission(bundled_missions_dir() / "dock.yaml")
    assert mission.name == "dock"
    assert mission.parameters == {"attempts": 3, "panel_lost_s": 2.0, "push_force_n": 35.0}
    steps, phases = _steps(mission)
    assert steps == DOCKING_STEPS and phases == DOCKING_PHASES     # sec. IV, steps i-iv
    # the two turn-in-place searches (8 x 45 deg), the docking attempts, the search of the map made again
    assert [n.options["attempts"] for n in mission.tree.walk() if n.kind == "retry"] == [8, 8, 3, 8]
    push, = [n for n in mission.tree.walk() if n.behaviour == "push"]
    assert push.params.force_n == 35.0                               # the paper's push


def test_the_bundled_triton_mission_docks_works_undocks_and_redocks_in_order():
    mission = load_mission(bundled_missions_dir() / "triton.yaml")
    assert mission.name == "triton"
    steps, phases = _steps(mission)
    top = [p for p in phases if p not in DOCKING_PHASES]
    assert top == ["Docking", "Valve turning and unplugging", "Arm initialisation", "Object detection",
                   "Valve turn", "Unplug", "Undocking", "Moving away", "Redocking", "Plugging",
                   "Receptacle detection", "Plug", "Final undocking"]
    assert steps.count("push") == 2 and steps.count("rotate_jaw") == 1     # two dockings, one valve turn
    # the stab is pulled out (move_along_tool) before the vehicle moves away, pushed in after it redocks
    pull, push_in = [i for i, s in enumerate(steps) if s == "move_along_tool"]
    assert steps.index("rotate_jaw") < pull < steps.index("move_away") < push_in
    retries = [n.options["attempts"] for n in mission.tree.walk() if n.kind == "retry"]
    assert retries == [8, 8, 3, 8, 8, 8, 3, 8, 2]      # each docking's searches and attempts, the insertion
    move_away, = [n for n in mission.tree.walk() if n.behaviour == "move_away"]
    assert move_away.params.random is True


def test_json_schema_rejects_what_the_loader_rejects(validator):
    assert not validator.is_valid(
        {"mission": "m", "tree": {"retry": {"attempts": 0, "child": {"succeed": None}}}}
    )
    assert not validator.is_valid({"mission": "m", "tree": {"wait": {"duration_s": 1, "speed": 2}}})
    assert not validator.is_valid({"mission": "m", "tree": {"wait": {}, "succeed": None}})
    assert validator.is_valid({"mission": "m", "tree": {"wait": {"duration_s": "$t"}}})


def test_json_schema_lists_every_registered_behaviour_with_its_parameters():
    schema = json.loads(json.dumps(mission_json_schema()))
    kinds = schema["$defs"]["node"]["properties"]
    assert set(registry.behaviours()) | set(CONSTRUCTS) | {"name", "phase", "on_failure"} == set(kinds)
    assert "duration_s" in kinds["wait"]["properties"]
    assert all(kinds[k]["description"] for k in kinds)     # every behaviour and construct has its hover text
    assert kinds["push"]["description"].startswith("Step iv: push forward")
    assert "- force_n (float, default 35.0): Forward force (N); the paper uses 35 N." in \
        kinds["push"]["description"]


@pytest.mark.parametrize(("document", "message"), [
    ({"mission": "m", "tree": {"sequnce": [{"succeed": None}]}},
     "Additional properties are not allowed ('sequnce' was unexpected)"),
    ({"mission": "m", "tree": {"sequence": [{"wiat": {"duration_s": 1}}]}},
     "Additional properties are not allowed ('wiat' was unexpected)"),
    ({"mission": "m", "tree": {"name": "only a name"}}, "'behaviour or construct' is a required property"),
    ({"mission": "m", "tree": {"wait": {"duration_s": 1}, "succeed": None}}, "is not one of ['"),  # 2 kinds
    ({"mission": "m"}, "'tree' is a required property"),
    ({"tree": {"succeed": None}}, "'mission' is a required property"),
    ({"subtrees": {"s": {"tree": {"succeed": None}}}, "tree": {"succeed": None}},
     "'mission' is a dependency of 'tree'"),
    ({"mission": "m", "tree": {"guard": {"condition": {"key": "nav.z_m"}, "child": {"succeed": None}}}},
     "'op' is a dependency of 'key'"),
])
def test_the_schema_reports_the_mistake_itself_not_a_mismatch_with_another_alternative(validator, document,
                                                                                      message):
    errors = list(validator.iter_errors(document))
    assert message in jsonschema.exceptions.best_match(errors).message
    # Every error is about the document's own mistake: none asks for a kind it never meant, or for the other
    # file kind's keys.
    assert not any("'sequence'" in e.message or "'subtrees'" in e.message for e in errors), errors
    assert len(errors) <= 2


def test_a_library_file_is_told_from_a_mission_file_by_its_keys(validator):
    library = {"description": "lib", "subtrees": {"s": {"tree": {"succeed": None}}}}
    assert validator.is_valid(library)
    assert validator.is_valid({**library, "mission": "m", "tree": {"call": {"subtree": "s"}}})
    assert not validator.is_valid({})


@pytest.fixture
def fresh_registry(monkeypatch):
    """A default registry of the built-in behaviours that the test may add to."""
    fresh = registry.BehaviourRegistry()
    register_builtin(fresh)
    monkeypatch.setattr(registry, "default_registry", lambda: fresh)
    return fresh


def test_register_behaviour_makes_a_class_usable_in_missions(fresh_registry):
    from py_trees.common import Status
    from pydantic import BaseModel, ConfigDict, Field

    from iauv.behaviours.base import IauvBehaviour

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

    with pytest.raises(MissionError, match="unknown behaviour 'count_up'|count_up"):
        parse_mission("mission: m\ntree: {count_up: {n: 3}}\n", "m.yaml")   # not registered yet
    assert fresh_registry.register("count_up", CountUp) is CountUp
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
        fresh_registry.register(name, classes[make])


def test_importing_behaviour_modules_registers_nothing_and_the_catalogue_names_every_builtin():
    import iauv.behaviours.common
    import iauv.behaviours.docking
    import iauv.behaviours.manipulation  # noqa: F401

    empty = registry.BehaviourRegistry()
    assert empty.behaviours() == {}
    register_builtin(empty)
    assert list(empty.behaviours()) == sorted(name for name, _ in BUILTIN)
    assert empty.get("wait") is iauv.behaviours.common.Wait and empty.get("home").registered_name == "home"


def test_a_behaviour_ticked_without_a_vehicle_is_a_clear_error():
    from iauv.behaviours.base import MissionContext
    from iauv.behaviours.common import StopVehicle
    from iauv.behaviours.record import RunReport

    node = StopVehicle(
        "stop", StopVehicle.Params(), MissionContext(None, np.random.default_rng(0), RunReport())
    )
    with pytest.raises(RuntimeError, match="without a vehicle"):
        node.tick_once()
