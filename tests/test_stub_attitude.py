"""Roll and pitch as passively stable degrees of freedom of the stub (``tank.yaml`` ``physics.roll_pitch``):
the restoring moments of a centre of gravity below the centre of buoyancy, the thrusters' and the drag's
moments, the contact at the panel and what the sensors and the stack's filter make of a tilted vehicle."""

import math
from pathlib import Path

import numpy as np
import pytest

from iauv.behaviours.docking import HoldDocked, Push
from iauv.estimators.ekf_slam import landmark_measurement
from iauv.geometry import rpy_to_R
from iauv.perception.modelled import ModelledPerception
from iauv.tools.assembly import RunSpec, assemble
from iauv.tools.simulated import SimulatedOptions, SimulatedVehicle
from iauv.vehicles.cameras import load_camera_config
from iauv.vehicles.layout import T_body_front_camera, T_world_panel, load_layout, load_panel
from iauv.vehicles.stub.config import load_stub_config
from iauv.vehicles.stub.dynamics import RigidBodyState
from iauv.vehicles.stub.scenario import parse_scenario
from iauv.vehicles.stub.world import StubWorld

DOCK = Path(__file__).resolve().parent.parent / "missions" / "dock.yaml"
CONFIG = load_stub_config()
FREE = CONFIG.with_roll_pitch(True)      # the default
HELD = CONFIG.with_roll_pitch(False)     # the 4-DoF model
PARAMS = CONFIG.params
WEIGHT_N = PARAMS.mass_kg * PARAMS.gravity_mps2
BG_M = -PARAMS.centre_of_buoyancy_m[2]
NOMINAL = parse_scenario("name: nominal\nimperfections: false\n", "nominal.yaml")


def world(state, config=FREE, scenario=NOMINAL, seed=0):
    return StubWorld(config, scenario, np.random.default_rng(seed), start=state)


def mid_tank(rpy=(0.0, 0.0, 0.0)):
    eta = np.array([-3.0, 0.0, 2.5, *rpy])
    return RigidBodyState(eta, np.zeros(6))


def test_roll_and_pitch_are_free_by_default_and_held_at_zero_in_the_4dof_model_whatever_the_moments():
    assert CONFIG.tank.physics.roll_pitch
    w = world(mid_tank(), config=HELD)
    for _ in range(100):
        w.add_external_wrench([0.0, 0.0, 0.0, 20.0, 20.0, 0.0])
        w.step([0.5, 0.5, 0.5, -0.5, 0.5])
    assert w.state.eta[3] == 0.0 and w.state.eta[4] == 0.0


def test_a_tilted_vehicle_rights_itself_with_the_overdamped_time_constant_of_its_restoring_moment():
    """Released at 10 deg of roll and pitch, no thrust: M = -W BG sin(theta) against the damping and
    inertia of girona500.yaml (I theta'' + D theta' + W BG theta = 0: roots (-D +- sqrt(D^2 - 4 I W BG)) / 2I,
    the slow one 2.7 s for the nominal 8 kg m^2, 130 N m s, W BG = 48 N m)."""
    theta0 = math.radians(10.0)
    w = world(mid_tank((theta0, theta0, 0.0)))
    inertia, damping = PARAMS.inertia_kgm2[1], PARAMS.linear_damping[4]
    stiffness = WEIGHT_N * BG_M
    slow = (-damping + math.sqrt(damping ** 2 - 4 * inertia * stiffness)) / (2 * inertia)
    tau_s = -1.0 / slow
    angles = []
    for _ in range(int(round(15.0 / w.dt_s))):
        w.step(np.zeros(5))
        angles.append((w.t_s, w.state.eta[3], w.state.eta[4]))
    at_tau = min(angles, key=lambda a: abs(a[0] - tau_s))
    for angle in at_tau[1:]:
        assert 0.3 * theta0 < angle < 0.45 * theta0        # about exp(-1) of the release, without overshoot
    assert abs(angles[-1][1]) < math.radians(0.3) and abs(angles[-1][2]) < math.radians(0.3)
    assert min(a[2] for a in angles) > -1e-3                # overdamped: it does not swing through level


def test_steady_surge_pitches_the_vehicle_by_the_moment_of_thrust_and_drag_over_the_restoring_stiffness():
    """At steady speed the drag (acting at the centre of buoyancy, BG above the centre of gravity) equals
    the surge thrust (0.02 m above it): M = (BG - 0.02) T = W BG sin(theta)."""
    w = world(RigidBodyState(np.array([-7.0, 0.0, 2.5, 0.0, 0.0, 0.0]), np.zeros(6)))
    sp = [0.5, 0.5, 0.0, 0.0, 0.0]
    for _ in range(int(round(12.0 / w.dt_s))):
        w.step(sp)
    thrust_n = 2 * 140.0 * 0.25
    z_thrust = -PARAMS.thrusters[0].position_m[2]
    expected = math.asin((BG_M - z_thrust) * thrust_n / (WEIGHT_N * BG_M))
    assert w.state.eta[4] == pytest.approx(expected, rel=0.05)
    assert expected > math.radians(2.0)                      # bow up, a few degrees at 0.7 m/s
    assert abs(w.state.eta[3]) < math.radians(0.2)           # symmetric thrust: no roll


def test_sway_thrust_rolls_the_vehicle_towards_the_drag_side():
    w = world(mid_tank())
    for _ in range(int(round(6.0 / w.dt_s))):
        w.step([0.0, 0.0, 0.0, 0.0, 0.6])
    assert w.state.nu[1] > 0.3
    assert w.state.eta[3] < -math.radians(1.0)               # drag to port, above the centre of gravity


def test_the_ahrs_reports_the_true_roll_and_pitch_with_its_noise():
    w = world(mid_tank((0.05, -0.04, 0.0)))
    for _ in range(20):
        w.step(np.zeros(5))
    readings = w.read_ahrs()
    assert readings
    truth = w.state.eta
    std = CONFIG.sensors.ahrs.roll_pitch_std_rad
    for r in readings[-3:]:
        assert abs(r.rpy_rad[0] - truth[3]) < 0.05 and abs(r.rpy_rad[1] - truth[4]) < 0.05
    assert abs(readings[-1].rpy_rad[1] - truth[4]) < 6 * std + 0.002    # a step's motion plus the noise


def test_a_panel_detection_from_a_pitched_vehicle_lands_on_the_panel_only_with_the_ahrs_attitude():
    """The stack's landmark measurement rotates the camera's view into the world with the AHRS's roll and
    pitch (estimators.ekf_slam.landmark_measurement): a view from a vehicle pitched 3 deg puts the panel where
    it is; assuming the vehicle level would put it ~15 cm off at 3 m."""
    panel, layout = load_panel(), load_layout()
    T_wp = T_world_panel(panel)
    rpy = np.array([0.01, math.radians(3.0), 0.05])
    p_body = T_wp[:3, :3] @ [-3.0, 0.1, -layout.front_camera.position_m[2]] + T_wp[:3, 3]
    T_world_body = np.eye(4)
    T_world_body[:3, :3] = rpy_to_R(rpy)
    T_world_body[:3, 3] = p_body
    cameras = load_camera_config().without_calibration_error()
    modelled = ModelledPerception(cameras, panel, layout)
    det = modelled.panel(T_world_body, T_wp, 0.0, np.random.default_rng(0))
    assert det is not None
    z, _ = landmark_measurement(T_body_front_camera(layout), det.T_camera_object, None, rpy)
    panel_world = p_body + rpy_to_R(rpy) @ z[:3]
    assert np.linalg.norm(panel_world - T_wp[:3, 3]) < 0.01
    level = [0.0, 0.0, rpy[2]]
    z_level, _ = landmark_measurement(T_body_front_camera(layout), det.T_camera_object, None, level)
    assert np.linalg.norm(p_body + rpy_to_R(level) @ z_level[:3] - T_wp[:3, 3]) > 0.1


def test_with_roll_and_pitch_free_the_push_pitches_the_vehicle_and_the_top_probe_stays_off_its_seat():
    """Why the push holds the vehicle level (docs/stub.md, "Roll and pitch"): the seats push back 0.2-0.45 m
    above the surge thrusters' line, a couple of 35 N x 0.18 m bow up; with pitch free and no hold the
    vehicle pitches about its two lower probes, and the top probe stops short of its seat."""
    panel, layout = load_panel(), load_layout()
    T_wp = T_world_panel(panel)
    start = T_wp[:3, :3] @ [layout.docking_waypoint_x_m, 0.0, 0.0] + T_wp[:3, 3]
    push = [math.sqrt(17.5 / 140.0)] * 2 + [0.0] * 3
    results = {}
    for name, cfg in (("held", HELD), ("free", FREE)):
        w = world(RigidBodyState.at(start, panel.world_pose.yaw_rad), config=cfg)
        for _ in range(int(round(20.0 / w.dt_s))):
            nu = w.state.nu
            w.add_external_wrench([0.0, 0.0, -300.0 * nu[2], 0.0, 0.0, -40.0 * nu[5]])   # w = 0, r = 0
            w.step(push)
        results[name] = (w.seated, w.state.eta[4])
    assert results["held"][0] == (True, True, True)
    seated, pitch = results["free"]
    assert seated[:2] == (True, True) and not seated[2]
    assert math.radians(2.0) < pitch < math.radians(8.0)


def test_with_roll_and_pitch_free_the_push_holding_level_seats_every_probe_and_the_paper_push_does_not():
    """The whole dock mission on the stack (seed 1, default scenario), roll and pitch free. The push holds
    the vehicle level by default (``hold_level``: a pose on pitch, the controller's pitch hold) and ends with
    every probe seated and the vehicle level. The paper's push (``hold_level: false``) pitches the bow up
    about the lower probes, the top probe stays off its seat, and the stack, which sees the pitch on its
    AHRS, does not call that docked: the push times out (NOT_SEATED)."""
    built = []

    def factory(seed, scenario, perception="model", **options):
        built.append(SimulatedVehicle(seed, scenario, SimulatedOptions(perception=perception, **options),
                                      config=FREE))
        return built[-1]

    def level(cls, hold):
        return lambda name, params, ctx: cls(name, params.model_copy(update={"hold_level": hold}), ctx)

    ends = {}
    for hold in (True, False):
        spec = RunSpec(DOCK, seed=1, perception="model", overrides={"attempts": 1}, substitutions={
            "push": level(Push, hold), "hold_docked": level(HoldDocked, hold)})
        result = assemble(spec, vehicle_factory=factory).run()
        truth = built[-1].truth()
        reasons = [f.reason for f in result.report.failures]
        ends[hold] = (result.status, reasons, truth["seated"], math.degrees(truth["vehicle"]["rpy_rad"][1]))
    status, _, seated, pitch_deg = ends[True]
    assert status == "SUCCESS" and seated == [True, True, True] and abs(pitch_deg) < 0.5
    status, reasons, _, _ = ends[False]
    assert status == "FAILURE" and "NOT_SEATED" in reasons
