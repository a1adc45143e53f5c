"""``missions/dock.yaml`` run end to end on the stub vehicle through the command line's entry point.

The paper's docking trials (sec. VIII): 11 of 12 dockings from random starts with the panel in view, 6 of
them with the tank current; homing precision sigma 2.07 / 3.76 / 1.9 cm and 0.76 deg.
"""

from __future__ import annotations

import json
import math

import pytest

from iauv.tools.cli import main

DOCK = "missions/dock.yaml"
TANK_CURRENT = "vehicles/stub/scenarios/tank_current.yaml"
SCENARIOS = "tests/data/scenarios"
PAPER_SIGMA = {"x_m": 0.0207, "y_m": 0.0376, "z_m": 0.019, "yaw_rad": math.radians(0.76)}


def run(tmp_path, *args):
    out = tmp_path / "summary.json"
    code = main(["run", *args, "--json", str(out), "--quiet"])
    return code, json.loads(out.read_text())


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("scenario", [None, TANK_CURRENT])
def test_dock_mission_docks_from_random_starts_with_homing_errors_below_paper_sigmas(tmp_path, seed,
                                                                                     scenario):
    args = [DOCK, "--seed", str(seed), "--perception", "model"]
    args += ["--scenario", scenario] if scenario else []
    code, summary = run(tmp_path, *args)
    assert code == 0 and summary["status"] == "SUCCESS"
    assert summary["world"]["docked"] is True
    (docking,) = summary["dockings"]
    assert docking["status"] == "SUCCESS" and docking["attempts"] == 1
    for axis, sigma in PAPER_SIGMA.items():
        assert abs(docking["homing_error"][axis]) < sigma, axis


def test_front_camera_blackout_during_homing_aborts_returns_to_approach_and_docks_on_the_second_attempt(
        tmp_path):
    code, summary = run(tmp_path, DOCK, "--seed", "1", "--scenario",
                        f"{SCENARIOS}/front_blackout_during_homing.yaml")
    assert code == 0
    reasons = [f["reason"] for f in summary["failures"]]
    assert "PANEL_LOST" in reasons
    (docking,) = summary["dockings"]
    assert docking["status"] == "SUCCESS" and docking["attempts"] == 2
    approaches = [p for p in summary["phases"] if p["name"] == "Approach"]
    assert len(approaches) == 2               # back to the approach waypoint after the abort


def test_a_panel_that_never_appears_ends_in_failure_with_the_reason_and_a_safe_vehicle(tmp_path):
    code, summary = run(tmp_path, DOCK, "--seed", "2", "--perception", "model", "--scenario",
                        f"{SCENARIOS}/panel_never_seen.yaml")
    assert code == 1 and summary["status"] == "FAILURE"
    assert summary["failures"][-1]["reason"] == "PANEL_NOT_FOUND"
    assert summary["world"]["docked"] is False
    assert max(abs(t) for t in summary["world"]["thrust_n"]) < 5.0   # requests cancelled, thrust dying


def test_a_mission_timeout_stops_the_vehicle(tmp_path):
    code, summary = run(tmp_path, DOCK, "--seed", "3", "--perception", "model", "--timeout-s", "8")
    assert code == 1 and summary["status"] == "FAILURE"
    assert summary["sim_time_s"] == pytest.approx(8.0, abs=0.2)
    assert summary["failures"][-1]["reason"] == "MISSION_TIMEOUT"


def test_dock_mission_docks_with_image_perception_the_default(tmp_path):
    """The real pipeline: rendered front-camera images, ORB detection, the filter, the controllers."""
    code, summary = run(tmp_path, DOCK, "--seed", "4", "--scenario", TANK_CURRENT)
    assert code == 0 and summary["world"]["docked"] is True
    (docking,) = summary["dockings"]
    for axis, sigma in PAPER_SIGMA.items():
        assert abs(docking["homing_error"][axis]) < 3.0 * sigma, axis  # one run: the paper's 3 sigma


def test_a_panel_partly_out_of_view_is_found_after_backing_away_for_a_wider_view(tmp_path):
    code, summary = run(tmp_path, DOCK, "--seed", "1", "--perception", "model", "--scenario",
                        f"{SCENARIOS}/panel_partly_out_of_view.yaml")
    assert code == 0 and summary["world"]["docked"] is True
    assert [f["reason"] for f in summary["failures"]] == ["PANEL_NOT_FOUND"]   # the first, narrow look
