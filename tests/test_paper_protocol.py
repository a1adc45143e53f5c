"""The paper's protocol (missions/paper_protocol.yaml on scenarios/paper_protocol*.yaml) and the bundled
dock mission's search for a panel that is not in view (missions/lib/docking.yaml)."""

from __future__ import annotations

import json

from iauv.tools.cli import main

PAPER = "missions/paper_protocol.yaml"
DOCK = "missions/dock.yaml"
SCENARIOS = "vehicles/stub/scenarios"


def run(tmp_path, *args):
    out = tmp_path / "summary.json"
    code = main(["run", *args, "--json", str(out), "--quiet", "--perception", "model"])
    return code, json.loads(out.read_text())


def test_the_paper_protocol_maps_is_placed_at_random_and_docks_in_one_attempt(tmp_path):
    code, summary = run(tmp_path, PAPER, "--seed", "0", "--scenario",
                        f"{SCENARIOS}/paper_protocol_current.yaml")
    assert code == 0 and summary["world"]["docked"] is True
    phases = [p["name"] for p in summary["phases"]]
    assert phases == ["Mapping", "Placement", "Approach", "Homing", "Push"]
    (docking,) = summary["dockings"]
    assert docking["attempts"] == 1 and docking["homing_error"] is not None


def test_the_paper_protocol_aborts_when_the_panel_is_not_detected_during_homing(tmp_path):
    scenario = tmp_path / "blind_homing.yaml"
    scenario.write_text(
        "name: blind_homing\n"
        "start: {x_m: -3.5, y_m: 0.3, z_m: 0.0, yaw_rad: 0.0}\n"
        "faults:\n"
        "  - {kind: camera_blackout, when: {node_started: home, after_s: 0.5}, duration_s: 200.0,"
        " params: {camera: front}}\n")
    code, summary = run(tmp_path, PAPER, "--seed", "1", "--scenario", str(scenario))
    assert code == 1 and summary["status"] == "FAILURE"
    assert summary["failures"][-1]["reason"] == "PANEL_LOST"
    assert summary["world"]["docked"] is False
    assert [p["name"] for p in summary["phases"]].count("Approach") == 1     # one attempt, no retry


def test_the_dock_mission_finds_a_panel_beside_it_by_turning_in_place(tmp_path):
    # 3 m to the panel's side, heading north: the panel is 56 deg off the camera's axis (27.5 deg half view).
    scenario = tmp_path / "beside.yaml"
    scenario.write_text("name: beside\nstart: {yaw_from: frame, x_m: -2.0, y_m: 3.0, z_m: 0.0, yaw_rad: 0}\n")
    code, summary = run(tmp_path, DOCK, "--seed", "2", "--scenario", str(scenario))
    assert code == 0 and summary["world"]["docked"] is True
    failed = [(f["node"], f["reason"]) for f in summary["failures"]]
    assert failed[:2] == [("Look", "PANEL_NOT_FOUND"), ("Look again", "PANEL_NOT_FOUND")]


def test_the_dock_mission_finds_a_panel_out_of_camera_range_near_its_survey_position(tmp_path):
    scenario = tmp_path / "far_end.yaml"
    scenario.write_text("name: far_end\nstart: {x_m: -12.0, y_m: -2.0, z_m: 0.5, yaw_rad: 0.0}\n")  # 12 m
    code, summary = run(tmp_path, DOCK, "--seed", "3", "--scenario", str(scenario))
    assert code == 0 and summary["world"]["docked"] is True
