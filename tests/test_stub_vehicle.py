"""The stub vehicle driven through the hardware interface from plain Python (no behaviour tree).

Everything here goes through ``vehicle.motion``, ``vehicle.navigation`` and ``vehicle.perception`` as a
behaviour would, so the EKF-SLAM, the cascade controller, the contact model and the current all take part.
Errors are measured against the simulator's truth.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from iauv.controllers.approach import approach_command
from iauv.geometry import wrap_angle
from iauv.tools.simulated import SimulatedOptions, SimulatedVehicle, make_stub_vehicle
from iauv.vehicles.hal import DetectionKind, MotionRequest, RequestKind, axes_mask
from iauv.vehicles.layout import load_layout
from iauv.vehicles.stub.dynamics import RigidBodyState
from iauv.vehicles.stub.scenario import load_scenario

TANK_CURRENT = "vehicles/stub/scenarios/tank_current.yaml"
LAYOUT = load_layout()
# The paper's homing precision (sec. VIII): 1-sigma errors after homing.
PAPER_SIGMA = {"x_m": 0.0207, "y_m": 0.0376, "z_m": 0.019, "yaw_rad": math.radians(0.76)}
TICK_S = 0.1


def request(vehicle, kind, requester="test", **values):
    full = [0.0] * 6
    for i, dof in enumerate(("x", "y", "z", "roll", "pitch", "yaw")):
        full[i] = float(values.get(dof, 0.0))
    vehicle.motion.request(MotionRequest(kind=kind, values=tuple(full), disable_axis=axes_mask(*values),
                                         requester=requester, stamp_s=vehicle.clock.now_s()))


def run_until(vehicle, send, done, timeout_s):
    """Renew the requests of ``send`` every tick until ``done()`` or the timeout; True if done."""
    end_s = vehicle.clock.now_s() + timeout_s
    while vehicle.clock.now_s() < end_s:
        send()
        vehicle.advance(TICK_S)
        if done():
            return True
    return False


def panel_point(vehicle, x_in_panel_m):
    """A point on the mapped panel's axis (from the filter's landmark, as a behaviour computes it)."""
    lm = vehicle.navigation.estimate().landmark
    assert lm is not None, "the panel is not mapped"
    yaw = float(lm.rpy_rad[2])
    p = np.asarray(lm.position_m) + x_in_panel_m * np.array([math.cos(yaw), math.sin(yaw), 0.0])
    return p, yaw


def true_pose_in_panel(vehicle):
    truth = vehicle.truth()["vehicle"]["in_panel"]
    return np.asarray(truth["position_m"]), float(truth["yaw_rad"])


def dock_by_hand(vehicle):
    """Map, approach (eqs. 5-6), face the panel, home with pose control on [x, y, z, yaw]."""
    est = vehicle.navigation.estimate
    assert run_until(vehicle, lambda: None, lambda: est().landmark is not None, 10.0), "panel never mapped"

    def approach():
        waypoint, _ = panel_point(vehicle, LAYOUT.approach_waypoint_x_m)
        e = est()
        cmd = approach_command(e.position_m, e.yaw_rad, waypoint)
        request(vehicle, RequestKind.POSE, z=cmd.depth_m, yaw=cmd.desired_yaw_rad)
        request(vehicle, RequestKind.TWIST, x=cmd.surge_mps)

    def at_approach():
        waypoint, _ = panel_point(vehicle, LAYOUT.approach_waypoint_x_m)
        return np.linalg.norm(waypoint - est().position_m) < 0.5

    assert run_until(vehicle, approach, at_approach, 120.0), "approach waypoint not reached"
    vehicle.motion.cancel("test")

    def home():
        target, yaw = panel_point(vehicle, LAYOUT.docking_waypoint_x_m)
        request(vehicle, RequestKind.POSE, x=target[0], y=target[1], z=target[2], yaw=yaw)

    def settled():
        target, yaw = panel_point(vehicle, LAYOUT.docking_waypoint_x_m)
        e = est()
        return (np.abs(target - e.position_m).max() < 0.01 and abs(wrap_angle(yaw - e.yaw_rad)) < 0.005
                and np.linalg.norm(e.velocity_mps) < 0.01)

    assert run_until(vehicle, home, settled, 120.0), "docking waypoint not reached"
    p, yaw = true_pose_in_panel(vehicle)
    return p - np.array([LAYOUT.docking_waypoint_x_m, 0.0, 0.0]), yaw


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
@pytest.mark.parametrize("scenario", [None, TANK_CURRENT])
def test_vehicle_reaches_approach_then_docking_waypoint_within_paper_sigmas(seed, scenario):
    vehicle = make_stub_vehicle(seed, scenario)
    error, yaw_error = dock_by_hand(vehicle)
    assert abs(error[0]) < PAPER_SIGMA["x_m"]
    assert abs(error[1]) < PAPER_SIGMA["y_m"]
    assert abs(error[2]) < PAPER_SIGMA["z_m"]
    assert abs(yaw_error) < PAPER_SIGMA["yaw_rad"]


def vehicle_at_docking_waypoint(seed, scenario=None, offset_m=(0.0, 0.0, 0.0)):
    vehicle_tmp = make_stub_vehicle(seed, scenario)
    T = vehicle_tmp.world.T_world_panel
    p = T[:3, 3] + T[:3, :3] @ (np.array([LAYOUT.docking_waypoint_x_m, 0.0, 0.0]) + np.asarray(offset_m))
    yaw = math.atan2(T[1, 0], T[0, 0])
    sc = load_scenario(scenario) if scenario else None
    vehicle = SimulatedVehicle(seed, sc, SimulatedOptions(), start=RigidBodyState.at(p, yaw))
    assert run_until(vehicle, lambda: None, lambda: vehicle.navigation.estimate().landmark is not None, 5.0)
    return vehicle


def push(vehicle, force_n=35.0):
    """The push behaviour's requests (behaviours/docking.py): X, w = 0 and yaw rate = 0, pitch held level."""
    request(vehicle, RequestKind.WRENCH, requester="push", x=force_n)
    request(vehicle, RequestKind.TWIST, requester="push", z=0.0, yaw=0.0)
    request(vehicle, RequestKind.POSE, requester="push", pitch=0.0)


def test_push_at_35n_seats_all_probes_and_the_dock_holds_under_the_current():
    vehicle = vehicle_at_docking_waypoint(1, TANK_CURRENT, offset_m=(0.0, 0.03, 0.01))
    assert run_until(vehicle, lambda: push(vehicle), vehicle.docked, 20.0), "probes never seated"
    run_until(vehicle, lambda: push(vehicle), lambda: False, 10.0)   # let the arrival's bounce settle
    # With the device imperfections (docs/stub.md) the stack's docked estimate can come about a second
    # before the last probe seats (seed 1: one probe seated at the estimate, all three 1 s later).
    assert all(vehicle.truth()["seated"])
    assert vehicle.docked()
    docked_ticks = 0
    for _ in range(int(60.0 / TICK_S)):       # a minute of pushing under the varying jet
        push(vehicle)
        vehicle.advance(TICK_S)
        docked_ticks += vehicle.docked()
    assert docked_ticks == int(60.0 / TICK_S)


def _seated_vehicle(seed, docked_mode=True):
    vehicle = vehicle_at_docking_waypoint(seed, TANK_CURRENT)
    if not docked_mode:
        vehicle.stack.navigation.set_docked = lambda docked: None    # the same stack without the mode
    assert run_until(vehicle, lambda: push(vehicle), vehicle.docked, 20.0), "probes never seated"
    run_until(vehicle, lambda: push(vehicle), lambda: False, 10.0)   # let the arrival's bounce settle
    assert all(vehicle.truth()["seated"])
    return vehicle


def _push_and_watch(vehicle, duration_s):
    """Push for ``duration_s``; the drift of the filter's position relative to its mapped panel (the true
    vehicle does not move: the funnels hold it) and the ticks the stack said docked."""
    def relative():      # horizontal only: the depth sensor holds z, to its 1 cm noise (sensors.yaml)
        x = vehicle.stack.navigation.state()
        return x[0:2] - x[6:8]

    start, docked_ticks = relative(), 0
    for _ in range(int(duration_s / TICK_S)):
        push(vehicle)
        vehicle.advance(TICK_S)
        docked_ticks += vehicle.docked()
    return float(np.linalg.norm(relative() - start)), docked_ticks


@pytest.mark.parametrize("seed", [16, 58])
def test_docked_navigation_keeps_a_seated_vehicle_docked_where_dead_reckoning_drifts(seed):
    # Two minutes seated under the jet. Without the docked navigation mode (stack/navigation.py) the
    # filter dead-reckons the DVL's per-run offset (sensors.yaml, 1 mm/s per axis) while the front camera
    # is too close to see the panel; with it, the position is anchored where the vehicle is held while the
    # DVL sees it still, and the estimate stays on the seats.
    duration_s = 120.0
    vehicle = _seated_vehicle(seed)
    anchors_before = vehicle.stack.navigation.anchor_updates
    drift_m, docked_ticks = _push_and_watch(vehicle, duration_s)
    assert docked_ticks == int(duration_s / TICK_S)
    assert drift_m < 0.005
    # Nearly every DVL reading (5 Hz, about one bottom-lock loss a minute) was followed by an anchor.
    assert vehicle.stack.navigation.anchor_updates - anchors_before > 0.9 * duration_s * 5.0
    without_m, _ = _push_and_watch(_seated_vehicle(seed, docked_mode=False), duration_s)
    assert without_m > 5 * max(drift_m, 0.001), (drift_m, without_m)


def test_an_idle_docked_vehicle_is_pushed_out_by_the_current():
    vehicle = vehicle_at_docking_waypoint(1, TANK_CURRENT)
    assert run_until(vehicle, lambda: push(vehicle), vehicle.docked, 20.0)
    vehicle.motion.cancel("push")             # the panel has no latch
    assert run_until(vehicle, lambda: None, lambda: not vehicle.docked(), 60.0), "still docked while idle"


def test_an_unrenewed_request_expires_and_thrust_drops_to_zero():
    vehicle = make_stub_vehicle(5)
    request(vehicle, RequestKind.TWIST, x=0.5)
    vehicle.advance(0.2)
    assert np.abs(vehicle.controller.last_setpoints).max() > 0.05
    assert vehicle.motion.active_requests()
    vehicle.advance(1.0)                      # nobody renews it
    assert not vehicle.motion.active_requests()
    assert np.all(vehicle.controller.last_setpoints == 0.0)
    assert np.abs(vehicle.world.thrusters.thrust_n).max() < 1.0   # the lag has died out


def test_depth_step_through_the_whole_stack_settles_without_oscillation():
    vehicle = make_stub_vehicle(6)
    vehicle.advance(3.0)                      # let the depth sensor correct the initial fix
    z0 = vehicle.world.state.eta[2]
    target = vehicle.navigation.estimate().position_m[2] - 1.0   # up: the tank floor is 5 m down
    depths = []
    for _ in range(int(25.0 / TICK_S)):
        request(vehicle, RequestKind.POSE, z=target)
        vehicle.advance(TICK_S)
        depths.append(z0 - vehicle.world.state.eta[2])
    depths = np.array(depths)
    assert depths.max() < 1.10                # overshoot below 10 %
    assert abs(depths[-50:] - depths[-1]).max() < 0.02   # settled over the last 5 s
    assert abs(depths[-1] - 1.0) < 0.05


def trajectory(seed, steps=300):
    vehicle = make_stub_vehicle(seed, TANK_CURRENT)
    out = []
    for _ in range(steps):
        request(vehicle, RequestKind.TWIST, x=0.3, yaw=0.05)
        vehicle.advance(TICK_S)
        out.append(np.concatenate([vehicle.world.state.eta, vehicle.navigation.estimate().position_m]))
    return np.array(out)


def test_same_seed_gives_a_bit_identical_trajectory_and_another_seed_differs():
    a, b, c = trajectory(11), trajectory(11), trajectory(12)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_front_camera_detections_feed_the_map_through_the_filter():
    vehicle = make_stub_vehicle(7)
    vehicle.advance(3.0)
    det = vehicle.perception.latest(DetectionKind.PANEL)
    assert det is not None and vehicle.clock.now_s() - det.t_s < 0.5
    lm = vehicle.navigation.estimate().landmark
    assert lm is not None
    # SLAM: the map is right relative to the vehicle, even if the vehicle's absolute fix is off.
    est_rel = np.asarray(lm.position_m) - vehicle.navigation.estimate().position_m
    true_rel = vehicle.world.T_world_panel[:3, 3] - vehicle.world.state.eta[:3]
    # Within 6 cm at about 4 m: the front camera's calibration errors (docs/stub.md) alone put the map
    # 1-2 cm off at 2-3.5 m (tests/test_camera_calibration.py).
    assert np.linalg.norm(est_rel - true_rel) < 0.06


def test_reading_the_truth_does_not_change_the_run():
    """truth() is for analysis (the recorder samples it every second): it must not take an encoder reading,
    which would draw noise and make a recorded run differ from the same run unrecorded."""
    def run(read_truth: bool) -> list[float]:
        vehicle = make_stub_vehicle(5)
        readings = []
        for k in range(30):
            vehicle.arm.request_joint_velocities([0.05, -0.05, 0.05, 0.1], "test")
            vehicle.advance(TICK_S)
            if read_truth:
                vehicle.truth()
            if k % 5 == 4:
                readings.extend(vehicle.arm.state().hall_positions_rad.tolist())
        return readings

    assert run(read_truth=True) == run(read_truth=False)
