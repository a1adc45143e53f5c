"""The behaviour-side :class:`iauv.vehicles.hal.Vehicle` over cola2's navigator and controller
(``iauv run MISSION --vehicle ros --ros-mode cola2``).

What behaviours call, and what goes over the wire (topic names: :mod:`iauv.ros.topics`, ``docs/ros.md``):

- ``navigation.estimate()``: the latest ``nav_sts``, with the full covariances of ``iauv/navigation/
  covariance`` and the mapped panel of ``iauv/navigation/landmark``; ``navigation.forget_panel()`` asks
  on ``iauv/navigation/forget_landmark`` and waits for its id in ``iauv/navigation/landmark`` (refused,
  ``NotImplementedError``, where nothing listens: cola2's navigator alone has no panel to unmap).
- ``motion.request(req)``: published at once on ``world_waypoint_req`` / ``body_velocity_req`` /
  ``body_force_req`` with its disable-axis mask, requester and priority. cola2's messages carry no expiry:
  the controller drops a request that is not renewed within its timeout (:data:`WIRE_EXPIRY_S`). So a
  request whose own ``expiry_s`` is longer is renewed by :meth:`Cola2Vehicle.renew` on every tick until
  less than the wire timeout of it remains; a request a behaviour renews every tick is sent once per tick.
  Either way it lapses at the vehicle when the executive stops sending, whatever stopped it.
- ``motion.cancel(requester)``: the requester's requests withdrawn at once with fully disabled requests.
- ``perception``: detections from ``iauv/perception/detections``; ``enable()`` publishes the set of needed
  detectors (latched) on ``iauv/perception/enabled``.
- ``arm``: state from ``iauv/arm/state``; joint-velocity, tool-point and joint-target requests on
  ``iauv/arm/req`` (one topic, so they are applied in order), their progress from ``iauv/arm/goal_status``;
  the jaw and the initialisation on ``iauv/arm/*``; ``config()`` from the ROS parameter
  ``iauv/arm/config``; ``camera_calibration()`` from the latched ``iauv/arm/camera_calibration``, and
  ``calibrate_camera()`` asks on ``iauv/arm/calibrate_camera`` and waits for the answer there.
- ``docked()`` and ``events()``: ``iauv/docked`` and ``iauv/events``.
- ``clock``: ROS time (:class:`iauv.ros.clock.RosClock`); the runner's ``simulation`` is a
  :class:`RosTime`, whose ``advance()`` renews the requests and waits for the next tick.

At the end of a run the runner calls :meth:`safe_stop` (every request withdrawn: zero thrust) and on a
failure with ``on_failure: surface`` :meth:`surface` (an ascent at safety priority, renewed until the
vehicle is near the surface or :data:`SURFACE_TIMEOUT_S` has passed).
"""

from __future__ import annotations

import os
import threading
import time
from collections import deque
from typing import Any

import numpy as np

from iauv.errors import CommandLineError
from iauv.geometry import Array
from iauv.ros import convert, topics
from iauv.ros.clock import RosClock
from iauv.ros.messages import load_messages, require_ros
from iauv.vehicles.arm_kinematics import ArmConfig
from iauv.vehicles.hal import (
    ArmGoalStatus,
    ArmState,
    Detection,
    DetectionKind,
    Event,
    MotionRequest,
    NavigationEstimate,
    Priority,
    RequestKind,
    axes_mask,
)

WIRE_EXPIRY_S = 0.3        # cola2's request timeout: about three control periods at 10 Hz (hal.MotionRequest)
SURFACE_TWIST_MPS = -0.3   # the ascent the vehicle stack requests on surface() (stack/vehicle.py)
SURFACE_TIMEOUT_S = 60.0   # as long as the stub's ascent request lasts
SURFACE_DEPTH_M = 0.5      # this project's choice: near enough the surface to stop renewing the ascent
CONNECT_TIMEOUT_S = 15.0   # wall time to wait for the first navigation and arm state
CALIBRATION_TIMEOUT_S = 10.0   # wall time to wait for the vehicle's answer to a calibration request
ARM_ZERO_TIMEOUT_S = 10.0      # wall time to wait for the vehicle to apply the arm's initialisation
FORGET_TIMEOUT_S = 10.0        # wall time to wait for the vehicle's navigator to unmap the panel


class _Navigation:
    def __init__(self, v: Cola2Vehicle) -> None:
        self._v = v

    def estimate(self) -> NavigationEstimate:
        return self._v._estimate()

    def forget_panel(self) -> None:
        self._v._forget_landmark()


class _Perception:
    def __init__(self, v: Cola2Vehicle) -> None:
        self._v = v

    def latest(self, kind: DetectionKind) -> Detection | None:
        with self._v._lock:
            return self._v._detections.get(kind)

    def enable(self, kind: DetectionKind, enabled: bool) -> None:
        v = self._v
        before = set(v._enabled)
        if enabled:
            v._enabled.add(kind)
        else:
            v._enabled.discard(kind)
        if v._enabled != before:
            v._publish_enabled()

    def enabled(self, kind: DetectionKind) -> bool:
        return kind in self._v._enabled


class _Motion:
    def __init__(self, v: Cola2Vehicle) -> None:
        self._v = v

    def request(self, request: MotionRequest) -> None:
        v = self._v
        v._requests[(request.requester, request.kind)] = request
        v._send(request)

    def cancel(self, requester: str) -> None:
        v = self._v
        for key in [k for k in v._requests if k[0] == requester]:
            v._send(convert.withdrawal(v._requests.pop(key)))

    def active_requests(self) -> list[MotionRequest]:
        now = self._v.clock.now_s()
        return [r for r in self._v._requests.values() if r.active(now)]


class _Arm:
    """The arm over ``iauv/arm/*``. Every request goes out on one topic (``iauv/arm/req``), so the vehicle
    applies them in the order they were sent; ``goal_status`` answers from the vehicle's latest status only
    when it is about the target this executive sent last (else None: not yet known, as before the first
    control update)."""

    def __init__(self, v: Cola2Vehicle) -> None:
        self._v = v
        self._last: tuple[str, str, Array, float | None] | None = None  # requester, kind, target, jaw

    def state(self) -> ArmState:
        with self._v._lock:
            state = self._v._arm_state
        assert state is not None      # waited for in the constructor
        return state

    def _send(self, requester: str, kind: str, values: Array, jaw_angle_rad: float | None = None) -> None:
        v = self._v
        values = np.asarray(values, dtype=float).ravel().copy()
        v._pub_arm.publish(convert.arm_request_to_msg(v.ros, v.msgs, v.clock.now_s(), requester, kind,
                                                      values, jaw_angle_rad))
        self._last = (requester, kind, values, jaw_angle_rad)

    def request_joint_velocities(self, qdot_radps: Array, requester: str) -> None:
        self._send(requester, "velocities", qdot_radps)

    def request_tool(self, target_base_m: Array, requester: str, jaw_angle_rad: float | None = None) -> None:
        self._send(requester, "tool", np.asarray(target_base_m, dtype=float).reshape(3),
                   None if jaw_angle_rad is None else float(jaw_angle_rad))

    def request_joints(self, q_rad: Array, requester: str) -> None:
        self._send(requester, "joints", q_rad)

    def goal_status(self, requester: str) -> ArmGoalStatus | None:
        last = self._last
        if last is None or last[0] != requester or last[1] == "velocities":
            return None
        with self._v._lock:
            msg = self._v._goal_status
        if msg is None:
            return None
        status, target, jaw = convert.msg_to_goal_status(msg)
        if (status.requester, status.kind) != last[:2] or jaw != last[3] or not np.array_equal(target,
                                                                                               last[2]):
            return None
        return status

    def set_jaw(self, closed: bool) -> None:
        self._v._pub_jaw.publish(self._v.ros.std_msgs.Bool(data=bool(closed)))

    def set_zero(self) -> None:
        """Ask for the initialisation and wait until the vehicle's arm state shows it applied (so the next
        ``state()`` is of the initialised arm); RuntimeError when that does not come within
        :data:`ARM_ZERO_TIMEOUT_S` of wall time."""
        self._v._set_zero()

    def config(self) -> ArmConfig:
        return self._v._arm_config

    def camera_calibration(self) -> Array:
        with self._v._lock:
            return self._v._T_base_camera

    def calibrate_camera(self, since_s: float) -> Array:
        """Ask the vehicle for eq. (12) and wait for its answer (RuntimeError when it refuses, or when none
        comes within :data:`CALIBRATION_TIMEOUT_S` of wall time)."""
        return self._v._calibrate(since_s)


class Cola2Vehicle:
    """A vehicle running cola2 (or the stub served in cola2 mode), seen from the executive."""

    def __init__(self, namespace: str = "", *, connect_timeout_s: float = CONNECT_TIMEOUT_S,
                 node_name: str = "iauv_executive") -> None:
        self.ros = ros = require_ros()
        self.msgs = msgs = load_messages()
        self.namespace = namespace
        rospy = ros.rospy
        master_uri = _check_master(ros)
        rospy.init_node(node_name, anonymous=True, disable_signals=True)
        self._lock = threading.Lock()
        self._nav: Any = None
        self._nav_cov: Any = None
        self._landmark: Any = None
        self._estimate_cache: tuple[Any, Any, Any, NavigationEstimate] | None = None
        self._detections: dict[DetectionKind, Detection] = {}
        self._arm_state: ArmState | None = None
        self._arm_zero_id = 0
        self._goal_status: Any = None
        self._T_base_camera: Array | None = None
        self._calibration_answers: dict[int, Any] = {}
        self._answered = threading.Condition(self._lock)   # an answer arrived: calibration, zero, unmapping
        self._docked = False
        self._events: deque[Event] = deque()
        self._enabled: set[DetectionKind] = {DetectionKind.PANEL}
        self._requests: dict[tuple[str, RequestKind], MotionRequest] = {}
        self._sent_at: dict[tuple[str, RequestKind], float] = {}

        def name(topic: topics.Topic) -> str:
            return topic.resolve(namespace)

        c, i, std = msgs.cola2, msgs.iauv, ros.std_msgs
        pub = rospy.Publisher
        self._pubs = {
            RequestKind.POSE: pub(name(topics.WORLD_WAYPOINT_REQ), c.WorldWaypointReq, queue_size=10),
            RequestKind.TWIST: pub(name(topics.BODY_VELOCITY_REQ), c.BodyVelocityReq, queue_size=10),
            RequestKind.WRENCH: pub(name(topics.BODY_FORCE_REQ), c.BodyForceReq, queue_size=10),
        }
        self._pub_enabled = rospy.Publisher(name(topics.DETECTORS_ENABLED), i.DetectorsEnabled, queue_size=1,
                                            latch=True)
        self._pub_arm = rospy.Publisher(name(topics.ARM_REQ), i.ArmReq, queue_size=10)
        self._pub_calibrate = rospy.Publisher(name(topics.ARM_CALIBRATE), i.CameraCalibrationReq,
                                              queue_size=10)
        self._pub_jaw = rospy.Publisher(name(topics.ARM_JAW), std.Bool, queue_size=10)
        self._pub_zero = rospy.Publisher(name(topics.ARM_SET_ZERO), std.UInt32, queue_size=10)
        self._pub_forget = rospy.Publisher(name(topics.FORGET_LANDMARK), std.UInt32, queue_size=10)
        self._subs = [
            rospy.Subscriber(name(topics.NAV_STS), c.NavSts, self._on_nav, queue_size=10),
            rospy.Subscriber(name(topics.NAV_COVARIANCE), i.NavCovariance, self._on_nav_cov, queue_size=10),
            rospy.Subscriber(name(topics.LANDMARK), i.LandmarkEstimate, self._on_landmark, queue_size=10),
            rospy.Subscriber(name(topics.DETECTIONS), i.Detection, self._on_detection, queue_size=50),
            rospy.Subscriber(name(topics.ARM_STATE), i.ArmState, self._on_arm, queue_size=10),
            rospy.Subscriber(name(topics.ARM_GOAL_STATUS), i.ArmGoalStatus, self._on_goal_status,
                             queue_size=10),
            rospy.Subscriber(name(topics.ARM_CAMERA_CALIBRATION), i.CameraCalibration, self._on_calibration,
                             queue_size=10),
            rospy.Subscriber(name(topics.DOCKED), std.Bool, self._on_docked, queue_size=10),
            rospy.Subscriber(name(topics.EVENTS), i.VehicleEvent, self._on_event, queue_size=50),
        ]
        self.navigation = _Navigation(self)
        self.perception = _Perception(self)
        self.motion = _Motion(self)
        self.arm = _Arm(self)
        self._wait_connected(connect_timeout_s, master_uri)
        self._arm_config = self._read_arm_config(topics.resolve(topics.ARM_CONFIG_PARAM, namespace))
        # Read use_sim_time once the vehicle is there: a simulator sets it before it publishes.
        self.clock = RosClock(ros)
        self._publish_enabled()     # announces the executive: the served stub starts its clock on it

    # -- callbacks (rospy's threads) ------------------------------------------------------------------
    def _on_nav(self, msg: Any) -> None:
        with self._lock:
            self._nav = msg

    def _on_nav_cov(self, msg: Any) -> None:
        with self._lock:
            self._nav_cov = msg

    def _on_landmark(self, msg: Any) -> None:
        with self._lock:
            self._landmark = msg
            self._answered.notify_all()

    def _on_detection(self, msg: Any) -> None:
        det = convert.msg_to_detection(msg)
        with self._lock:
            self._detections[det.kind] = det

    def _on_arm(self, msg: Any) -> None:
        state = convert.msg_to_arm_state(msg)
        with self._lock:
            self._arm_state = state
            self._arm_zero_id = int(msg.zero_id)
            self._answered.notify_all()

    def _set_zero(self) -> None:
        zero_id = _request_id()
        self._pub_zero.publish(self.ros.std_msgs.UInt32(data=zero_id))
        deadline = time.monotonic() + ARM_ZERO_TIMEOUT_S
        with self._answered:
            while self._arm_zero_id != zero_id:
                left_s = deadline - time.monotonic()
                if left_s <= 0:
                    raise RuntimeError(f"the vehicle did not apply the arm's initialisation within "
                                       f"{ARM_ZERO_TIMEOUT_S:g} s")
                self._answered.wait(timeout=left_s)

    def _forget_landmark(self) -> None:
        """Ask the navigator to unmap the panel, and wait (at most FORGET_TIMEOUT_S of wall time) until
        ``iauv/navigation/landmark`` shows the request's id: the next estimate is of the unmapped filter, as
        in process. A vehicle whose navigator does not listen (cola2's own has no panel to unmap) refuses."""
        if self._pub_forget.get_num_connections() == 0:
            raise NotImplementedError(
                f"the vehicle's navigator offers no way to unmap the panel (nothing subscribes to "
                f"{topics.FORGET_LANDMARK.resolve(self.namespace)}: cola2's navigator alone does not)")
        forget_id = _request_id()
        self._pub_forget.publish(self.ros.std_msgs.UInt32(data=forget_id))
        deadline = time.monotonic() + FORGET_TIMEOUT_S
        with self._answered:
            while self._landmark is None or int(self._landmark.forget_id) != forget_id:
                left_s = deadline - time.monotonic()
                if left_s <= 0:
                    raise RuntimeError(f"the vehicle did not unmap the panel within {FORGET_TIMEOUT_S:g} s")
                self._answered.wait(timeout=left_s)

    def _on_goal_status(self, msg: Any) -> None:
        with self._lock:
            self._goal_status = msg

    def _on_calibration(self, msg: Any) -> None:
        with self._lock:
            if msg.ok:
                self._T_base_camera = convert.transform_to_T(msg.T_base_camera)
            if msg.request_id:
                self._calibration_answers[int(msg.request_id)] = msg
            self._answered.notify_all()

    def _calibrate(self, since_s: float) -> Array:
        request_id = _request_id()
        msg = self.msgs.iauv.CameraCalibrationReq()
        msg.header.stamp = convert.stamp(self.ros, self.clock.now_s())
        msg.id = request_id
        msg.since = convert.stamp(self.ros, since_s)
        self._pub_calibrate.publish(msg)
        deadline = time.monotonic() + CALIBRATION_TIMEOUT_S
        with self._answered:
            while request_id not in self._calibration_answers:
                left_s = deadline - time.monotonic()
                if left_s <= 0:
                    raise RuntimeError(f"no answer from the vehicle to the calibration request within "
                                       f"{CALIBRATION_TIMEOUT_S:g} s")
                self._answered.wait(timeout=left_s)
            answer = self._calibration_answers.pop(request_id)
        if not answer.ok:
            raise RuntimeError(answer.error)
        return convert.transform_to_T(answer.T_base_camera)

    def _read_arm_config(self, param: str) -> ArmConfig:
        rospy = self.ros.rospy
        try:
            text = rospy.get_param(param)
        except KeyError:
            raise CommandLineError(f"--vehicle ros: the vehicle sets no arm description (ROS parameter "
                                   f"{param})") from None
        try:
            return convert.text_to_arm_config(str(text))
        except ValueError as exc:
            raise CommandLineError(f"--vehicle ros: ROS parameter {param}: {exc}") from None

    def _on_docked(self, msg: Any) -> None:
        self._docked = bool(msg.data)

    def _on_event(self, msg: Any) -> None:
        self._events.append(convert.msg_to_event(msg))

    def _wait_connected(self, timeout_s: float, master_uri: str) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                if (self._nav is not None and self._arm_state is not None
                        and self._T_base_camera is not None):
                    return
            time.sleep(0.02)
        missing, topic = (("navigation", topics.NAV_STS) if self._nav is None else
                          ("arm state", topics.ARM_STATE) if self._arm_state is None else
                          ("camera calibration", topics.ARM_CAMERA_CALIBRATION))
        where = topic.resolve(self.namespace)
        raise CommandLineError(f"--vehicle ros: no {missing} on {where} within {timeout_s:g} s from the ROS "
                               f"master at {master_uri}; is the vehicle (or `iauv sim --ros`) running, "
                               f"under that namespace (--ros-namespace)?")

    # -- the behaviour side ---------------------------------------------------------------------------
    def _estimate(self) -> NavigationEstimate:
        with self._lock:
            nav, cov, lm = self._nav, self._nav_cov, self._landmark
        cached = self._estimate_cache
        if cached is not None and cached[0] is nav and cached[1] is cov and cached[2] is lm:
            return cached[3]
        est = convert.msgs_to_estimate(nav, cov, lm)
        self._estimate_cache = (nav, cov, lm, est)
        return est

    def _send(self, req: MotionRequest) -> None:
        now = self.clock.now_s()
        self._pubs[req.kind].publish(convert.request_to_msg(self.ros, self.msgs, req, now))
        self._sent_at[(req.requester, req.kind)] = now

    def _publish_enabled(self) -> None:
        msg = self.msgs.iauv.DetectorsEnabled()
        msg.header.stamp = convert.stamp(self.ros, self.clock.now_s())
        msg.kinds = sorted(k.value for k in self._enabled)
        self._pub_enabled.publish(msg)

    def events(self) -> list[Event]:
        out = []
        while self._events:
            out.append(self._events.popleft())
        return out

    def docked(self) -> bool:
        return self._docked

    # -- the runner's side ----------------------------------------------------------------------------
    def now_s(self) -> float:
        return self.clock.now_s()

    def renew(self, dt_s: float) -> None:
        """Renew the requests that must outlive the wire timeout (once per tick of ``dt_s``)."""
        now = self.clock.now_s()
        for key, req in list(self._requests.items()):
            remaining_s = req.stamp_s + req.expiry_s - now
            if remaining_s <= 0:
                del self._requests[key]
            elif remaining_s > WIRE_EXPIRY_S and now - self._sent_at.get(key, -1e9) >= 0.5 * dt_s:
                self._send(req)

    def safe_stop(self) -> None:
        """Withdraw every request (zero thrust at once, not after the timeout) and still the arm."""
        for req in list(self._requests.values()):
            self._send(convert.withdrawal(req))
        self._requests.clear()
        self.arm.request_joint_velocities(np.zeros(0), "safe_stop")

    def surface(self) -> None:
        """The safe action on failure: an ascent at safety priority, renewed (the executive stays) until
        the vehicle is within :data:`SURFACE_DEPTH_M` of the surface or :data:`SURFACE_TIMEOUT_S` passed, or
        navigation stopped; then withdrawn."""
        start_s = self.clock.now_s()
        req = MotionRequest(kind=RequestKind.TWIST, values=(0.0, 0.0, SURFACE_TWIST_MPS, 0.0, 0.0, 0.0),
                            disable_axis=axes_mask("z"), requester="surface", priority=Priority.SAFETY_HIGH,
                            stamp_s=start_s, expiry_s=SURFACE_TIMEOUT_S)
        while True:
            now = self.clock.now_s()
            est = self._estimate()
            if (now - start_s >= SURFACE_TIMEOUT_S or float(est.position_m[2]) <= SURFACE_DEPTH_M
                    or self.clock.stalled()):
                break
            self._send(req)
            self.clock.wait_until(now + 0.1)
        self._send(convert.withdrawal(req))

    def close(self) -> None:
        self.ros.rospy.signal_shutdown("iauv run finished")


class RosTime:
    """The runner's ``simulation`` (:class:`iauv.vehicles.hal.SimulationControl`) over ROS: advancing is
    renewing the vehicle's requests and waiting for the next tick in ROS time. There is no truth on the
    wire (the summary's ``world`` is empty) and faults cannot be injected from the executive."""

    def __init__(self, vehicle: Cola2Vehicle) -> None:
        self.vehicle = vehicle
        self._next_tick_s: float | None = None

    def advance(self, dt_s: float) -> None:
        v = self.vehicle
        v.renew(dt_s)
        now = v.clock.now_s()
        self._next_tick_s = now + dt_s if self._next_tick_s is None else max(self._next_tick_s + dt_s, now)
        v.clock.wait_until(self._next_tick_s)

    def truth(self) -> dict[str, Any]:
        return {}

    def inject(self, fault: Any) -> None:
        raise CommandLineError("faults cannot be injected over ROS: give the scenario to `iauv sim --ros`")

    def clear(self, fault: Any) -> None:
        self.inject(fault)


def _request_id() -> int:
    """A request's id, echoed in the vehicle's answer: random, so that two executives in turn on one vehicle
    cannot take each other's answers (0 means "none" on the wire)."""
    return int.from_bytes(os.urandom(4), "little") or 1


def _check_master(ros: Any) -> str:
    rosgraph = ros.rosgraph
    uri = rosgraph.get_master_uri()
    if not rosgraph.is_master_online(uri):
        raise CommandLineError(f"--vehicle ros: no ROS master at {uri} (ROS_MASTER_URI); start roscore, or "
                               f"the vehicle's ROS")
    return uri
