"""The full TRITON intervention (missions/triton.yaml, Palomeras et al., IROS 2014, Fig. 8): dock, turn the
valve, unplug, undock, move away, redock, plug, undock; and its failure branches, each ending with the arm
stowed and the vehicle backed out of the dock."""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path

import numpy as np
import pytest

from iauv.executive.runner import RunResult
from iauv.tools import cli
from iauv.tools.assembly import RunSpec, assemble
from iauv.tools.simulated import SimulatedVehicle, make_stub_vehicle
from iauv.vehicles.arm_kinematics import load_arm_config
from iauv.vehicles.layout import load_layout

ROOT = Path(__file__).resolve().parent.parent
TRITON = ROOT / "missions" / "triton.yaml"
TANK_CURRENT = ROOT / "vehicles" / "stub" / "scenarios" / "tank_current.yaml"
SCENARIOS = Path(__file__).parent / "data" / "scenarios"
STOWED = np.array(load_arm_config().stowed_q_rad)
DOCKED_X_M = load_layout().docked_x_m
FIG8_PHASES = ["Docking", "Valve turning and unplugging", "Undocking", "Moving away", "Redocking", "Plugging",
               "Final undocking"]
PAPER_TOTAL_S = 481.0      # sec. VIII: the whole intervention, from the first docking to the last undocking


class Recorder:
    """Runner observer: when each named node first runs, and every arm request."""

    def __init__(self, vehicle: SimulatedVehicle) -> None:
        self.vehicle = vehicle
        self.first_running: dict[str, float] = {}
        self.arm_requests: list[tuple[float, str, float]] = []     # (stamp, requester, |qdot|)
        self.hooks: list = []

    def __call__(self, info) -> None:
        for node in info.root.iterate():
            if node.status.name == "RUNNING":
                self.first_running.setdefault(node.name, info.t_s)
        for cleanup in info.context.cleanups:
            for node in cleanup.iterate():
                if node.status.name == "RUNNING":
                    self.first_running.setdefault(node.name, info.t_s)
        req = self.vehicle.stack.arm.request
        if req is not None and (not self.arm_requests or self.arm_requests[-1][0] != req.stamp_s):
            self.arm_requests.append((req.stamp_s, req.requester, float(np.linalg.norm(req.qdot_radps))))
        for hook in self.hooks:
            hook(info, self)


def run_triton(seed: int, scenario: Path | None = None, perception: str = "model",
               overrides: dict | None = None,
               hooks: tuple = ()) -> tuple[RunResult, SimulatedVehicle, Recorder]:
    run = assemble(RunSpec(TRITON, scenario=scenario, seed=seed, perception=perception, overrides=overrides))
    vehicle, runner = run.vehicle, run.runner
    recorder = Recorder(vehicle)
    recorder.hooks.extend(hooks)
    runner.add_observer(recorder)
    return runner.run(), vehicle, recorder


def top_phases(summary: dict) -> list[str]:
    return [p["name"] for p in summary["phases"] if p["name"] in FIG8_PHASES]


def reasons(result: RunResult) -> list[str]:
    return [f["reason"] for f in result.summary["failures"]]


def assert_retreated_and_backed_out(vehicle: SimulatedVehicle, recorder: Recorder) -> None:
    """The failure's cleanup: the arm retreated and stowed before the vehicle backed out of the dock."""
    truth = vehicle.truth()
    assert np.max(np.abs(np.asarray(truth["arm"]["q_true_rad"]) - STOWED)) < 0.05
    assert not truth["docked"]
    # Backed out by about the undock's 1 m. The behaviour measures the distance on the navigation estimate,
    # and the panel detections during the back-out correct the estimate (the panel is too close to be seen
    # while docked): by 0.12 m in this run (estimate 1.02 m, truth 0.89 m), so the check leaves 0.2 m.
    assert truth["vehicle"]["in_panel"]["position_m"][0] < DOCKED_X_M - 0.8
    assert recorder.first_running["Retreat arm"] < recorder.first_running["Back out"]


# ---------------------------------------------------------------------------------------------------------


def test_iauv_run_defaults_to_triton_and_leaves_the_valve_turned_and_the_stab_plugged(tmp_path):
    vehicles: list[SimulatedVehicle] = []

    def factory(seed, scenario, perception="model"):
        vehicles.append(make_stub_vehicle(seed, scenario, perception=perception))
        return vehicles[-1]

    out = tmp_path / "summary.json"
    code = cli.main(["run", "--seed", "3", "--perception", "model", "--json", str(out), "--quiet"],
                    vehicle_factory=factory)
    summary = json.loads(out.read_text())
    assert code == 0, summary["failures"]
    assert summary["mission"] == "triton"
    assert top_phases(summary) == FIG8_PHASES
    assert all(p["status"] == "SUCCESS" for p in summary["phases"])
    truth = vehicles[0].truth()
    assert truth["valve"]["angle_rad"] == pytest.approx(math.pi / 2, abs=math.radians(3))
    assert truth["connector"]["plugged"] and not truth["connector"]["held"]
    assert summary["world"]["valve"]["turned"] and summary["world"]["connector"]["plugged"]
    assert not truth["docked"]


def test_triton_succeeds_in_the_tank_current_over_several_seeds():
    """The paper's whole intervention took 481 s (docked at 99 s, second docking 90 s); the stub's dockings
    are quicker, so the simulated total is reported for comparison, not asserted against it."""
    times = []
    for seed in (1, 2, 3):
        result, vehicle, _ = run_triton(seed, TANK_CURRENT)
        assert result.succeeded, (seed, result.summary["failures"])
        assert vehicle.truth()["valve"]["turned"] and vehicle.truth()["connector"]["plugged"]
        times.append(result.summary["sim_time_s"])
    message = (f"total simulated times {', '.join(f'{t:.0f} s' for t in times)} against the paper's "
               f"{PAPER_TOTAL_S:.0f} s (the stub docks faster than the tank trials' 99 s and 90 s)")
    print(message)
    assert all(0.0 < t < 3600.0 for t in times), message


@pytest.mark.parametrize("seed", [0, 1])
def test_triton_succeeds_with_rendered_images_and_the_image_detectors(seed):
    result, vehicle, _ = run_triton(seed, perception="images")
    assert result.succeeded, result.summary["failures"]
    assert vehicle.truth()["valve"]["turned"] and vehicle.truth()["connector"]["plugged"]
    stats = vehicle.perception_stats
    assert stats.detections.get("valve", 0) > 0 and stats.detections.get("jaw_marker", 0) > 0


def test_a_stuck_valve_fails_the_turn_then_the_arm_retreats_and_the_vehicle_undocks():
    result, vehicle, recorder = run_triton(1, SCENARIOS / "valve_stuck.yaml")
    assert not result.succeeded
    assert reasons(result)[0] == "VALVE_STUCK"
    assert result.summary["failures"][0]["node"] == "Turn"
    assert "Valve retreat after failure" in recorder.first_running
    assert vehicle.truth()["valve"]["angle_rad"] == 0.0
    assert vehicle.truth()["connector"]["plugged"]          # the unplugging never started
    assert "Unplug connector" not in recorder.first_running
    assert_retreated_and_backed_out(vehicle, recorder)


def test_a_stab_that_does_not_seat_is_retried_then_fails_not_plugged_still_held():
    # From the redocking on the receptacle is 3 cm off where its marker says (a scenario fault).
    result, vehicle, recorder = run_triton(1, SCENARIOS / "receptacle_offset.yaml")
    assert not result.succeeded
    assert reasons(result) == ["NOT_PLUGGED", "NOT_PLUGGED"]
    assert [f["node"] for f in result.summary["failures"]] == ["Insert", "Insert"]
    conn = vehicle.truth()["connector"]
    assert conn["held"] and not conn["plugged"] and conn["state"] == "free"
    assert "Back out holding the stab" in recorder.first_running
    assert_retreated_and_backed_out(vehicle, recorder)


def test_jaw_marker_never_seen_goes_on_on_the_hall_sensors_with_a_warning(caplog):
    # On the hall sensors alone the tool errs by about 6 mm (tests/test_manipulation.py), enough to miss
    # the valve's handle on some seeds (seed 1 does, with roll and pitch free: VALVE_STUCK); seed 2 gets
    # through, so the test shows the mission going on and finishing without servoing.
    with caplog.at_level(logging.WARNING, logger="iauv.mission"):
        result, vehicle, _ = run_triton(2, SCENARIOS / "jaw_marker_unseen.yaml")
    assert result.succeeded, result.summary["failures"]
    assert vehicle.stack.arm.servo_updates == 0
    assert any("jaw marker not seen" in r.getMessage() for r in caplog.records)
    assert vehicle.truth()["valve"]["turned"] and vehicle.truth()["connector"]["plugged"]


def test_jaw_marker_never_seen_with_require_servoing_fails_cleanly():
    result, vehicle, recorder = run_triton(1, SCENARIOS / "jaw_marker_unseen.yaml",
                                           overrides={"require_servoing": True})
    assert not result.succeeded
    # The camera calibration (eq. 12) could not see the marker either: recorded, skipped.
    assert reasons(result) == ["NOT_DETECTED", "NO_SERVOING"]
    assert result.summary["failures"][0]["node"] == "Calibrate with the jaw marker"
    assert vehicle.truth()["valve"]["angle_rad"] == 0.0
    assert_retreated_and_backed_out(vehicle, recorder)


def test_pushed_out_of_the_dock_mid_manipulation_the_arm_stops_and_retreats_first():
    # A gust 4 s into the unplugging (a scenario fault triggered by the node) pushes the vehicle out.
    result, vehicle, recorder = run_triton(1, SCENARIOS / "pushed_out_while_unplugging.yaml")
    assert not result.succeeded
    assert reasons(result) == ["PUSHED_OUT"]
    t_out = result.summary["failures"][0]["t_s"]
    # The manipulation stopped the arm when it was halted; every later request is a retreat's: the
    # unplugging's own (back along the stab's axis), handed over by its halted try, and the stowing.
    late = [(stamp, who, speed) for stamp, who, speed in recorder.arm_requests if stamp >= t_out]
    retreats = {"Retreat arm", "Connector retreat after failure"}
    assert late and all(who in retreats or speed == 0.0 for _, who, speed in late)
    phases = {p["name"]: p for p in result.summary["phases"]}
    assert phases["Unplug"]["status"] == "HALTED"
    assert_retreated_and_backed_out(vehicle, recorder)
