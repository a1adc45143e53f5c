"""The stub world as a whole: determinism, the fault schedule and its effects, external wrenches, the
tank jet's disturbance, and the truth summary."""

import json
import math

import numpy as np
import pytest

from iauv.errors import ScenarioError
from iauv.vehicles.stub.config import load_stub_config
from iauv.vehicles.stub.dynamics import RigidBodyState
from iauv.vehicles.stub.scenario import SCENARIO_DIR, Fault, Scenario, load_scenario, parse_scenario
from iauv.vehicles.stub.world import StubWorld

CONFIG = load_stub_config()
IDLE = np.zeros(5)


def world(text="name: w\nimperfections: false\n", seed=0, start=None):
    return StubWorld(CONFIG, parse_scenario(text, "w.yaml"), np.random.default_rng(seed), start=start)


def run(w, seconds, setpoints=IDLE):
    for _ in range(int(round(seconds / w.dt_s))):
        w.step(setpoints)


def trajectory(seed, seconds=30.0):
    """A run of the tank-current scenario under a fixed open-loop thruster pattern."""
    w = StubWorld(CONFIG, load_scenario(SCENARIO_DIR / "tank_current.yaml"), np.random.default_rng(seed))
    etas, readings = [], []
    for k in range(int(seconds / w.dt_s)):
        t = k * w.dt_s
        w.step([0.3 * math.sin(0.2 * t), 0.3 * math.cos(0.3 * t), 0.1, -0.1, 0.2 * math.sin(0.5 * t)])
        etas.append(w.state.eta.copy())
        readings += [r.velocity_mps for r in w.read_dvl()] + [r.rpy_rad for r in w.read_ahrs()]
    return np.array(etas), np.array(readings)


def test_the_same_seed_gives_bit_identical_trajectories_and_readings():
    eta_a, read_a = trajectory(11)
    eta_b, read_b = trajectory(11)
    assert np.array_equal(eta_a, eta_b)
    assert np.array_equal(read_a, read_b)


def test_different_seeds_give_different_starts_and_noise():
    eta_a, read_a = trajectory(11, seconds=2.0)
    eta_b, read_b = trajectory(12, seconds=2.0)
    assert not np.allclose(eta_a[0], eta_b[0])
    assert not np.allclose(read_a, read_b)


def test_the_clock_advances_by_the_fixed_step():
    w = world()
    run(w, 10.0)
    assert w.dt_s == CONFIG.tank.physics.dt_s
    assert w.t_s == pytest.approx(10.0, abs=1e-12)


def test_an_idle_vehicle_drifts_with_the_constant_current():
    w = world("name: drift\ncurrents: {constant_ned_mps: [0.0, 0.1, 0.0]}\n",
              start=RigidBodyState.at([0.0, 0.0, 2.0]))
    run(w, 30.0)          # before it reaches the east wall
    # Only quadratic damping in translation: the speed closes on the current's as 1 / (0.1 - v) ~ t.
    assert 0.06 < w.state.nu[1] < 0.1
    assert w.state.eta[1] > 1.2 and abs(w.state.eta[0]) < 1e-6
    assert w.truth()["current_ned_mps"] == [0.0, 0.1, 0.0]


def test_an_external_wrench_acts_for_one_step_only():
    w = world(start=RigidBodyState.at([0.0, 0.0, 2.0]))
    w.add_external_wrench([147.0, 0.0, 0.0, 0.0, 0.0, 0.0])   # 1 m/s^2 on 98 + 49 kg
    w.step(IDLE)
    u1 = w.state.nu[0]
    w.step(IDLE)
    assert u1 == pytest.approx(147.0 * w.dt_s / 147.0, rel=1e-3)
    assert w.state.nu[0] <= u1


def test_a_timed_thruster_failure_stops_that_thruster_for_its_duration():
    w = world("name: f\nfaults:\n"
              "  - {kind: thruster_failure, at_s: 1.0, duration_s: 2.0, params: {thruster: surge_port}}\n",
              start=RigidBodyState.at([0.0, 0.0, 2.0]))
    full = [1.0, 1.0, 0.0, 0.0, 0.0]
    run(w, 0.9, full)
    assert not w.fault_active("thruster_failure")
    run(w, 1.0, full)
    assert w.fault_active("thruster_failure", thruster="surge_port")
    assert w.thrusters.thrust_n[0] == 0.0 and w.thrusters.thrust_n[1] > 100.0
    assert w.truth()["failed_thrusters"] == ["surge_port"]
    run(w, 2.0, full)
    assert not w.active_faults
    assert w.thrusters.thrust_n[0] > 100.0
    assert [action for _, action, _ in w.fault_log] == ["injected", "cleared"]


def test_a_thruster_failure_by_index_is_accepted_and_an_unknown_name_is_a_located_error():
    w = world("name: f\nfaults:\n  - {kind: thruster_failure, at_s: 0.0, params: {thruster: 4}}\n")
    assert w.thrusters.failed[4]
    with pytest.raises(ScenarioError) as info:
        world("name: f\nfaults:\n  - {kind: thruster_failure, at_s: 0.0, params: {thruster: bow}}\n")
    assert str(info.value).startswith("w.yaml:3:5:") and "no thruster named 'bow'" in str(info.value)


def test_triggered_faults_wait_for_inject_and_end_with_clear():
    w = world("name: f\nfaults:\n"
              "  - {kind: camera_blackout, when: {node_started: Homing}, params: {camera: front}}\n")
    run(w, 5.0)
    assert not w.active_faults
    (fault,) = w.scenario.triggered_faults
    w.inject(fault)
    assert w.fault_active("camera_blackout", camera="front")
    assert not w.fault_active("camera_blackout", camera="stereo")
    assert not w.fault_active("detection_dropout")
    run(w, 5.0)
    assert w.fault_active("camera_blackout")            # no duration: lasts until cleared
    w.clear(fault)
    assert not w.active_faults


def test_an_injected_fault_with_a_duration_expires_by_itself():
    w = world()
    w.inject(Fault.make("valve_stuck", duration_s=1.0))
    run(w, 0.9)
    assert w.fault_active("valve_stuck")
    run(w, 0.2)
    assert not w.fault_active("valve_stuck")


def test_a_panel_move_moves_the_true_panel_while_it_lasts():
    w = world("name: f\nfaults:\n  - kind: panel_moved\n    at_s: 1.0\n    duration_s: 2.0\n"
              "    params: {delta_position_m: [0.2, -0.1, 0.05], delta_yaw_rad: 0.1}\n")
    before = w.T_world_panel.copy()
    run(w, 1.5)
    moved = w.T_world_panel
    assert moved[:3, 3] - before[:3, 3] == pytest.approx([0.2, -0.1, 0.05])
    yaw0, yaw1 = (math.atan2(T[1, 0], T[0, 0]) for T in (before, moved))
    assert yaw1 - yaw0 == pytest.approx(0.1)
    assert w.truth()["panel"]["position_m"] == pytest.approx(list(moved[:3, 3]))
    run(w, 2.0)
    assert np.allclose(w.T_world_panel, before)


def test_a_current_gust_pushes_the_vehicle_while_it_lasts():
    w = world("name: f\nfaults:\n"
              "  - {kind: current_gust, at_s: 0.0, duration_s: 5.0,"
              " params: {force_ned_n: [0.0, 30.0, 0.0]}}\n",
              start=RigidBodyState.at([0.0, 0.0, 2.0]))
    run(w, 5.0)
    v_east = w.state.nu[1]
    assert w.state.eta[1] > 1.0 and v_east > 0.3
    run(w, 5.0)
    assert w.state.nu[1] < 0.5 * v_east                # damped out once the gust is over


def test_teleport_moves_the_vehicle_at_rest_and_refuses_places_outside_the_tank():
    w = world(start=RigidBodyState.at([0.0, 0.0, 2.0]))
    run(w, 2.0, [0.5, 0.5, 0.0, 0.0, 0.0])
    w.teleport(RigidBodyState.at([1.0, -1.0, 3.0], 0.5))
    assert w.state.eta == pytest.approx([1.0, -1.0, 3.0, 0.0, 0.0, 0.5])
    assert np.all(w.state.nu == 0.0)
    with pytest.raises(ValueError, match="outside the tank"):
        w.teleport(RigidBodyState.at([0.0, 0.0, 9.0]))


def test_a_start_outside_the_tank_is_a_scenario_error_at_the_start_key():
    with pytest.raises(ScenarioError) as info:
        world("name: out\nstart:\n  frame: world\n  x_m: 30.0\n  y_m: 0.0\n  z_m: 2.0\n")
    assert str(info.value).startswith("w.yaml:3:") and "outside the tank" in str(info.value)


def test_drawn_starts_outside_the_tank_are_drawn_again_until_one_fits():
    text = ("name: wide\nstart:\n  frame: world\n  x_m: {uniform: [-12.0, 12.0]}\n"
            "  y_m: {uniform: [-6.0, 6.0]}\n  z_m: {uniform: [-1.0, 6.0]}\n")
    redrawn = 0
    for seed in range(40):
        w = world(text, seed=seed)
        assert w.walls.inside(w.state.eta[:3])
        redrawn += w.start_draws > 1
    assert redrawn > 10                     # most of that box is outside the tank: redraws happen
    assert world(text, seed=7).state.eta.tolist() == world(text, seed=7).state.eta.tolist()


def test_the_walls_keep_a_runaway_vehicle_in_the_tank():
    w = world(start=RigidBodyState.at([0.0, 0.0, 2.0], math.pi))    # heading south at full surge
    run(w, 30.0, [1.0, 1.0, -1.0, -1.0, 0.0])                      # and up, towards the surface
    south_wall_x = CONFIG.tank.origin_ned_m[0]
    hull = CONFIG.tank.walls.hull_radius_m
    x, _, z = w.state.eta[:3]
    assert south_wall_x < x < south_wall_x + hull     # pressed on the south wall, not through it
    assert -0.2 < z < 0.5                             # held at the surface
    assert abs(w.state.nu[0]) < 0.05                  # stopped there


def homing_offset(jet, controlled, seed=0, seconds=40.0):
    """Largest distance from the docking waypoint, in the jet's path, over a run."""
    layout = CONFIG.layout
    text = "name: homing\n" + ("currents: {tank_thruster: {enabled: true}}\n" if jet else "")
    scenario = parse_scenario(text)
    T = scenario.T_world_panel()
    target = T[:3, :3] @ [layout.docking_waypoint_x_m - 0.4, 0.0, 0.0] + T[:3, 3]
    w = StubWorld(CONFIG, scenario, np.random.default_rng(seed), start=RigidBodyState.at(target, 0.0))
    integral = np.zeros(2)
    worst = 0.0
    for _ in range(int(seconds / w.dt_s)):
        s = w.state
        err = target[:2] - s.eta[:2]
        if controlled:
            # A PID on north/east (world frame), rotated into the body: a stand-in for the pose controller.
            integral += err * w.dt_s
            c, sn = math.cos(s.eta[5]), math.sin(s.eta[5])
            v_ned = np.array([c * s.nu[0] - sn * s.nu[1], sn * s.nu[0] + c * s.nu[1]])
            f = 600.0 * err + 150.0 * integral - 500.0 * v_ned
            w.add_external_wrench([c * f[0] + sn * f[1], -sn * f[0] + c * f[1], -300.0 * s.nu[2], 0, 0,
                                   -40.0 * s.nu[5] - 80.0 * s.eta[5]])
        w.step(IDLE)
        worst = max(worst, float(np.hypot(*err)))
    return worst


def test_the_tank_jet_disturbs_a_homing_vehicle_that_a_pid_can_hold():
    assert homing_offset(jet=False, controlled=False) < 0.01        # still water: it stays put
    assert homing_offset(jet=True, controlled=False) > 1.0          # the jet sweeps an idle vehicle away
    held = homing_offset(jet=True, controlled=True)
    assert 0.01 < held < 0.10                                        # disturbed, but held within 10 cm


def test_truth_is_plain_json_with_the_vehicle_and_the_panel():
    w = StubWorld(CONFIG, Scenario.default(), np.random.default_rng(0))
    run(w, 1.0)
    truth = json.loads(json.dumps(w.truth()))
    assert truth["t_s"] == pytest.approx(1.0)
    assert truth["vehicle"]["position_m"] == pytest.approx(list(w.state.eta[:3]))
    assert truth["docked"] is False and truth["seated"] == [False, False, False]
    assert set(truth) >= {"panel", "contact_wrench", "thrust_n", "tank_thruster", "active_faults"}
    assert truth["vehicle"]["in_panel"]["position_m"][0] < -2.0
