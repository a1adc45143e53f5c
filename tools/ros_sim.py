"""The stub vehicle served over ROS 1: ``iauv sim --ros [--ros-mode cola2|devices] [--scenario F] [--seed N]
[--perception images|model] [--rate X] [--ros-namespace NS]``. ``devices`` mode serves the stub's raw
devices instead (:mod:`iauv.tools.ros_devices_server`); this module is cola2 mode and the command.

A ROS node that speaks cola2's topics (:mod:`iauv.ros.topics`) for the in-process stub vehicle
(:class:`iauv.tools.simulated.SimulatedVehicle`: the stub's devices under iauv's vehicle stack), which
already runs iauv's own filter, controller and detectors. In ``cola2`` mode, on every physics step
(0.05 s) it:

1. applies the requests received since the last step: motion requests from ``world_waypoint_req`` /
   ``body_velocity_req`` / ``body_force_req`` are stamped with the stub's time on arrival and given
   cola2's timeout (:data:`iauv.ros.cola2_vehicle.WIRE_EXPIRY_S`): the stub's controller merges them per
   DoF by priority and drops those not renewed in time, exactly as it does in process; arm requests,
   the jaw, the initialisation, the needed detectors and an unmapping of the panel (the filter's
   ``forget_landmark``, its id echoed in the next ``iauv/navigation/landmark``) likewise;
2. advances the stub by one step;
3. publishes ``/clock``, ``nav_sts`` (the stub's EKF-SLAM estimate) with its covariances and the mapped
   panel, new detections, the arm's state, contact sensing, vehicle events and ``thrusters_data`` (the
   controller's setpoints).

It sets ``/use_sim_time`` and paces the steps at ``--rate`` times real time (never faster, and it does not
catch up after a pause). Its clock starts when an executive connects (its first ``iauv/perception/enabled``
message), so the scenario's timed faults happen at the same mission times as in an in-process run; until
then it publishes the initial state at 10 Hz of wall time. It binds to 127.0.0.1 unless ``ROS_IP`` or
``ROS_HOSTNAME`` says otherwise.
"""

from __future__ import annotations

import argparse
import os
import queue
import signal
import sys
import time
from typing import Any

import numpy as np

from iauv.controllers.merge import RequestConflictError
from iauv.errors import CommandLineError
from iauv.ros import convert, topics
from iauv.ros.cola2_vehicle import WIRE_EXPIRY_S
from iauv.ros.messages import load_messages, require_ros
from iauv.stack.perception import PERCEPTION_MODES
from iauv.tools.arguments import positive_seconds, time_factor
from iauv.tools.ros_devices_server import DevicesServer
from iauv.tools.simulated import SimulatedVehicle, make_stub_vehicle
from iauv.vehicles.hal import DetectionKind, RequestKind
from iauv.vehicles.stub.devices import StubDevices
from iauv.vehicles.stub.scenario import load_scenario

ROS_MODES = ("cola2", "devices")
IDLE_PUBLISH_PERIOD_S = 0.1   # wall time between publications of the initial state before an executive


def _rate(text: str) -> float:
    return time_factor(text)


def add_ros_arguments(parser: argparse.ArgumentParser) -> None:
    """``--ros-namespace`` and ``--ros-mode``, shared by ``iauv run --vehicle ros`` and ``iauv sim``."""
    parser.add_argument("--ros-namespace", default="", metavar="NS",
                        help="the vehicle's ROS namespace, for example /girona500 (default: none)")
    parser.add_argument("--ros-mode", choices=ROS_MODES, default="cola2",
                        help="cola2: the vehicle's own navigator and controller (default); devices: raw "
                             "sensor and actuator topics under iauv's own vehicle stack")


def add_arguments(parser: argparse.ArgumentParser, seed_type: Any) -> None:
    parser.add_argument("--ros", action="store_true", required=True,
                        help="serve the stub vehicle as a ROS 1 node (the one middleware there is)")
    add_ros_arguments(parser)
    parser.add_argument("--scenario", help="scenario file (start pose, currents, noise, faults)")
    parser.add_argument("--seed", type=seed_type, default=0, help="seed of the stub's random generator")
    parser.add_argument("--perception", choices=PERCEPTION_MODES, default="images",
                        help="render camera images and run the detectors (default), or the detection model")
    parser.add_argument("--rate", type=_rate, default=1.0,
                        help="simulated time per wall-clock time (default 1: real time)")
    parser.add_argument("--duration-s", type=positive_seconds, default=None,
                        help="stop after this much simulated time (default: run until SIGINT/SIGTERM)")


class Cola2Server:
    """The stub vehicle behind cola2's topics (see the module docstring)."""

    def __init__(self, vehicle: SimulatedVehicle, namespace: str = "", *, rate: float = 1.0,
                 node_name: str = "iauv_sim") -> None:
        self.ros = ros = require_ros()
        self.msgs = msgs = load_messages()
        self.vehicle = vehicle
        self.rate = float(rate)
        self.namespace = namespace
        rospy = ros.rospy
        uri = ros.rosgraph.get_master_uri()
        if not ros.rosgraph.is_master_online(uri):
            raise CommandLineError(f"iauv sim --ros: no ROS master at {uri} (ROS_MASTER_URI); start roscore")
        ros.rosgraph.Master("/iauv_sim").setParam("/use_sim_time", True)
        rospy.init_node(node_name, disable_signals=True)
        self._inbox: queue.SimpleQueue[tuple[str, Any]] = queue.SimpleQueue()
        self._started = False
        self._published: dict[DetectionKind, Any] = {}
        n_joints = len(vehicle.arm.state().joint_positions_rad)
        self._n_joints = n_joints
        self._joint_names = [f"arm_joint_{i + 1}" for i in range(n_joints)]
        self._last_landmark: Any = None
        self._zero_id = 0            # the last arm initialisation applied (iauv/arm/set_zero)
        self._forget_id = 0          # the last unmapping applied (iauv/navigation/forget_landmark)

        def name(topic: topics.Topic) -> str:
            return topic.resolve(namespace)

        c, i, std, sensor = msgs.cola2, msgs.iauv, ros.std_msgs, ros.sensor_msgs
        pub = rospy.Publisher
        self._pub_clock = pub("/clock", ros.rosgraph_msgs.Clock, queue_size=10)
        self._pub_nav = pub(name(topics.NAV_STS), c.NavSts, queue_size=10)
        self._pub_cov = pub(name(topics.NAV_COVARIANCE), i.NavCovariance, queue_size=10)
        self._pub_landmark = pub(name(topics.LANDMARK), i.LandmarkEstimate, queue_size=10, latch=True)
        self._pub_det = pub(name(topics.DETECTIONS), i.Detection, queue_size=50)
        self._pub_arm = pub(name(topics.ARM_STATE), i.ArmState, queue_size=10)
        self._pub_joints = pub(name(topics.ARM_JOINT_STATES), sensor.JointState, queue_size=10)
        self._pub_docked = pub(name(topics.DOCKED), std.Bool, queue_size=10, latch=True)
        self._pub_events = pub(name(topics.EVENTS), i.VehicleEvent, queue_size=50)
        self._pub_thrusters = pub(name(topics.THRUSTERS_DATA), c.Setpoints, queue_size=10)
        self._pub_goal = pub(name(topics.ARM_GOAL_STATUS), i.ArmGoalStatus, queue_size=10)
        self._pub_calibration = pub(name(topics.ARM_CAMERA_CALIBRATION), i.CameraCalibration, queue_size=10,
                                    latch=True)
        rospy.set_param(topics.resolve(topics.ARM_CONFIG_PARAM, namespace),
                        convert.arm_config_to_text(vehicle.arm.config()))
        self._publish_calibration(0, True, "")
        sub = rospy.Subscriber
        self._subs = [
            sub(name(topics.WORLD_WAYPOINT_REQ), c.WorldWaypointReq, self._put, "pose", queue_size=50),
            sub(name(topics.BODY_VELOCITY_REQ), c.BodyVelocityReq, self._put, "twist", queue_size=50),
            sub(name(topics.BODY_FORCE_REQ), c.BodyForceReq, self._put, "wrench", queue_size=50),
            sub(name(topics.DETECTORS_ENABLED), i.DetectorsEnabled, self._put, "enabled", queue_size=10),
            sub(name(topics.ARM_REQ), i.ArmReq, self._put, "arm", queue_size=50),
            sub(name(topics.ARM_CALIBRATE), i.CameraCalibrationReq, self._put, "calibrate", queue_size=10),
            sub(name(topics.ARM_JAW), std.Bool, self._put, "jaw", queue_size=10),
            sub(name(topics.ARM_SET_ZERO), std.UInt32, self._put, "zero", queue_size=10),
            sub(name(topics.FORGET_LANDMARK), std.UInt32, self._put, "forget", queue_size=10),
        ]
        self.stop_requested = False

    def _put(self, msg: Any, what: str) -> None:
        self._inbox.put((what, msg))

    # -- the loop -------------------------------------------------------------------------------------
    def run(self, duration_s: float | None = None) -> None:
        v = self.vehicle
        self._publish()
        while not self._started and not self.stop_requested:       # wait for an executive
            time.sleep(IDLE_PUBLISH_PERIOD_S)
            self._apply()
            self._publish()
        wall0, t0 = time.monotonic(), v.world.t_s
        while not self.stop_requested:
            if duration_s is not None and v.world.t_s - t0 >= duration_s - 1e-9:
                break
            self._apply()
            v.advance(v.dt_s)
            self._publish()
            delay = wall0 + (v.world.t_s - t0) / self.rate - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            else:                                    # behind: do not catch up in a burst
                wall0 -= delay

    def _apply(self) -> None:
        v = self.vehicle
        kinds = {"pose": RequestKind.POSE, "twist": RequestKind.TWIST, "wrench": RequestKind.WRENCH}
        while True:
            try:
                what, msg = self._inbox.get_nowait()
            except queue.Empty:
                return
            if what in kinds:
                req = convert.msg_to_request(kinds[what], msg, v.world.t_s, WIRE_EXPIRY_S)
                try:
                    v.motion.request(req)
                except (RequestConflictError, ValueError) as exc:
                    self.ros.rospy.logwarn(f"request from '{req.requester}' refused: {exc}")
            elif what == "enabled":
                wanted = set(msg.kinds)
                for kind in DetectionKind:
                    v.perception.enable(kind, kind.value in wanted)
                self._started = True
            elif what == "arm":
                self._apply_arm(msg)
            elif what == "calibrate":
                try:
                    v.arm.calibrate_camera(convert.to_s(msg.since))
                    self._publish_calibration(msg.id, True, "")
                except RuntimeError as exc:
                    self._publish_calibration(msg.id, False, str(exc))
            elif what == "jaw":
                v.arm.set_jaw(bool(msg.data))
            elif what == "zero":
                v.arm.set_zero()
                self._zero_id = int(msg.data)
            elif what == "forget":
                v.navigation.forget_panel()
                self._forget_id = int(msg.data)

    def _apply_arm(self, msg: Any) -> None:
        """One ``iauv_msgs/ArmReq``: a malformed one (wrong number of values) is refused with a warning."""
        arm, values = self.vehicle.arm, np.asarray(msg.values, dtype=float)
        n = {"velocities": self._n_joints, "tool": 3, "joints": self._n_joints}.get(msg.kind)
        if msg.kind == "velocities" and values.size == 0:       # a withdrawal: the arm still
            values = np.zeros(self._n_joints)
        if n is None or values.size != n or not np.all(np.isfinite(values)):
            self.ros.rospy.logwarn(f"arm request from '{msg.requester}' refused: kind '{msg.kind}' with "
                                   f"{values.size} values")
            return
        if msg.kind == "velocities":
            arm.request_joint_velocities(values, msg.requester)
        elif msg.kind == "tool":
            jaw_angle_rad = msg.jaw_angle if msg.has_jaw_angle else None
            arm.request_tool(values, msg.requester, jaw_angle_rad=jaw_angle_rad)
        else:
            arm.request_joints(values, msg.requester)

    def _publish_calibration(self, request_id: int, ok: bool, error: str) -> None:
        arm = self.vehicle.arm
        msg = self.msgs.iauv.CameraCalibration()
        msg.header.stamp = convert.stamp(self.ros, self.vehicle.world.t_s)
        msg.request_id = int(request_id)
        msg.ok = bool(ok)
        msg.error = error
        msg.calibrated = arm.T_base_camera_calibrated is not None
        convert.T_to_transform(arm.camera_calibration(), msg.T_base_camera)
        self._pub_calibration.publish(msg)

    def _publish_goal_status(self) -> None:
        req = self.vehicle.arm.request
        if req is None or req.kind == "qdot" or req.target is None:
            return
        status = self.vehicle.arm.goal_status(req.requester)
        if status is not None:
            self._pub_goal.publish(convert.goal_status_to_msg(self.ros, self.msgs, self.vehicle.world.t_s,
                                                              status, req.target, req.jaw_angle_rad))

    def _publish(self) -> None:
        ros, msgs, v = self.ros, self.msgs, self.vehicle
        t = v.world.t_s
        clock = ros.rosgraph_msgs.Clock()
        clock.clock = convert.stamp(ros, t)
        self._pub_clock.publish(clock)
        est = v.navigation.estimate()
        nav, cov, landmark = convert.estimate_to_msgs(ros, msgs, est, self._forget_id)
        self._pub_nav.publish(nav)
        self._pub_cov.publish(cov)
        if est.landmark is not self._last_landmark or est.landmark is None:
            self._pub_landmark.publish(landmark)
            self._last_landmark = est.landmark
        for kind in DetectionKind:
            det = v.perception.latest(kind)
            if det is not None and det is not self._published.get(kind):
                self._pub_det.publish(convert.detection_to_msg(ros, msgs, det))
                self._published[kind] = det
        state = v.arm.state()
        self._pub_arm.publish(convert.arm_state_to_msg(ros, msgs, state, self._joint_names,
                                                         self._zero_id))
        joints = ros.sensor_msgs.JointState()
        joints.header.stamp = clock.clock
        joints.name = self._joint_names
        joints.position = [float(x) for x in state.joint_positions_rad]
        self._pub_joints.publish(joints)
        self._publish_goal_status()
        self._pub_docked.publish(ros.std_msgs.Bool(data=bool(v.docked())))
        for event in v.events():
            self._pub_events.publish(convert.event_to_msg(ros, msgs, event))
        setpoints = msgs.cola2.Setpoints()
        setpoints.header.stamp = clock.clock
        setpoints.setpoints = [float(x) for x in v.controller.last_setpoints]
        self._pub_thrusters.publish(setpoints)


def default_loopback() -> None:
    """Bind ROS's servers to 127.0.0.1 unless the user said where (ROS_IP / ROS_HOSTNAME)."""
    if not os.environ.get("ROS_IP") and not os.environ.get("ROS_HOSTNAME"):
        os.environ["ROS_IP"] = "127.0.0.1"


def main(args: argparse.Namespace) -> int:
    """``iauv sim --ros``: serve the stub until SIGINT/SIGTERM (or ``--duration-s``)."""
    if args.scenario is not None and not os.path.isfile(args.scenario):
        raise CommandLineError(f"--scenario: no such file '{args.scenario}'")
    default_loopback()
    require_ros()
    load_messages()
    server: Cola2Server | DevicesServer
    if args.ros_mode == "devices":
        scenario = load_scenario(args.scenario) if args.scenario is not None else None
        server = DevicesServer(StubDevices(args.seed, scenario), args.ros_namespace, rate=args.rate)
    else:
        vehicle = make_stub_vehicle(args.seed, args.scenario, perception=args.perception)
        server = Cola2Server(vehicle, args.ros_namespace, rate=args.rate)

    def stop(signum: int, frame: Any) -> None:
        server.stop_requested = True

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    print(f"iauv sim: serving the stub (seed {args.seed}, {args.perception} perception, {args.ros_mode} "
          f"mode) over ROS at {server.ros.rosgraph.get_master_uri()}, {args.rate:g}x real time",
          file=sys.stderr, flush=True)
    server.run(args.duration_s)
    server.ros.rospy.signal_shutdown("iauv sim stopped")
    return 0
