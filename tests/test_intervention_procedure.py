"""The manipulation procedure as YAML subtrees (missions/lib/intervention.yaml): every step is a node that
`iauv show` draws and coverage marks, every failure branch is reached by a scenario fault through the
public run paths (`iauv run`, the pytest plugin), and a user can write another valve procedure in YAML
alone."""

from __future__ import annotations

import importlib.metadata
import io
import json
import math
import re
import textwrap
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np

from iauv.tools import cli

_ENTRY_POINT = any(ep.value == "iauv.tools.pytest_plugin"
                   for ep in importlib.metadata.entry_points(group="pytest11"))
pytest_plugins = [] if _ENTRY_POINT else ["iauv.tools.pytest_plugin"]

ROOT = Path(__file__).resolve().parent.parent
TRITON = ROOT / "missions" / "triton.yaml"
SCENARIOS = Path(__file__).parent / "data" / "scenarios"
DOCKED = SCENARIOS / "docked.yaml"

#: The manipulation steps of the bundled mission, per subtree (the nodes of missions/lib/intervention.yaml).
STEPS = {
    "Turn valve": ["Valve pre-manipulation", "Servo check before the valve", "Valve manipulation",
                   "Servo check on the valve", "Turn", "Valve retreat", "Valve check"],
    "Unplug connector": ["Open jaw", "Connector pre-grasp", "Servo check before the handle",
                         "Connector grasp", "Servo check on the handle", "Grasp", "Pull out"],
    "Plug connector": ["Pre-plug", "Servo check before plugging", "Insert", "Release", "Plug retreat"],
}
CLEANUPS = {"Turn valve": "Valve retreat after failure",
            "Unplug connector": "Connector retreat after failure",
            "Plug connector": "Back out holding the stab"}


def _paths_under(trace, subtree: str) -> dict[str, str]:
    """Step name -> node path, for the steps of one subtree (its root's name in the path)."""
    out = {}
    for path in trace.paths:
        parts = path.split("/")
        if subtree in parts[:-1]:
            out[parts[-1]] = path
    return out


def test_iauv_show_lists_every_manipulation_step():
    out = io.StringIO()
    with redirect_stdout(out):
        assert cli.main(["show", str(TRITON)]) == 0
    drawing = out.getvalue()
    # Each node is one line: the branch drawing, a try's body:/cleanup: label, the name, kind, parameters.
    label = re.compile(r"^[\s│├└─]*(body: |cleanup: )?")
    names = {label.sub("", line).split("  ")[0] for line in drawing.splitlines()}
    for subtree, steps in STEPS.items():
        for step in [subtree, *steps, CLEANUPS[subtree]]:
            assert step in names, step
    for step in ("initialise_arm", "Ready pose", "detect_objects", "Stow with connector"):
        assert step in drawing


def test_a_successful_triton_run_covers_every_manipulation_step(iauv_trial):
    trial = iauv_trial(str(TRITON), seed=3)
    trace = trial.run()
    assert trace.status == "SUCCESS", trace.failures
    coverage = trace.coverage()
    for subtree, steps in STEPS.items():
        paths = _paths_under(trace, subtree)
        for step in steps:
            assert coverage.get(paths[step]) == {"SUCCESS"}, (step, coverage.get(paths[step]))
        # The retreat after a failure never ran.
        assert paths[CLEANUPS[subtree]] not in coverage
    assert trial.world["valve"]["turned"] and trial.world["connector"]["plugged"]
    # Every reached waypoint is in the summary: the estimate within a few mm of it, the truth within 1 cm
    # (the observer of the tooling measures it).
    waypoints = [w for w in trial.summary["arm_waypoints"] if not w["contact"]]
    assert len(waypoints) >= 8
    for w in waypoints:
        assert np.linalg.norm(np.subtract(w["estimated_base_m"], w["target_base_m"])) <= 0.004, w
        assert w["true_error_m"] <= 0.010, w


def _run_cli(tmp_path: Path, scenario: str, seed: int = 1) -> tuple[int, dict]:
    out = tmp_path / f"{scenario}.json"
    code = cli.main(["run", str(TRITON), "--seed", str(seed), "--perception", "model", "--scenario",
                     str(SCENARIOS / f"{scenario}.yaml"), "--json", str(out), "--quiet"])
    return code, json.loads(out.read_text())


def test_iauv_run_with_a_stuck_valve_fails_valve_stuck_after_the_valve_retreat(tmp_path):
    code, summary = _run_cli(tmp_path, "valve_stuck")
    assert code == 1
    first = summary["failures"][0]
    assert (first["node"], first["reason"]) == ("Turn", "VALVE_STUCK")
    assert summary["world"]["valve"]["angle_rad"] == 0.0
    assert summary["world"]["connector"]["plugged"]          # the unplugging never started
    assert not summary["world"]["docked"]
    phases = {p["name"]: p["status"] for p in summary["phases"]}
    assert phases["Valve turn"] == "FAILURE" and "Unplug" not in phases


def test_iauv_run_with_a_misplaced_receptacle_fails_not_plugged_twice_and_backs_out_holding_the_stab(
        tmp_path):
    code, summary = _run_cli(tmp_path, "receptacle_offset")
    assert code == 1
    assert [(f["node"], f["reason"]) for f in summary["failures"]] == [("Insert", "NOT_PLUGGED")] * 2
    conn = summary["world"]["connector"]
    assert conn["held"] and not conn["plugged"]
    assert not summary["world"]["docked"]


def test_the_plugin_reaches_each_failure_branch_through_scenario_faults(iauv_mission, iauv_trial):
    cases = [
        # scenario, mission overrides, failure reasons, the node that failed last, the retreat that ran
        ("valve_stuck", {}, ["VALVE_STUCK"], "Turn", "Valve retreat after failure"),
        ("receptacle_offset", {}, ["NOT_PLUGGED", "NOT_PLUGGED"], "Insert", "Back out holding the stab"),
        ("pushed_out_while_unplugging", {}, ["PUSHED_OUT"], "hold_docked", "Connector retreat after failure"),
        # (the camera calibration could not see the marker either: recorded, and the mission went on)
        ("jaw_marker_unseen", {"require_servoing": True}, ["NOT_DETECTED", "NO_SERVOING"],
         "Servo check before the valve", "Valve retreat after failure"),
    ]
    for scenario, overrides, reasons, node, retreat in cases:
        trial = iauv_trial(iauv_mission(str(TRITON), **overrides),
                           scenario=str(SCENARIOS / f"{scenario}.yaml"), seed=1)
        trace = trial.run()
        assert trace.status == "FAILURE", scenario
        assert trace.failure_reasons == reasons, scenario
        assert trace.failures[-1]["node"] == node, scenario
        assert "SUCCESS" in trace.outcomes(retreat), scenario
        # Then the intervention's own cleanup stowed the arm and backed the vehicle out.
        assert not trial.world["docked"], scenario
        assert trace.safe_at_end, scenario


def test_a_user_written_valve_procedure_turns_in_two_eighths_with_servo_checks_before_the_grasp(
        iauv_trial, tmp_path):
    """Another valve procedure in YAML alone: a nearer pre-manipulation waypoint, a wait for the jaw marker
    and a required servo check before the grasp, the quarter turn in two eighth turns with a servo check
    between, and the retreat as a try cleanup."""
    mission = tmp_path / "eighths.yaml"
    mission.write_text(textwrap.dedent("""\
        mission: valve_in_eighths
        subtrees:
          eighth_turns:
            parameters:
              step_rad: {type: float, default: 0.7853981633974483, description: one eighth turn (rad)}
            tree:
              name: Valve in eighths
              try:
                body:
                  sequence:
                    - name: Near the valve
                      move_arm_to: {object: valve, offset_m: -0.06, approach: true, jaw_angle_rad: 0.0}
                    - name: Wait for the jaw marker
                      wait_for_detection: {kind: jaw_marker, timeout_s: 5}
                    - name: Servo before grasp
                      check_servoing: {require: true, max_age_s: 1.0}
                    - name: On the handle
                      move_arm_to: {object: valve, offset_m: 0.0, approach: false, jaw_angle_rad: null}
                    - name: First eighth
                      rotate_jaw: {angle_rad: $step_rad, stall_reason: VALVE_STUCK}
                    - name: Servo between turns
                      check_servoing: {require: true}
                    - name: Second eighth
                      rotate_jaw: {angle_rad: $step_rad, overturn_rad: 0.1, stall_reason: VALVE_STUCK}
                    - name: Back off
                      move_along_tool: {object: valve, distance_m: -0.10}
                    - name: Seen turned
                      check_valve_angle: {turned_by_rad: 1.5707963267948966}
                cleanup:
                  name: Back off after failure
                  move_along_tool: {object: valve, distance_m: -0.06}
        tree:
          name: Docked valve work
          parallel:
            success: one
            children:
              - hold_docked: {}
              - sequence:
                  - initialise_arm: {}
                  - move_joints: {pose: ready}
                  - detect_objects: {objects: [valve]}
                  - call: {subtree: eighth_turns}
                  - stow_arm: {}
        """), encoding="utf-8")
    trial = iauv_trial(str(mission), scenario=str(DOCKED), seed=2)
    trace = trial.run()
    assert trace.status == "SUCCESS", trace.failures
    for step in ("Wait for the jaw marker", "Servo before grasp", "First eighth", "Servo between turns",
                 "Second eighth", "Seen turned"):
        assert trace.outcomes(step) == ["SUCCESS"], step
    assert trace.outcomes("Back off after failure") == []
    valve = trial.world["valve"]
    assert valve["turned"] and abs(valve["angle_rad"] - math.pi / 2) < math.radians(3)
