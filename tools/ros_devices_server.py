"""The stub's devices served over ROS 1 (``iauv sim --ros --ros-mode devices``): raw sensor topics out,
thruster and joint commands in, ``/clock``; the vehicle's software (iauv's vehicle stack) runs in the
executive (:mod:`iauv.ros.devices`).

:class:`DevicesServer` holds the stub's devices (:class:`iauv.vehicles.stub.devices.StubDevices`) and
nothing of the stack. On every physics step (0.05 s) it:

1. applies what arrives (as it arrives, while it paces itself): thruster setpoints
   (``cola2_control/thrusters_data``) and joint velocities (``iauv/arm/joint_velocity_cmd``) are stamped
   with the stub's time on arrival and held for :data:`iauv.ros.devices.COMMAND_EXPIRY_S` only, then
   zero: an executive that stops sending, however it stopped, leaves the thrusters and the arm still;
   the jaw (``iauv/arm/jaw_req``) and the encoders' initialisation (``iauv/arm/set_zero``, whose id the
   encoders' message echoes from then on);
2. waits until the executive has acted on the present step (its end-of-act markers on both command
   topics, :meth:`iauv.ros.devices.RosDevices.acted`; at most :data:`SYNC_TIMEOUT_S` of wall time, then it
   runs on by itself until the markers show the executive in step again), so that each step is taken with
   that step's commands, as in process, however the two processes are scheduled;
3. advances the devices by one step;
4. publishes the navigation readings taken in the step (DVL, depth, GPS, AHRS), the thrusters' status
   with the setpoints applied, the arm's encoders and jaw switch (``iauv/arm/encoders``, and
   ``iauv/arm/joint_states`` for standard tools), ``iauv/sensors/step_done`` (the stamp of each sensor's
   last reading published, so the executive knows when it has the whole step), then ``/clock``.

Frames of the simulated detection sensor (``--perception model``) are triggered
(``iauv/sensors/camera_trigger``): when a trigger arrives, the sensor takes the frame of that camera at
once, at the present step, for the kinds asked for (computed from the true geometry under the same visibility
rules as in process; none during a ``camera_blackout``, none of a detector a ``detection_dropout`` fault
silences) and publishes it on ``iauv/sensors/modelled_detections`` with the trigger's id.

Camera images (``--perception images`` on the executive's side) are triggered the same way
(``iauv/sensors/image_trigger``): the cameras render the frame at once and each image goes out as
``sensor_msgs/Image`` on ``iauv/sensors/camera/<camera>/image_raw`` (``front``, ``stereo_left``,
``stereo_right``), stamped with the frame's time; then a ``DetectionFrame`` without detections on
``iauv/sensors/image_frames`` with the trigger's id ends the frame, its ``header.frame_id`` the names of
the cameras whose images it holds, comma-separated. Each camera's nominal calibration is on
``iauv/sensors/camera/<camera>/camera_info`` (``sensor_msgs/CameraInfo``, latched). A ``camera_blackout``
gives black front images and no stereo images, as in process.

The acoustic fix the executive's filter starts from (the stub's ``position_fix``, 0.3 m per axis, as in
process) is published once, latched. The clock starts at the executive's first thruster setpoints; until
then the server publishes its initial state at 10 Hz of wall time. Pacing, ``/use_sim_time`` and the
loopback binding are as in cola2 mode (:mod:`iauv.tools.ros_sim`).
"""

from __future__ import annotations

import contextlib
import queue
import time
from typing import Any

import numpy as np

from iauv.errors import CommandLineError
from iauv.ros import convert, topics
from iauv.ros.devices import COMMAND_EXPIRY_S, WARM_UP_TRIGGER_ID
from iauv.ros.messages import load_messages, require_ros
from iauv.tools.simulated import SimulatedOptions
from iauv.vehicles.hal import DetectionKind
from iauv.vehicles.stub.devices import StubDevices

IDLE_PUBLISH_PERIOD_S = 0.1   # wall time between publications of the initial state before an executive
SUBSCRIBE_TIMEOUT_S = 5.0     # wall time to wait for the executive's subscriptions once it has started
SYNC_TIMEOUT_S = 0.5          # wall time to wait for the executive to act on a step before running on


class DevicesServer:
    """The stub's devices behind raw ROS topics (see the module docstring)."""

    def __init__(self, devices: StubDevices, namespace: str = "", *, rate: float = 1.0,
                 node_name: str = "iauv_sim") -> None:
        self.ros = ros = require_ros()
        self.msgs = msgs = load_messages()
        self.devices = devices
        self.rate = float(rate)
        rospy = ros.rospy
        uri = ros.rosgraph.get_master_uri()
        if not ros.rosgraph.is_master_online(uri):
            raise CommandLineError(f"iauv sim --ros: no ROS master at {uri} (ROS_MASTER_URI); start roscore")
        ros.rosgraph.Master("/iauv_sim").setParam("/use_sim_time", True)
        rospy.init_node(node_name, disable_signals=True)
        self._inbox: queue.SimpleQueue[tuple[str, Any]] = queue.SimpleQueue()
        self._started = False
        n_thrusters = len(devices.thruster_names())
        self._setpoints = np.zeros(n_thrusters)
        self._setpoints_s = -np.inf
        self._applied = np.zeros(n_thrusters)
        n_joints = len(devices.read_joint_encoders().hall_counts_rad)
        self._joint_names = [f"arm_joint_{i + 1}" for i in range(n_joints)]
        self._qdot = np.zeros(n_joints)
        self._qdot_s = -np.inf
        self._arm_commanded = False
        self._zero_id = 0
        self._acted_s = [-np.inf, -np.inf]   # the executive's last end-of-act markers: thrusters, joints
        self._in_step = True

        def name(topic: topics.Topic) -> str:
            return topic.resolve(namespace)

        c, i, std, sensor, geometry = msgs.cola2, msgs.iauv, ros.std_msgs, ros.sensor_msgs, ros.geometry_msgs
        pub, sub = rospy.Publisher, rospy.Subscriber
        self._pub_clock = pub("/clock", ros.rosgraph_msgs.Clock, queue_size=10)
        self._pub_dvl = pub(name(topics.DVL), geometry.TwistWithCovarianceStamped, queue_size=50)
        self._pub_ahrs = pub(name(topics.AHRS), sensor.Imu, queue_size=50)
        self._pub_depth = pub(name(topics.DEPTH), i.Depth, queue_size=50)
        self._pub_gps = pub(name(topics.GPS), i.PositionFix, queue_size=50)
        self._pub_fix = pub(name(topics.INITIAL_FIX), i.PositionFix, queue_size=1, latch=True)
        self._pub_frame = pub(name(topics.MODELLED_DETECTIONS), i.DetectionFrame, queue_size=50)
        self._pub_image_frame = pub(name(topics.IMAGE_FRAMES), i.DetectionFrame, queue_size=50)
        self._pub_images = {camera: pub(name(image), sensor.Image, queue_size=10)
                            for camera, (image, _) in topics.CAMERA_TOPICS.items()}
        self._pub_infos = [pub(name(info), sensor.CameraInfo, queue_size=1, latch=True)
                           for _, info in topics.CAMERA_TOPICS.values()]
        cameras = devices.cameras
        intrinsics = {"front": cameras.front.intrinsics(), "stereo_left": cameras.stereo.intrinsics(),
                      "stereo_right": cameras.stereo.intrinsics()}
        for publisher, camera in zip(self._pub_infos, topics.CAMERA_TOPICS, strict=True):
            publisher.publish(convert.camera_info_to_msg(ros, camera, intrinsics[camera]))
        self._pub_status = pub(name(topics.THRUSTER_STATUS), i.ThrusterStatus, queue_size=10)
        self._pub_encoders = pub(name(topics.ARM_ENCODERS), i.JointEncoders, queue_size=10)
        self._pub_joints = pub(name(topics.ARM_JOINT_STATES), sensor.JointState, queue_size=10)
        self._pub_step = pub(name(topics.STEP_DONE), i.StepDone, queue_size=50)
        self._last_s = {"dvl": 0.0, "ahrs": 0.0, "depth": 0.0, "gps": 0.0}   # each sensor's last reading
        self._subs = [
            sub(name(topics.THRUSTERS_DATA), c.Setpoints, self._put, "thrusters", queue_size=50),
            sub(name(topics.ARM_JOINT_VELOCITY_CMD), sensor.JointState, self._put, "joints", queue_size=50),
            sub(name(topics.ARM_JAW), std.Bool, self._put, "jaw", queue_size=10),
            sub(name(topics.ARM_SET_ZERO), std.UInt32, self._put, "zero", queue_size=10),
            sub(name(topics.CAMERA_TRIGGER), i.CameraTrigger, self._put, "trigger", queue_size=50),
            sub(name(topics.IMAGE_TRIGGER), i.CameraTrigger, self._put, "image_trigger", queue_size=50),
        ]
        std_m = SimulatedOptions().nav_init_std_m
        fix_m = devices.position_fix(std_m)
        self._pub_fix.publish(convert.fix_to_msg(ros, msgs, devices.now_s(), fix_m, std_m))
        self.stop_requested = False

    def _put(self, msg: Any, what: str) -> None:
        self._inbox.put((what, msg))

    # -- the loop -------------------------------------------------------------------------------------
    def run(self, duration_s: float | None = None) -> None:
        d = self.devices
        self._publish_state()
        while not self._started and not self.stop_requested:       # wait for an executive
            time.sleep(IDLE_PUBLISH_PERIOD_S)
            self._apply()
            self._publish_state()
        self._wait_subscribed()
        wall0, t0 = time.monotonic(), d.now_s()
        while not self.stop_requested:
            if duration_s is not None and d.now_s() - t0 >= duration_s - 1e-9:
                break
            self._apply()
            self._command()
            d.step()
            self._publish_step()
            next_wall = wall0 + (d.now_s() - t0) / self.rate
            delay = next_wall - time.monotonic()
            if delay > 0:
                self._serve_until(next_wall)
            self._wait_for_executive()
            delay = next_wall - time.monotonic()
            if delay < 0:                            # behind: do not catch up in a burst
                wall0 -= delay

    def _wait_subscribed(self) -> None:
        """Before the clock starts: until the executive's node subscribes to every per-step topic (a reading
        published before the connection is made is lost), at most :data:`SUBSCRIBE_TIMEOUT_S` of wall time."""
        pubs = (self._pub_dvl, self._pub_ahrs, self._pub_depth, self._pub_gps, self._pub_frame,
                self._pub_status, self._pub_encoders, self._pub_step)
        deadline = time.monotonic() + SUBSCRIBE_TIMEOUT_S
        while any(p.get_num_connections() == 0 for p in pubs) and time.monotonic() < deadline:
            time.sleep(0.02)

    def _serve_until(self, wall_s: float) -> None:
        """Until the wall-clock time ``wall_s`` (the next step's, at the pace asked for): handle what
        arrives as it arrives, so that a triggered frame is taken at once, at the present step's time."""
        while True:
            left_s = wall_s - time.monotonic()
            if left_s <= 0:
                return
            try:
                what, msg = self._inbox.get(timeout=left_s)
            except queue.Empty:
                return
            self._handle(what, msg)

    def _wait_for_executive(self) -> None:
        """In step with the executive: until it has acted on the present step (its end-of-act markers on
        both command topics, :meth:`iauv.ros.devices.RosDevices.acted`), at most :data:`SYNC_TIMEOUT_S` of
        wall time. Past that the devices run on by themselves (an executive that died or stalled: its
        commands expire) until its markers show it in step again."""
        t = self.devices.now_s() - 1e-6
        if min(self._acted_s) >= t:
            self._in_step = True
            return
        if not self._in_step:
            return
        deadline = time.monotonic() + SYNC_TIMEOUT_S
        while min(self._acted_s) < t:
            left_s = deadline - time.monotonic()
            if left_s <= 0:
                self._in_step = False
                self.ros.rospy.logwarn(f"the executive has not acted on the step at {t:.2f} s within "
                                       f"{SYNC_TIMEOUT_S:g} s: running on without it")
                return
            try:
                what, msg = self._inbox.get(timeout=left_s)
            except queue.Empty:
                continue
            self._handle(what, msg)

    def _apply(self) -> None:
        """Handle everything that arrived (before each step)."""
        while True:
            try:
                what, msg = self._inbox.get_nowait()
            except queue.Empty:
                return
            self._handle(what, msg)

    def _handle(self, what: str, msg: Any) -> None:
        d, t = self.devices, self.devices.now_s()
        if what == "thrusters":
            values = np.asarray(msg.setpoints, dtype=float)
            if values.shape == self._setpoints.shape and np.all(np.isfinite(values)):
                self._setpoints, self._setpoints_s = np.clip(values, -1.0, 1.0), t
                self._acted_s[0] = max(self._acted_s[0], convert.to_s(msg.header.stamp))
            else:
                self.ros.rospy.logwarn(f"thruster setpoints refused: {values.size} values, expected "
                                       f"{self._setpoints.size} finite ones")
            self._started = True
        elif what == "joints":
            values = np.asarray(msg.velocity, dtype=float)
            self._acted_s[1] = max(self._acted_s[1], convert.to_s(msg.header.stamp))
            if values.size == 0:                     # the end-of-act marker: no command
                pass
            elif values.shape == self._qdot.shape and np.all(np.isfinite(values)):
                self._qdot, self._qdot_s = values, t
            else:
                self.ros.rospy.logwarn(f"joint velocities refused: {values.size} values, expected "
                                       f"{self._qdot.size} finite ones")
        elif what == "jaw":
            d.set_jaw(bool(msg.data))
        elif what == "zero":
            d.zero_joint_encoders()
            self._zero_id = int(msg.data)
        elif what == "trigger":
            self._frame(msg)
        elif what == "image_trigger":
            self._image_frame(msg)

    def _trigger_kinds(self, trigger: Any) -> list[DetectionKind] | None:
        """The kinds a trigger asks for (unknown ones ignored), None (and a warning) for an unknown camera."""
        if trigger.camera not in ("front", "stereo"):
            self.ros.rospy.logwarn(f"camera trigger refused: no camera '{trigger.camera}'")
            return None
        values = {k.value for k in DetectionKind}
        return [DetectionKind(k) for k in trigger.kinds if k in values]

    def _answer(self, trigger: Any, frame_id: str) -> Any:
        """The ``DetectionFrame`` answering ``trigger``, stamped now (its detections still empty)."""
        frame = self.msgs.iauv.DetectionFrame()
        frame.header.stamp = convert.stamp(self.ros, self.devices.now_s())
        frame.header.frame_id = frame_id
        frame.trigger_id = trigger.id
        return frame

    def _image_frame(self, trigger: Any) -> None:
        """One frame of a camera's images, for a trigger: the images, then the end-of-frame marker."""
        kinds = self._trigger_kinds(trigger)
        if kinds is None:
            return
        sent = []
        for image in self.devices.capture(trigger.camera, kinds):
            publisher = self._pub_images.get(image.camera)
            if publisher is not None:
                publisher.publish(convert.image_to_msg(self.ros, image))
                sent.append(image.camera)
        # The marker's frame_id names the cameras whose images this frame holds.
        self._pub_image_frame.publish(self._answer(trigger, ",".join(sent)))

    def _frame(self, trigger: Any) -> None:
        """One frame of the simulated detection sensor, for a trigger."""
        d = self.devices
        kinds = self._trigger_kinds(trigger)
        if kinds is None:
            return
        frame = self._answer(trigger, trigger.camera)
        dropped = d.dropped_detectors()
        # An executive's warm-up frame is not part of the run: it leaves the detection noise as it was.
        undone = d.detection_draws_undone() if trigger.id == WARM_UP_TRIGGER_ID else contextlib.nullcontext()
        with undone:
            found = d.read_detections(trigger.camera, kinds) if kinds else []
        frame.detections = [convert.detection_to_msg(self.ros, self.msgs, det) for det in found
                            if det is not None and det.kind.value not in dropped]
        self._pub_frame.publish(frame)

    def _command(self) -> None:
        """The held commands to the devices, or zeros once they are older than the expiry."""
        d, t = self.devices, self.devices.now_s()
        fresh = t - self._setpoints_s <= COMMAND_EXPIRY_S + 1e-9
        self._applied = self._setpoints if fresh else np.zeros_like(self._setpoints)
        d.set_thruster_setpoints(self._applied)
        arm_fresh = t - self._qdot_s <= COMMAND_EXPIRY_S + 1e-9
        if arm_fresh or self._arm_commanded:
            d.set_joint_velocities(self._qdot if arm_fresh else np.zeros_like(self._qdot))
            self._arm_commanded = arm_fresh

    # -- publishing -----------------------------------------------------------------------------------
    def _publish_state(self) -> None:
        """The thrusters' status, the arm's sensors (the encoders last) and /clock: before the clock starts
        and at the end of every step."""
        ros, msgs, d = self.ros, self.msgs, self.devices
        t = d.now_s()
        now = convert.stamp(ros, t)
        status = msgs.iauv.ThrusterStatus()
        status.header.stamp = now
        status.names = list(d.thruster_names())
        status.failed = [bool(b) for b in d.thruster_failures()]
        status.setpoints = [float(x) for x in self._applied]
        self._pub_status.publish(status)
        reading = d.read_joint_encoders()
        joints = ros.sensor_msgs.JointState()
        joints.header.stamp = now
        joints.name = self._joint_names
        joints.position = [float(x) for x in reading.hall_counts_rad]
        self._pub_joints.publish(joints)
        self._pub_encoders.publish(convert.encoders_to_msg(ros, msgs, t, reading, self._joint_names,
                                                           d.jaw_closed(), self._zero_id))
        if self._started:
            done = msgs.iauv.StepDone()
            done.header.stamp = now
            for key, last_s in self._last_s.items():
                setattr(done, f"last_{key}", convert.stamp(ros, last_s))
            self._pub_step.publish(done)
        clock = ros.rosgraph_msgs.Clock()
        clock.clock = now
        self._pub_clock.publish(clock)

    def _publish_step(self) -> None:
        ros, msgs, d = self.ros, self.msgs, self.devices
        last = self._last_s
        for r in d.read_dvl():
            self._pub_dvl.publish(convert.dvl_to_msg(ros, r))
            last["dvl"] = r.t_s
        for r in d.read_depth():
            self._pub_depth.publish(convert.depth_to_msg(ros, msgs, r))
            last["depth"] = r.t_s
        for r in d.read_gps():
            self._pub_gps.publish(convert.gps_to_msg(ros, msgs, r))
            last["gps"] = r.t_s
        for r in d.read_ahrs():
            self._pub_ahrs.publish(convert.ahrs_to_msg(ros, r))
            last["ahrs"] = r.t_s
        self._publish_state()
