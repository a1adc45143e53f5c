"""Contact between the stub vehicle and the panel: funnels guide the probes in, the face stops a vehicle
that misses them, and with no latch the tank's current pushes out a vehicle that stops pushing."""

import math

import numpy as np
import pytest

from iauv.controllers.config import load_gains
from iauv.controllers.pid import PID
from iauv.vehicles.layout import T_world_panel, load_layout, load_panel
from iauv.vehicles.stub.config import load_stub_config
from iauv.vehicles.stub.contact import ContactModel
from iauv.vehicles.stub.dynamics import RigidBodyState
from iauv.vehicles.stub.scenario import parse_scenario
from iauv.vehicles.stub.world import StubWorld

CONFIG = load_stub_config()
PITCH_HOLD = load_gains().pitch_hold.pitch
PANEL = load_panel()
LAYOUT = load_layout()
DOCKED_X = LAYOUT.docked_x_m                   # body origin in P with the probe tips on the seats
WAYPOINT_X = LAYOUT.docking_waypoint_x_m       # probes "nearly inside" the funnels
# 35 N forward from the two surge thrusters: 17.5 N each = 140 u^2.
PUSH = np.array([math.sqrt(17.5 / 140.0)] * 2 + [0.0] * 3)
IDLE = np.zeros(5)


def world_at(x_p, y_p=0.0, z_p=0.0, yaw_p=0.0, *, jet=False, panel_yaw=0.0, seed=0):
    """A world with the vehicle at rest at (x_p, y_p, z_p, yaw_p) in the panel frame P."""
    text = "name: contact\nimperfections: false\n"     # the nominal plant: contact mechanics only
    if jet:
        text += "currents: {tank_thruster: {enabled: true}}\n"
    if panel_yaw:
        p = PANEL.world_pose.position_m
        text += f"panel: {{position_m: [{p[0]}, {p[1]}, {p[2]}], yaw_rad: {panel_yaw}}}\n"
    scenario = parse_scenario(text, "contact.yaml")
    T = scenario.T_world_panel(T_world_panel(PANEL))
    p = T[:3, :3] @ [x_p, y_p, z_p] + T[:3, 3]
    start = RigidBodyState.at(p, panel_yaw + yaw_p)
    return StubWorld(CONFIG, scenario, np.random.default_rng(seed), start=start)


def run(world, seconds, setpoints):
    """Step with fixed thruster setpoints and hold heave and yaw rate at zero with a P controller on the
    body (as the paper's push does: X = 35 N, w = 0, yaw rate = 0), and the pitch level with the vehicle
    controller's pitch hold (gains.yaml ``pitch_hold``, as the push asks for it; roll and pitch are free)."""
    g = PITCH_HOLD
    hold = PID(g.kp, g.ki, g.kd)
    history = []
    for _ in range(int(round(seconds / world.dt_s))):
        eta, nu = world.state.eta, world.state.nu
        m = hold.update(-eta[4], eta[4], world.dt_s, measurement_rate=nu[4])
        world.add_external_wrench([0.0, 0.0, -300.0 * nu[2], 0.0, m, -40.0 * nu[5]])
        world.step(setpoints)
        history.append(world.docked)
    return history


def in_panel(world):
    p, yaw = world.vehicle_in_panel()
    return p, yaw


@pytest.mark.parametrize(("y_p", "z_p", "yaw_p"),
                         [(0.08, 0.0, 0.0), (-0.08, 0.03, 0.02), (0.05, -0.04, -0.03)])
def test_pushing_at_35n_with_a_lateral_offset_is_guided_into_the_funnels_and_docks(y_p, z_p, yaw_p):
    world = world_at(WAYPOINT_X, y_p, z_p, yaw_p)
    history = run(world, 20.0, PUSH)
    p, yaw = in_panel(world)
    assert world.docked and all(world.seated)
    assert all(history[-250:])                                  # docked and staying docked for the last 5 s
    # The funnels absorbed the offset: the probes sit in the throats.
    clearance = PANEL.funnels.throat_radius_m - LAYOUT.probe_radius_m
    assert abs(p[1]) < clearance + 0.005 and abs(p[2]) < clearance + 0.005
    assert p[0] == pytest.approx(DOCKED_X, abs=0.005)
    assert abs(yaw) < 0.03
    # The seats carry the push.
    assert world.contact_wrench[0] == pytest.approx(-35.0, rel=0.05)


def test_docking_works_the_same_in_a_yawed_panel_frame():
    world = world_at(WAYPOINT_X, 0.07, 0.0, 0.0, panel_yaw=0.6)
    run(world, 20.0, PUSH)
    p, yaw = in_panel(world)
    assert world.docked
    assert p[0] == pytest.approx(DOCKED_X, abs=0.005) and abs(yaw) < 0.03


def test_the_panel_face_stops_a_vehicle_that_misses_the_funnels():
    world = world_at(WAYPOINT_X, 0.25)      # 25 cm to the side: every probe tip is outside its mouth
    history = run(world, 20.0, PUSH)
    p, _ = in_panel(world)
    tip_x = p[0] + LAYOUT.probes_tip_m[0][0]
    assert not any(history)
    assert tip_x == pytest.approx(PANEL.funnels.mouth_x_m, abs=0.004)   # tips pressed on the face
    assert abs(world.state.nu[0]) < 1e-3
    assert world.contact_wrench[0] == pytest.approx(-35.0, rel=0.05)


def test_a_vehicle_that_stops_pushing_without_current_stays_in_the_funnels():
    world = world_at(DOCKED_X)
    run(world, 10.0, PUSH)
    assert world.docked
    run(world, 30.0, IDLE)
    p, _ = in_panel(world)
    assert p[0] + LAYOUT.probes_tip_m[0][0] > PANEL.funnels.mouth_x_m    # the tips are still inside


def test_a_docked_vehicle_pushing_at_35n_stays_docked_under_the_tank_jet():
    world = world_at(DOCKED_X, jet=True, seed=3)
    history = run(world, 50.0, PUSH)          # more than two redraws of the jet's setpoint
    assert all(history[100:])


@pytest.mark.parametrize("seed", [1, 2])
def test_an_idle_docked_vehicle_under_the_tank_jet_is_pushed_out(seed):
    world = world_at(DOCKED_X, jet=True, seed=seed)
    run(world, 10.0, PUSH)
    assert world.docked
    out_after = None
    for k in range(int(40.0 / world.dt_s)):
        world.step(IDLE)
        p, _ = in_panel(world)
        if p[0] + LAYOUT.probes_tip_m[0][0] < PANEL.funnels.mouth_x_m:
            out_after = (k + 1) * world.dt_s
            break
    assert not world.docked
    assert out_after is not None and 3.0 < out_after < 30.0


# -------------------------------------------------------------------------------------------------------
# The contact model alone


def model_and_panel():
    return ContactModel(PANEL, LAYOUT, CONFIG.tank.contact), T_world_panel(PANEL)


def state_in_panel(T, x_p, y_p=0.0, z_p=0.0, nu=None):
    p = T[:3, :3] @ [x_p, y_p, z_p] + T[:3, 3]
    return RigidBodyState.at(p, math.atan2(T[1, 0], T[0, 0]), nu)


def test_no_force_and_nothing_seated_away_from_the_panel():
    model, T = model_and_panel()
    tau, seated = model.wrench(T, state_in_panel(T, -2.0, 0.3))
    assert np.all(tau == 0.0) and seated == (False, False, False)


def test_probes_on_their_seats_are_seated_and_a_centimetre_short_are_not():
    model, T = model_and_panel()
    _, seated = model.wrench(T, state_in_panel(T, DOCKED_X + 0.0005))
    assert seated == (True, True, True)
    _, seated = model.wrench(T, state_in_panel(T, DOCKED_X - 0.01))
    assert seated == (False, False, False)


def test_a_probe_on_the_funnel_wall_is_pushed_back_and_towards_the_axis():
    model, T = model_and_panel()
    # Tips 10 cm into the funnels and 8 cm to the right: the wall radius there is 0.14 - 0.55 * 0.10 =
    # 0.085 m, less than the 0.08 m offset plus the 0.02 m probe radius.
    x_p = PANEL.funnels.mouth_x_m + 0.10 - LAYOUT.probes_tip_m[0][0]
    tau, seated = model.wrench(T, state_in_panel(T, x_p, 0.08))
    assert tau[0] < 0.0 and tau[1] < 0.0            # back out (-x) and to the left (-y, towards the axes)
    assert tau[1] / tau[0] == pytest.approx(1.0 / model.slope, rel=1e-6)   # along the cone's normal
    assert not any(seated)


def test_the_contact_moment_about_the_centre_of_mass_turns_a_yawed_vehicle_back():
    model, T = model_and_panel()
    # Yawed 0.01 rad to starboard on the seats: the left-hand probe goes further in than the right-hand one,
    # so its seat pushes harder and the moment turns the bow back to port.
    state = state_in_panel(T, DOCKED_X + 0.002)
    state.eta[5] += 0.01
    tau, _ = model.wrench(T, state)
    assert tau[0] < 0.0
    assert tau[5] < 0.0
    state.eta[5] -= 0.02
    tau, _ = model.wrench(T, state)
    assert tau[5] > 0.0


def test_a_vehicle_behind_the_panel_feels_no_contact():
    model, T = model_and_panel()
    for x_p in (0.6, 1.5):                          # every contact point well past the face
        tau, seated = model.wrench(T, state_in_panel(T, x_p, 0.0))
        assert np.all(tau == 0.0) and not any(seated)
