"""iauv's interface types to ROS messages and back: motion requests, navigation, detections, the arm.

Pure functions over the generated classes (:func:`iauv.ros.messages.load_messages`); the vehicle adapters
and the served stub call them, tests check that each round trip gives back what went in.

Conventions on the wire (``docs/ros.md``):

- cola2's requests carry no expiry: the receiving controller drops a request that is not renewed within its
  own timeout. A request with every axis disabled is how a requester withdraws one kind of request at once
  (cola2 merges per requester; a fully disabled request drives nothing).
- ``NavSts.orientation_rate`` carries the body angular velocity ``[p, q, r]`` the AHRS measures, as the
  stub's filter uses it; ``body_velocity`` the body velocity ``[u, v, w]`` (m/s). Angles on the wire are
  float32 (cola2's ``RPY``): about 1e-7 rad of rounding.
- Detections: ``geometry_msgs/PoseWithCovariance`` holds ``T_camera_object`` and its covariance on
  ``[x, y, z, rx, ry, rz]``, the same layout as :class:`iauv.vehicles.hal.Detection`.
- The arm: one ``iauv_msgs/ArmReq`` carries joint-velocity, tool-point and joint-target requests (so they
  arrive in the order sent); ``iauv_msgs/ArmGoalStatus`` echoes the target it is about; the camera's pose in
  the arm base (eq. 15) is a ``geometry_msgs/Transform``; the arm's description is JSON text (a ROS
  parameter), validated by :class:`iauv.vehicles.arm_kinematics.ArmConfig` on arrival.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from iauv.geometry import Array, R_to_rpy, rpy_to_R
from iauv.vehicles.arm_kinematics import ArmConfig
from iauv.vehicles.hal import (
    AhrsReading,
    ArmGoalStatus,
    ArmState,
    CameraImage,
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
    RequestKind,
    VehicleEvent,
)

# Which cola2 topic carries which kind of request (iauv.ros.topics names).
REQUEST_TOPIC = {RequestKind.POSE: "world_waypoint_req", RequestKind.TWIST: "body_velocity_req",
                 RequestKind.WRENCH: "body_force_req"}
ALL_DISABLED = (True,) * 6


def stamp(ros: Any, t_s: float) -> Any:
    return ros.rospy.Time.from_sec(max(0.0, float(t_s)))


def to_s(ros_time: Any) -> float:
    return float(ros_time.to_sec())


def _quaternion(R: Array) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method)."""
    m = R
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        return ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s)
    if m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        return (0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s)
    if m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        return ((m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s)
    s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
    return ((m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s)


def _rotation(x: float, y: float, z: float, w: float) -> Array:
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


# ---------------------------------------------------------------------------------------------------------
# Motion requests


def request_to_msg(ros: Any, msgs: Any, req: MotionRequest, t_s: float) -> Any:
    """A :class:`MotionRequest` as cola2's WorldWaypointReq, BodyVelocityReq or BodyForceReq."""
    c = msgs.cola2
    v = [float(x) for x in req.values]
    if req.kind is RequestKind.POSE:
        msg = c.WorldWaypointReq()
        msg.altitude_mode = False
        msg.position.north, msg.position.east, msg.position.depth = v[0], v[1], v[2]
        msg.orientation.roll, msg.orientation.pitch, msg.orientation.yaw = v[3], v[4], v[5]
    elif req.kind is RequestKind.TWIST:
        msg = c.BodyVelocityReq()
        lin, ang = msg.twist.linear, msg.twist.angular
        lin.x, lin.y, lin.z, ang.x, ang.y, ang.z = v
    else:
        msg = c.BodyForceReq()
        f, tq = msg.wrench.force, msg.wrench.torque
        f.x, f.y, f.z, tq.x, tq.y, tq.z = v
    msg.header.stamp = stamp(ros, t_s)
    msg.goal.requester = req.requester
    msg.goal.priority = int(req.priority)
    d = msg.disable_axis
    d.x, d.y, d.z, d.roll, d.pitch, d.yaw = (bool(b) for b in req.disable_axis)
    return msg


def msg_to_request(kind: RequestKind, msg: Any, stamp_s: float, expiry_s: float) -> MotionRequest:
    """A cola2 request as a :class:`MotionRequest` stamped ``stamp_s`` (the receiver's time)."""
    if kind is RequestKind.POSE:
        p, o = msg.position, msg.orientation
        values = (p.north, p.east, p.depth, o.roll, o.pitch, o.yaw)
    elif kind is RequestKind.TWIST:
        lin, ang = msg.twist.linear, msg.twist.angular
        values = (lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)
    else:
        f, tq = msg.wrench.force, msg.wrench.torque
        values = (f.x, f.y, f.z, tq.x, tq.y, tq.z)
    d = msg.disable_axis
    return MotionRequest(kind=kind, values=tuple(float(x) for x in values),  # type: ignore[arg-type]
                         disable_axis=(d.x, d.y, d.z, d.roll, d.pitch, d.yaw), requester=msg.goal.requester,
                         priority=int(msg.goal.priority), stamp_s=stamp_s, expiry_s=expiry_s)


def withdrawal(req: MotionRequest) -> MotionRequest:
    """The request that withdraws ``req`` over the wire: same requester and kind, every axis disabled."""
    return MotionRequest(kind=req.kind, values=(0.0,) * 6, disable_axis=ALL_DISABLED, requester=req.requester,
                         priority=req.priority, stamp_s=req.stamp_s, expiry_s=req.expiry_s)


# ---------------------------------------------------------------------------------------------------------
# Navigation


def estimate_to_msgs(ros: Any, msgs: Any, est: NavigationEstimate,
                     forget_id: int = 0) -> tuple[Any, Any, Any]:
    """NavSts, NavCovariance and LandmarkEstimate of one estimate, all stamped ``est.t_s``; ``forget_id`` is
    the last unmapping request applied to the filter that made it."""
    nav = msgs.cola2.NavSts()
    nav.header.stamp = stamp(ros, est.t_s)
    p, rpy, vel, om = est.position_m, est.rpy_rad, est.velocity_mps, est.angular_velocity_radps
    nav.position.north, nav.position.east, nav.position.depth = float(p[0]), float(p[1]), float(p[2])
    nav.body_velocity.x, nav.body_velocity.y, nav.body_velocity.z = (float(x) for x in vel)
    nav.orientation.roll, nav.orientation.pitch, nav.orientation.yaw = (float(x) for x in rpy)
    nav.orientation_rate.roll, nav.orientation_rate.pitch, nav.orientation_rate.yaw = (float(x) for x in om)
    var = np.diag(est.position_covariance)
    nav.position_variance.north, nav.position_variance.east, nav.position_variance.depth = (float(x)
                                                                                          for x in var)
    nav.altitude = -1.0           # no altimeter in the stub: cola2's "invalid altitude"
    cov = msgs.iauv.NavCovariance()
    cov.header.stamp = nav.header.stamp
    cov.position_covariance = [float(x) for x in np.asarray(est.position_covariance).ravel()]
    cov.velocity_covariance = [float(x) for x in np.asarray(est.velocity_covariance).ravel()]
    lm_msg = msgs.iauv.LandmarkEstimate()
    lm_msg.header.stamp = nav.header.stamp
    lm = est.landmark
    lm_msg.mapped = lm is not None
    lm_msg.forget_id = int(forget_id)
    if lm is not None:
        lp, lr = lm.position_m, lm.rpy_rad
        lm_msg.position.north, lm_msg.position.east, lm_msg.position.depth = (float(x) for x in lp)
        lm_msg.roll, lm_msg.pitch, lm_msg.yaw = (float(x) for x in lr)
        lm_msg.covariance = [float(x) for x in np.asarray(lm.covariance).ravel()]
        rel = lm.relative_position_covariance
        lm_msg.has_relative = rel is not None
        lm_msg.relative_position_covariance = ([float(x) for x in np.asarray(rel).ravel()]
                                               if rel is not None else [0.0] * 9)
    else:
        lm_msg.covariance = [0.0] * 36
        lm_msg.relative_position_covariance = [0.0] * 9
    return nav, cov, lm_msg


def msgs_to_estimate(nav: Any, cov: Any | None, landmark: Any | None) -> NavigationEstimate:
    """A :class:`NavigationEstimate` from a NavSts, with the full covariances where the NavCovariance of the
    same stamp arrived (else the NavSts variances on the diagonal and no velocity covariance) and the panel
    where the LandmarkEstimate says it is mapped."""
    t_s = to_s(nav.header.stamp)
    p, o, r, b = nav.position, nav.orientation, nav.orientation_rate, nav.body_velocity
    if cov is not None and cov.header.stamp == nav.header.stamp:
        pcov = np.array(cov.position_covariance, dtype=float).reshape(3, 3)
        vcov = np.array(cov.velocity_covariance, dtype=float).reshape(3, 3)
    else:
        v = nav.position_variance
        pcov = np.diag([v.north, v.east, v.depth]).astype(float)
        vcov = np.zeros((3, 3))
    lm = None
    if landmark is not None and landmark.mapped:
        lp = landmark.position
        rel = (np.array(landmark.relative_position_covariance, dtype=float).reshape(3, 3)
               if landmark.has_relative else None)
        lm = LandmarkEstimate(position_m=np.array([lp.north, lp.east, lp.depth], dtype=float),
                              rpy_rad=np.array([landmark.roll, landmark.pitch, landmark.yaw], dtype=float),
                              covariance=np.array(landmark.covariance, dtype=float).reshape(6, 6),
                              relative_position_covariance=rel)
    return NavigationEstimate(t_s=t_s, position_m=np.array([p.north, p.east, p.depth], dtype=float),
                              rpy_rad=np.array([o.roll, o.pitch, o.yaw], dtype=float),
                              velocity_mps=np.array([b.x, b.y, b.z], dtype=float),
                              angular_velocity_radps=np.array([r.roll, r.pitch, r.yaw], dtype=float),
                              position_covariance=pcov, velocity_covariance=vcov, landmark=lm)


# ---------------------------------------------------------------------------------------------------------
# Detections, the arm, events


def detection_to_msg(ros: Any, msgs: Any, det: Detection) -> Any:
    msg = msgs.iauv.Detection()
    msg.header.stamp = stamp(ros, det.t_s)
    msg.header.frame_id = det.camera
    msg.kind = det.kind.value
    T = np.asarray(det.T_camera_object, dtype=float)
    pos, q = msg.pose.pose.position, msg.pose.pose.orientation
    pos.x, pos.y, pos.z = float(T[0, 3]), float(T[1, 3]), float(T[2, 3])
    q.x, q.y, q.z, q.w = _quaternion(T[:3, :3])
    msg.has_covariance = det.covariance is not None
    msg.pose.covariance = ([float(x) for x in np.asarray(det.covariance).ravel()]
                           if det.covariance is not None else [0.0] * 36)
    msg.quality = float(det.quality)
    msg.extra_keys = list(det.extras)
    msg.extra_values = [float(v) for v in det.extras.values()]
    return msg


def msg_to_detection(msg: Any) -> Detection:
    pos, q = msg.pose.pose.position, msg.pose.pose.orientation
    T = np.eye(4)
    T[:3, :3] = _rotation(q.x, q.y, q.z, q.w)
    T[:3, 3] = (pos.x, pos.y, pos.z)
    cov = np.array(msg.pose.covariance, dtype=float).reshape(6, 6) if msg.has_covariance else None
    return Detection(kind=DetectionKind(msg.kind), t_s=to_s(msg.header.stamp), camera=msg.header.frame_id,
                     T_camera_object=T, covariance=cov, quality=float(msg.quality),
                     extras={k: float(v) for k, v in zip(msg.extra_keys, msg.extra_values, strict=True)})


def arm_state_to_msg(ros: Any, msgs: Any, state: ArmState, joint_names: list[str], zero_id: int = 0) -> Any:
    msg = msgs.iauv.ArmState()
    msg.zero_id = int(zero_id)
    msg.header.stamp = stamp(ros, state.t_s)
    msg.joint_names = list(joint_names)
    msg.joint_positions = [float(x) for x in state.joint_positions_rad]
    msg.hall_positions = [float(x) for x in state.hall_positions_rad]
    msg.initialised = bool(state.initialised)
    msg.jaw_closed = bool(state.jaw_closed)
    msg.at_limits = [bool(b) for b in state.at_limits]
    return msg


def msg_to_arm_state(msg: Any) -> ArmState:
    return ArmState(t_s=to_s(msg.header.stamp),
                    joint_positions_rad=np.array(msg.joint_positions, dtype=float),
                    hall_positions_rad=np.array(msg.hall_positions, dtype=float),
                    initialised=bool(msg.initialised), jaw_closed=bool(msg.jaw_closed),
                    at_limits=tuple(bool(b) for b in msg.at_limits))


def event_to_msg(ros: Any, msgs: Any, event: Event) -> Any:
    msg = msgs.iauv.VehicleEvent()
    msg.header.stamp = stamp(ros, event.t_s)
    msg.kind = event.kind.value
    msg.detail = event.detail
    return msg


def msg_to_event(msg: Any) -> Event:
    return Event(kind=VehicleEvent(msg.kind), t_s=to_s(msg.header.stamp), detail=msg.detail)


# ---------------------------------------------------------------------------------------------------------
# The arm's goals, calibration and description

ARM_REQUEST_KINDS = ("velocities", "tool", "joints")


def arm_request_to_msg(ros: Any, msgs: Any, t_s: float, requester: str, kind: str, values: Array,
                       jaw_angle_rad: float | None = None) -> Any:
    """An arm request (``kind``: ``velocities``, ``tool`` or ``joints``) as an ``iauv_msgs/ArmReq``."""
    if kind not in ARM_REQUEST_KINDS:
        raise ValueError(f"arm request kind must be one of {ARM_REQUEST_KINDS}, got '{kind}'")
    msg = msgs.iauv.ArmReq()
    msg.header.stamp = stamp(ros, t_s)
    msg.requester = requester
    msg.kind = kind
    msg.values = [float(x) for x in np.asarray(values, dtype=float).ravel()]
    msg.has_jaw_angle = jaw_angle_rad is not None
    msg.jaw_angle = float(jaw_angle_rad) if jaw_angle_rad is not None else 0.0
    return msg


def goal_status_to_msg(ros: Any, msgs: Any, t_s: float, status: ArmGoalStatus, target: Array,
                       jaw_angle_rad: float | None) -> Any:
    msg = msgs.iauv.ArmGoalStatus()
    msg.header.stamp = stamp(ros, t_s)
    msg.requester = status.requester
    msg.kind = status.kind
    msg.target = [float(x) for x in np.asarray(target, dtype=float).ravel()]
    msg.has_jaw_angle = jaw_angle_rad is not None
    msg.jaw_angle = float(jaw_angle_rad) if jaw_angle_rad is not None else 0.0
    msg.reached = bool(status.reached)
    msg.stalled = bool(status.stalled)
    msg.position_error = float(status.position_error_m)
    msg.jaw_error = float(status.jaw_error_rad)
    return msg


def msg_to_goal_status(msg: Any) -> tuple[ArmGoalStatus, Array, float | None]:
    """The status, and the target and jaw angle it is about."""
    status = ArmGoalStatus(requester=msg.requester, kind=msg.kind, reached=bool(msg.reached),
                           stalled=bool(msg.stalled), position_error_m=float(msg.position_error),
                           jaw_error_rad=float(msg.jaw_error))
    return status, np.array(msg.target, dtype=float), (float(msg.jaw_angle) if msg.has_jaw_angle else None)


def T_to_transform(T: Array, out: Any) -> Any:
    """A 4 x 4 transform into a ``geometry_msgs/Transform`` (``out``, returned)."""
    T = np.asarray(T, dtype=float)
    out.translation.x, out.translation.y, out.translation.z = (float(x) for x in T[:3, 3])
    q = out.rotation
    q.x, q.y, q.z, q.w = _quaternion(T[:3, :3])
    return out


def transform_to_T(tf: Any) -> Array:
    T = np.eye(4)
    q = tf.rotation
    T[:3, :3] = _rotation(q.x, q.y, q.z, q.w)
    T[:3, 3] = (tf.translation.x, tf.translation.y, tf.translation.z)
    return T


def arm_config_to_text(config: ArmConfig) -> str:
    return json.dumps(config.model_dump(mode="json"))


def text_to_arm_config(text: str) -> ArmConfig:
    """The arm's description from the vehicle's parameter; ValueError when it is not a valid one."""
    try:
        return ArmConfig.model_validate(json.loads(text))
    except (ValueError, TypeError) as exc:      # JSONDecodeError and pydantic's ValidationError
        raise ValueError(f"not a valid arm description: {str(exc).splitlines()[0]}") from None


# ---------------------------------------------------------------------------------------------------------
# Raw devices (``--ros-mode devices``): the sensors' readings and the actuators' commands

def dvl_to_msg(ros: Any, reading: DvlReading) -> Any:
    """A DVL reading as ``geometry_msgs/TwistWithCovarianceStamped``: the body velocity ``[u, v, w]`` in
    ``twist.linear`` (x forward, y starboard, z down), its noise variance on the linear diagonal."""
    msg = ros.geometry_msgs.TwistWithCovarianceStamped()
    msg.header.stamp = stamp(ros, reading.t_s)
    msg.header.frame_id = "dvl"
    lin = msg.twist.twist.linear
    lin.x, lin.y, lin.z = (float(x) for x in reading.velocity_mps)
    cov = [0.0] * 36
    cov[0] = cov[7] = cov[14] = float(reading.std_mps) ** 2
    msg.twist.covariance = cov
    return msg


def msg_to_dvl(msg: Any) -> DvlReading:
    lin = msg.twist.twist.linear
    return DvlReading(t_s=to_s(msg.header.stamp), velocity_mps=np.array([lin.x, lin.y, lin.z], dtype=float),
                      std_mps=math.sqrt(max(0.0, float(msg.twist.covariance[0]))))


def ahrs_to_msg(ros: Any, reading: AhrsReading) -> Any:
    """An AHRS reading as ``sensor_msgs/Imu``: the attitude (roll, pitch, yaw of the body in NED, ZYX) as a
    quaternion, the body angular velocity ``[p, q, r]``, the attitude's noise variance on the orientation
    diagonal; no linear acceleration (``linear_acceleration_covariance[0] = -1``, ROS's "not given")."""
    msg = ros.sensor_msgs.Imu()
    msg.header.stamp = stamp(ros, reading.t_s)
    msg.header.frame_id = "ahrs"
    q = msg.orientation
    q.x, q.y, q.z, q.w = _quaternion(rpy_to_R(reading.rpy_rad))
    w = msg.angular_velocity
    w.x, w.y, w.z = (float(x) for x in reading.angular_velocity_radps)
    var = float(reading.std_rad) ** 2
    msg.orientation_covariance = [var, 0.0, 0.0, 0.0, var, 0.0, 0.0, 0.0, var]
    msg.linear_acceleration_covariance = [-1.0] + [0.0] * 8
    return msg


def msg_to_ahrs(msg: Any) -> AhrsReading:
    q, w = msg.orientation, msg.angular_velocity
    return AhrsReading(t_s=to_s(msg.header.stamp), rpy_rad=R_to_rpy(_rotation(q.x, q.y, q.z, q.w)),
                       angular_velocity_radps=np.array([w.x, w.y, w.z], dtype=float),
                       std_rad=math.sqrt(max(0.0, float(msg.orientation_covariance[0]))))


def depth_to_msg(ros: Any, msgs: Any, reading: DepthReading) -> Any:
    msg = msgs.iauv.Depth()
    msg.header.stamp = stamp(ros, reading.t_s)
    msg.depth = float(reading.depth_m)
    msg.variance = float(reading.std_m) ** 2
    return msg


def msg_to_depth(msg: Any) -> DepthReading:
    return DepthReading(t_s=to_s(msg.header.stamp), depth_m=float(msg.depth),
                        std_m=math.sqrt(max(0.0, float(msg.variance))))


def fix_to_msg(ros: Any, msgs: Any, t_s: float, position_m: Array, std_m: float) -> Any:
    """A position fix (a GPS fix: north, east, depth 0; or the initial acoustic fix) as PositionFix."""
    msg = msgs.iauv.PositionFix()
    msg.header.stamp = stamp(ros, t_s)
    p = [float(x) for x in np.asarray(position_m, dtype=float).ravel()] + [0.0]
    msg.north, msg.east, msg.depth = p[0], p[1], p[2]
    msg.std = float(std_m)
    return msg


def gps_to_msg(ros: Any, msgs: Any, reading: GpsReading) -> Any:
    return fix_to_msg(ros, msgs, reading.t_s, reading.north_east_m, reading.std_m)


def msg_to_gps(msg: Any) -> GpsReading:
    return GpsReading(t_s=to_s(msg.header.stamp), north_east_m=np.array([msg.north, msg.east], dtype=float),
                      std_m=float(msg.std))


def encoders_to_msg(ros: Any, msgs: Any, t_s: float, reading: JointEncoderReading, names: list[str],
                    jaw_closed: bool, zero_id: int) -> Any:
    msg = msgs.iauv.JointEncoders()
    msg.header.stamp = stamp(ros, t_s)
    msg.names = list(names)
    msg.hall_counts = [float(x) for x in reading.hall_counts_rad]
    msg.jaw_closed = bool(jaw_closed)
    msg.zero_id = int(zero_id)
    return msg


def msg_to_encoders(msg: Any) -> JointEncoderReading:
    return JointEncoderReading(t_s=to_s(msg.header.stamp), hall_counts_rad=np.array(msg.hall_counts,
                                                                                    dtype=float))


def joint_command_to_msg(ros: Any, t_s: float, names: list[str], qdot_radps: Array) -> Any:
    """Joint velocities for the arm's drivers as ``sensor_msgs/JointState`` (``velocity``; no positions)."""
    msg = ros.sensor_msgs.JointState()
    msg.header.stamp = stamp(ros, t_s)
    msg.name = list(names)
    msg.velocity = [float(x) for x in np.asarray(qdot_radps, dtype=float)]
    return msg


def setpoints_to_msg(ros: Any, msgs: Any, t_s: float, setpoints: Array) -> Any:
    msg = msgs.cola2.Setpoints()
    msg.header.stamp = stamp(ros, t_s)
    msg.setpoints = [float(x) for x in np.asarray(setpoints, dtype=float)]
    return msg


# -- camera images (devices mode, --perception images) ---------------------------------------------------

def image_to_msg(ros: Any, image: CameraImage) -> Any:
    """A camera image as ``sensor_msgs/Image``: ``bgr8`` for colour, ``mono8`` for grey, header.frame_id the
    camera's name, stamped with the frame's time."""
    a = np.ascontiguousarray(image.image, dtype=np.uint8)
    msg = ros.sensor_msgs.Image()
    msg.header.stamp = stamp(ros, image.t_s)
    msg.header.frame_id = image.camera
    msg.height, msg.width = int(a.shape[0]), int(a.shape[1])
    msg.encoding = "bgr8" if a.ndim == 3 else "mono8"
    msg.is_bigendian = 0
    msg.step = int(a.strides[0])
    msg.data = a.tobytes()
    return msg


def msg_to_image(msg: Any) -> CameraImage:
    """``sensor_msgs/Image`` (``bgr8`` or ``mono8``) back to a camera image; ValueError on any other
    encoding or on a size that does not match its data."""
    channels = {"bgr8": 3, "mono8": 1}.get(msg.encoding)
    if channels is None:
        raise ValueError(f"camera image encoding '{msg.encoding}': expected bgr8 or mono8")
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    data = np.frombuffer(msg.data, dtype=np.uint8)
    if step < w * channels or data.size != h * step:
        raise ValueError(f"camera image of {h} x {w} with step {step}: {data.size} bytes of data")
    rows = data.reshape(h, step)[:, :w * channels]
    image = rows.reshape(h, w, channels) if channels == 3 else rows.reshape(h, w)
    return CameraImage(t_s=to_s(msg.header.stamp), camera=str(msg.header.frame_id), image=image.copy())


def camera_info_to_msg(ros: Any, camera: str, intrinsics: Any) -> Any:
    """``sensor_msgs/CameraInfo`` of a rectified pinhole camera (plumb_bob, zero distortion)."""
    msg = ros.sensor_msgs.CameraInfo()
    msg.header.frame_id = camera
    msg.height, msg.width = int(intrinsics.height), int(intrinsics.width)
    msg.distortion_model = "plumb_bob"
    msg.D = [float(v) for v in np.asarray(intrinsics.dist, dtype=float).reshape(-1)]
    K = np.asarray(intrinsics.K, dtype=float)
    msg.K = [float(v) for v in K.reshape(9)]
    msg.R = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    msg.P = [float(K[0, 0]), 0.0, float(K[0, 2]), 0.0, 0.0, float(K[1, 1]), float(K[1, 2]), 0.0,
             0.0, 0.0, 1.0, 0.0]
    return msg
