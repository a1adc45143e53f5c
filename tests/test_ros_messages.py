"""The message classes generated from ``ros/msg/`` with genpy: their fields are cola2's as listed in
docs/ros.md, their MD5 sums the recorded ones, and iauv's types survive a trip through ROS's own
serialisation. No ROS master needed; ROS itself is (tests/ros_master.py: skipped without it, except in CI).
"""

from __future__ import annotations

import io
import math
import re

import numpy as np
import pytest
from ros_master import ROOT, require_ros

from iauv.ros import convert
from iauv.ros.messages import load_messages, md5sums
from iauv.ros.messages import require_ros as ros_modules
from iauv.vehicles.arm_kinematics import load_arm_config
from iauv.vehicles.hal import (
    AhrsReading,
    ArmGoalStatus,
    ArmState,
    DepthReading,
    Detection,
    DetectionKind,
    DvlReading,
    Event,
    GpsReading,
    JointEncoderReading,
    LandmarkEstimate,
    MotionRequest,
    NavigationEstimate,
    Priority,
    RequestKind,
    VehicleEvent,
    axes_mask,
)

# cola2_msgs as read from public copies of cola2's definitions (docs/ros.md: Message definitions).
COLA2_FIELDS = {
    "NavSts": [("header", "std_msgs/Header"), ("global_position", "cola2_msgs/DecimalLatLon"),
               ("origin", "cola2_msgs/DecimalLatLon"), ("position", "cola2_msgs/NED"),
               ("altitude", "float32"),
               ("body_velocity", "geometry_msgs/Point"), ("orientation", "cola2_msgs/RPY"),
               ("orientation_rate", "cola2_msgs/RPY"), ("position_variance", "cola2_msgs/NED"),
               ("orientation_variance", "cola2_msgs/RPY")],
    "WorldWaypointReq": [("header", "std_msgs/Header"), ("goal", "cola2_msgs/GoalDescriptor"),
                         ("altitude_mode", "bool"), ("position", "cola2_msgs/NED"), ("altitude", "float32"),
                         ("orientation", "cola2_msgs/RPY"), ("disable_axis", "cola2_msgs/Bool6Axis"),
                         ("position_tolerance", "geometry_msgs/Vector3"),
                         ("orientation_tolerance", "cola2_msgs/RPY")],
    "BodyVelocityReq": [("header", "std_msgs/Header"), ("goal", "cola2_msgs/GoalDescriptor"),
                        ("twist", "geometry_msgs/Twist"), ("disable_axis", "cola2_msgs/Bool6Axis")],
    "BodyForceReq": [("header", "std_msgs/Header"), ("goal", "cola2_msgs/GoalDescriptor"),
                     ("wrench", "geometry_msgs/Wrench"), ("disable_axis", "cola2_msgs/Bool6Axis")],
    "GoalDescriptor": [("requester", "string"), ("priority", "uint32")],
    "Bool6Axis": [(n, "bool") for n in ("x", "y", "z", "roll", "pitch", "yaw")],
    "RPY": [(n, "float32") for n in ("roll", "pitch", "yaw")],
    "NED": [(n, "float64") for n in ("north", "east", "depth")],
    "DecimalLatLon": [("latitude", "float64"), ("longitude", "float64")],
    "Setpoints": [("header", "std_msgs/Header"), ("setpoints", "float64[]")],
}


@pytest.fixture(scope="module")
def msgs():
    require_ros()
    return load_messages()


def roundtrip(msg):
    buf = io.BytesIO()
    msg.serialize(buf)
    out = type(msg)()
    out.deserialize(buf.getvalue())
    return out


def test_the_cola2_messages_have_cola2s_fields_and_priority_constants(msgs):
    for name, fields in COLA2_FIELDS.items():
        cls = getattr(msgs.cola2, name)
        assert list(zip(cls.__slots__, cls._slot_types, strict=True)) == fields, name
    constants = {"PRIORITY_TELEOPERATION_LOW": 0, "PRIORITY_SAFETY_LOW": 5, "PRIORITY_NORMAL": 10,
                 "PRIORITY_SAFETY": 30, "PRIORITY_TELEOPERATION": 40, "PRIORITY_SAFETY_HIGH": 50,
                 "PRIORITY_TELEOPERATION_HIGH": 60}
    for key, value in constants.items():
        assert getattr(msgs.cola2.GoalDescriptor, key) == value
    assert sorted(constants.values()) == sorted(int(p) for p in Priority)


def test_the_md5_sums_are_the_ones_docs_ros_md_gives_to_compare_with_a_vehicle(msgs):
    text = (ROOT / "docs" / "ros.md").read_text(encoding="utf-8")
    documented = dict(re.findall(r"^((?:cola2|iauv)_msgs/\w+) ([0-9a-f]{32})$", text, flags=re.M))
    assert documented == md5sums()
    # genpy's sum is ROS's: the one a subscriber checks on connecting (std_msgs as the witness).
    assert ros_modules().std_msgs.Header._md5sum == "2176decaecbce78abc3b96ef049fabed"


@pytest.mark.parametrize("kind", list(RequestKind))
def test_a_motion_request_crosses_the_wire_with_its_mask_requester_and_priority(msgs, kind):
    ros = ros_modules()
    req = MotionRequest(kind=kind, values=(1.5, -2.0, 3.25, 0.0, 0.0, -0.5), disable_axis=axes_mask("x", "y",
                        "z", "yaw"), requester="home", priority=Priority.SAFETY, stamp_s=3.0, expiry_s=0.3)
    out = convert.msg_to_request(kind, roundtrip(convert.request_to_msg(ros, msgs, req, 3.0)), 7.0, 0.3)
    assert out.kind is kind and out.requester == "home" and out.priority == Priority.SAFETY
    assert out.disable_axis == req.disable_axis and out.stamp_s == 7.0
    assert np.allclose(out.values, req.values, atol=1e-6)        # float32 angles in RPY
    withdrawn = convert.withdrawal(req)
    assert all(withdrawn.disable_axis) and withdrawn.requester == "home" and withdrawn.kind is kind


def test_a_navigation_estimate_with_the_mapped_panel_crosses_the_wire(msgs):
    ros = ros_modules()
    rng = np.random.default_rng(3)
    A = rng.normal(size=(6, 6))
    lm = LandmarkEstimate(position_m=np.array([4.0, 0.5, 2.0]), rpy_rad=np.array([0.0, 0.0, 0.3]),
                          covariance=A @ A.T, relative_position_covariance=np.diag([1e-4, 2e-4, 3e-4]))
    P = rng.normal(size=(3, 3))
    est = NavigationEstimate(t_s=12.5, position_m=np.array([1.0, -2.0, 3.0]), rpy_rad=np.array([0.01, -0.02,
                             2.5]), velocity_mps=np.array([0.2, 0.0, -0.1]),
                             angular_velocity_radps=np.array([0.0, 0.01, -0.05]), position_covariance=P @ P.T,
                             velocity_covariance=np.eye(3) * 1e-3, landmark=lm)
    nav, cov, lmsg = (roundtrip(m) for m in convert.estimate_to_msgs(ros, msgs, est))
    out = convert.msgs_to_estimate(nav, cov, lmsg)
    assert out.t_s == pytest.approx(12.5, abs=1e-9)
    assert np.array_equal(out.position_m, est.position_m)
    assert np.allclose(out.rpy_rad, est.rpy_rad, atol=1e-6)
    assert np.array_equal(out.position_covariance, est.position_covariance)
    assert np.array_equal(out.landmark.covariance, lm.covariance)
    assert np.array_equal(out.landmark.relative_position_covariance, lm.relative_position_covariance)
    # Without the covariance message of the same stamp: NavSts's variances, no landmark when unmapped.
    lmsg.mapped = False
    bare = convert.msgs_to_estimate(nav, None, lmsg)
    assert np.allclose(np.diag(bare.position_covariance), np.diag(est.position_covariance))
    assert bare.landmark is None


def test_detections_arm_state_and_events_cross_the_wire(msgs):
    ros = ros_modules()
    c, s = math.cos(0.4), math.sin(0.4)
    T = np.array([[c, -s, 0, 0.1], [s, c, 0, -0.2], [0, 0, 1, 1.5], [0, 0, 0, 1.0]])
    det = Detection(kind=DetectionKind.VALVE, t_s=4.2, camera="stereo_left", T_camera_object=T,
                    covariance=np.eye(6) * 1e-4, quality=0.8, extras={"valve_angle_rad": 1.2})
    out = convert.msg_to_detection(roundtrip(convert.detection_to_msg(ros, msgs, det)))
    assert out.kind is DetectionKind.VALVE and out.camera == "stereo_left" and out.extras == det.extras
    assert np.allclose(out.T_camera_object, T, atol=1e-12) and np.array_equal(out.covariance, det.covariance)
    arm = ArmState(t_s=1.0, joint_positions_rad=np.array([0.1, 0.2, 0.3, 0.4]),
                   hall_positions_rad=np.array([0.0, 0.1, 0.2, 0.3]), initialised=True, jaw_closed=False,
                   at_limits=(True, False, False, True))
    back = convert.msg_to_arm_state(roundtrip(convert.arm_state_to_msg(ros, msgs, arm, list("abcd"))))
    assert np.array_equal(back.joint_positions_rad, arm.joint_positions_rad)
    assert back.at_limits == arm.at_limits and back.initialised and not back.jaw_closed
    event = Event(VehicleEvent.FAULT, 9.0, "thrusters failed: surge_port")
    assert convert.msg_to_event(roundtrip(convert.event_to_msg(ros, msgs, event))) == event


def test_the_arms_requests_goal_status_calibration_and_description_cross_the_wire(msgs):
    ros = ros_modules()
    target = np.array([0.5, 0.1, 0.7])
    req = roundtrip(convert.arm_request_to_msg(ros, msgs, 2.0, "Approach valve", "tool", target, 0.25))
    assert (req.requester, req.kind, list(req.values)) == ("Approach valve", "tool", [0.5, 0.1, 0.7])
    assert req.has_jaw_angle and req.jaw_angle == 0.25
    with pytest.raises(ValueError, match="arm request kind"):
        convert.arm_request_to_msg(ros, msgs, 2.0, "x", "wave", np.zeros(4))
    status = ArmGoalStatus("Approach valve", "tool", reached=False, stalled=True, position_error_m=0.004,
                           jaw_error_rad=-0.01)
    back, target, jaw = convert.msg_to_goal_status(roundtrip(convert.goal_status_to_msg(
        ros, msgs, 2.5, status, np.array([0.5, 0.1, 0.7]), None)))
    assert back == status and np.array_equal(target, [0.5, 0.1, 0.7]) and jaw is None
    c, s = math.cos(1.1), math.sin(1.1)
    T = np.array([[1, 0, 0, 0.2], [0, c, -s, -0.1], [0, s, c, 0.35], [0, 0, 0, 1.0]])
    answer = msgs.iauv.CameraCalibration()
    convert.T_to_transform(T, answer.T_base_camera)
    assert np.allclose(convert.transform_to_T(roundtrip(answer).T_base_camera), T, atol=1e-12)
    config = load_arm_config()
    assert convert.text_to_arm_config(convert.arm_config_to_text(config)) == config
    with pytest.raises(ValueError, match="not a valid arm description"):
        convert.text_to_arm_config('{"joints": 3}')


def test_the_raw_devices_readings_and_commands_cross_the_wire(msgs):
    ros = ros_modules()
    dvl = DvlReading(1.25, np.array([0.3, -0.02, 0.01]), 0.003)
    back = convert.msg_to_dvl(roundtrip(convert.dvl_to_msg(ros, dvl)))
    assert back.t_s == pytest.approx(1.25, abs=1e-9) and np.array_equal(back.velocity_mps, dvl.velocity_mps)
    assert back.std_mps == pytest.approx(0.003, rel=1e-12)
    ahrs = AhrsReading(1.3, np.array([0.01, -0.02, 2.9]), np.array([0.001, 0.0, -0.05]), 0.0087)
    back = convert.msg_to_ahrs(roundtrip(convert.ahrs_to_msg(ros, ahrs)))
    assert np.allclose(back.rpy_rad, ahrs.rpy_rad, atol=1e-12)        # through a quaternion
    assert np.array_equal(back.angular_velocity_radps, ahrs.angular_velocity_radps)
    assert back.std_rad == pytest.approx(0.0087, rel=1e-12)
    depth = DepthReading(1.4, 2.75, 0.01)
    assert convert.msg_to_depth(roundtrip(convert.depth_to_msg(ros, msgs, depth))).depth_m == 2.75
    gps = GpsReading(2.0, np.array([3.5, -1.25]), 0.5)
    back = convert.msg_to_gps(roundtrip(convert.gps_to_msg(ros, msgs, gps)))
    assert np.array_equal(back.north_east_m, gps.north_east_m) and back.std_m == 0.5
    reading = JointEncoderReading(3.0, np.array([0.1, -0.2, 0.3, 1.5]))
    enc = roundtrip(convert.encoders_to_msg(ros, msgs, 3.0, reading, list("abcd"), True, 7))
    assert np.array_equal(convert.msg_to_encoders(enc).hall_counts_rad, reading.hall_counts_rad)
    assert enc.jaw_closed and enc.zero_id == 7
    cmd = roundtrip(convert.joint_command_to_msg(ros, 3.0, list("abcd"), np.array([0.1, 0.0, -0.1, 0.6])))
    assert list(cmd.velocity) == [0.1, 0.0, -0.1, 0.6] and list(cmd.name) == list("abcd")
