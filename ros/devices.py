"""The device-side :class:`iauv.vehicles.hal.RawDevices` over ROS sensor and actuator topics
(``iauv run MISSION --vehicle ros --ros-mode devices``), for iauv's own vehicle stack in the executive.

:class:`RosDevices` is what :class:`iauv.stack.vehicle.VehicleStack` drives (topic names:
:mod:`iauv.ros.topics`, ``docs/ros.md``):

- **sensors in**: every DVL (``geometry_msgs/TwistWithCovarianceStamped``), AHRS (``sensor_msgs/Imu``),
  depth and GPS reading is queued as it arrives, stamped with the time it was taken; ``read_dvl()`` and the
  others hand over those received since the last call, oldest first, and ``readings_taken()`` counts them;
- **the arm's sensors**: ``read_joint_encoders()`` and ``jaw_closed()`` are the latest
  ``iauv/arm/encoders``; ``zero_joint_encoders()`` sends an id on ``iauv/arm/set_zero`` and waits until the
  encoders' message echoes it, so the next reading is an initialised one, as a driver's call would be;
- **actuators out**: ``set_thruster_setpoints`` on ``cola2_control/thrusters_data``,
  ``set_joint_velocities`` on ``iauv/arm/joint_velocity_cmd`` (``sensor_msgs/JointState``), the jaw on
  ``iauv/arm/jaw_req``. The vehicle holds each command only for :data:`COMMAND_EXPIRY_S`, so an executive
  that stops sending (whatever stopped it) leaves the thrusters and the arm still;
- **thrusters' status**: names and fault flags from ``iauv/thrusters/status``;
- **cameras**: ``read_detections(camera, kinds)`` triggers one frame of the simulated detection sensor
  (the served stub's ``--perception model``): a request with a random id on ``iauv/sensors/camera_trigger``,
  answered on ``iauv/sensors/modelled_detections`` with the frame (taken at the vehicle's next physics
  step, stamped with its time) and the detections of the kinds asked for. A triggered camera, so the frames
  are taken when the stack's detectors want them, as in process, and a detection is never older than the
  filter it feeds. No answer within :data:`FRAME_TIMEOUT_S` of wall time is an empty frame.
  ``capture(camera, kinds)`` triggers a frame of camera images the same way
  (``iauv/sensors/image_trigger``): the images arrive as ``sensor_msgs/Image`` on
  ``iauv/sensors/camera/<camera>/image_raw`` and the frame's end on ``iauv/sensors/image_frames`` (each
  camera's ``CameraInfo`` beside its images, latched);
- **time**: ROS time (:class:`iauv.ros.clock.RosClock`), ``/clock`` under ``use_sim_time``.

The stack is driven by :class:`StackCycle`, the runner's ``simulation`` in this mode: between two ticks it
runs the stack's two halves once per :data:`CYCLE_S` of ROS time (``act()``, wait for the next cycle,
``sense()``), in the order an in-process run calls them around each physics step. ROS orders messages
within a topic, not across topics, so before ``sense()`` of the step at t it waits until the simulator's
``iauv/sensors/step_done`` of t has arrived and, with it, each sensor's last reading that message names:
the stack then senses the whole step, as in process (a vehicle publishes no step_done: then the
executive senses what has arrived when ROS time reaches t, and a reading arriving after a newer one of
another sensor was fed is dropped by the filter as stale, as with any asynchronous drivers).
:class:`DevicesVehicle`
is the behaviour-side vehicle: the stack's, with a ``surface()`` that keeps the stack running (its
controller drives the ascent) until the vehicle is near the surface. iauv.ros does not import the stack
(they are one layer); the tooling composes them (``iauv.tools.ros_run``).
"""

from __future__ import annotations

import os
import threading
import time
from collections import deque
from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np

from iauv.errors import CommandLineError
from iauv.geometry import Array
from iauv.ros import convert, topics
from iauv.ros.clock import RosClock
from iauv.ros.messages import load_messages, require_ros
from iauv.vehicles.hal import (
    AhrsReading,
    CameraImage,
    DepthReading,
    Detection,
    DetectionKind,
    DvlReading,
    GpsReading,
    JointEncoderReading,
)

#: How long the vehicle holds a thruster setpoint or a joint-velocity command without a new one (s): three
#: control periods at 10 Hz, cola2's request timeout (:data:`iauv.ros.cola2_vehicle.WIRE_EXPIRY_S`).
COMMAND_EXPIRY_S = 0.3
#: The stack's cycle in the executive (s): one per AHRS period at 20 Hz (``docs/parameters.md``, "Sensors"),
#: the stub's physics step (``vehicles/config/tank.yaml``).
CYCLE_S = 0.05
CONNECT_TIMEOUT_S = 15.0      # wall time to wait for the vehicle's first messages
FRAME_TIMEOUT_S = 2.0         # wall time to wait for a triggered frame
STEP_WAIT_S = 0.2             # wall time to wait for a step to be complete after /clock reached it
STAMP_TOLERANCE_S = 1e-6      # step times and ROS stamps (whole nanoseconds) this close are the same
MAX_LAG_S = 2.0               # this project's choice: how far behind ROS time the ticks may fall
ZERO_TIMEOUT_S = 10.0         # wall time to wait for the drivers to apply the encoders' initialisation
#: Frames triggered (and discarded) on connecting, before the clock starts: the first frame of each camera
#: costs the served stub about half a second of wall time (its detection model's compiled code loads).
WARM_UP_FRAMES = (("front", (DetectionKind.PANEL,)),
                  ("stereo", (DetectionKind.VALVE, DetectionKind.CONNECTOR, DetectionKind.JAW_MARKER)))
#: The trigger id of those frames (a run's triggers draw theirs at random, never 0): a simulator takes them
#: without drawing from its detection noise, so the run's frames get the noise they get in process.
WARM_UP_TRIGGER_ID = 0


class RosDevices:
    """A vehicle's raw devices over ROS topics (see the module docstring)."""

    def __init__(self, namespace: str = "", *, connect_timeout_s: float = CONNECT_TIMEOUT_S,
                 node_name: str = "iauv_executive") -> None:
        self.ros = ros = require_ros()
        self.msgs = msgs = load_messages()
        self.namespace = namespace
        rospy = ros.rospy
        uri = ros.rosgraph.get_master_uri()
        if not ros.rosgraph.is_master_online(uri):
            raise CommandLineError(f"--vehicle ros: no ROS master at {uri} (ROS_MASTER_URI); start roscore, "
                                   f"or the vehicle's ROS")
        rospy.init_node(node_name, anonymous=True, disable_signals=True)
        self._cond = threading.Condition()
        self._dvl: deque[DvlReading] = deque()
        self._ahrs: deque[AhrsReading] = deque()
        self._depth: deque[DepthReading] = deque()
        self._gps: deque[GpsReading] = deque()
        self._taken = 0              # readings received
        self._handed = 0             # readings handed over
        self._due = 0                # readings handed over or due at the step being sensed
        self._latest_s = {"dvl": 0.0, "ahrs": 0.0, "depth": 0.0, "gps": 0.0}   # each sensor's last reading
        self._step_done: Any = None
        self._encoders: Any = None
        self._encoder_reading: JointEncoderReading | None = None
        self._status: Any = None
        self._failed: tuple[bool, ...] = ()
        self._names: tuple[str, ...] = ()
        self._fix: Any = None
        self._frames: dict[int, Any] = {}
        self._image_frames: dict[int, Any] = {}
        self._images: dict[str, deque[CameraImage]] = {camera: deque(maxlen=4)
                                                       for camera in topics.CAMERA_TOPICS}
        self._setpoints: Array | None = None
        self._sent_setpoints = self._sent_joints = False
        self._step_s: float | None = None   # the step being sensed (StackCycle), None before the first

        def name(topic: topics.Topic) -> str:
            return topic.resolve(namespace)

        c, i, std, sensor, geometry = msgs.cola2, msgs.iauv, ros.std_msgs, ros.sensor_msgs, ros.geometry_msgs
        pub, sub = rospy.Publisher, rospy.Subscriber
        self._pub_thrusters = pub(name(topics.THRUSTERS_DATA), c.Setpoints, queue_size=10)
        self._pub_joints = pub(name(topics.ARM_JOINT_VELOCITY_CMD), sensor.JointState, queue_size=10)
        self._pub_jaw = pub(name(topics.ARM_JAW), std.Bool, queue_size=10)
        self._pub_zero = pub(name(topics.ARM_SET_ZERO), std.UInt32, queue_size=10)
        self._pub_trigger = pub(name(topics.CAMERA_TRIGGER), i.CameraTrigger, queue_size=10)
        self._pub_image_trigger = pub(name(topics.IMAGE_TRIGGER), i.CameraTrigger, queue_size=10)
        queued = (self._dvl, convert.msg_to_dvl, "dvl"), (self._ahrs, convert.msg_to_ahrs, "ahrs"), \
            (self._depth, convert.msg_to_depth, "depth"), (self._gps, convert.msg_to_gps, "gps")
        self._subs = [
            sub(name(topics.DVL), geometry.TwistWithCovarianceStamped, self._on_reading, queued[0],
                queue_size=100),
            sub(name(topics.AHRS), sensor.Imu, self._on_reading, queued[1], queue_size=100),
            sub(name(topics.DEPTH), i.Depth, self._on_reading, queued[2], queue_size=100),
            sub(name(topics.GPS), i.PositionFix, self._on_reading, queued[3], queue_size=100),
            sub(name(topics.INITIAL_FIX), i.PositionFix, self._on_fix, queue_size=1),
            sub(name(topics.ARM_ENCODERS), i.JointEncoders, self._on_encoders, queue_size=10),
            sub(name(topics.THRUSTER_STATUS), i.ThrusterStatus, self._on_status, queue_size=10),
            sub(name(topics.MODELLED_DETECTIONS), i.DetectionFrame, self._on_frame, queue_size=100),
            sub(name(topics.STEP_DONE), i.StepDone, self._on_step_done, queue_size=100),
            sub(name(topics.IMAGE_FRAMES), i.DetectionFrame, self._on_image_frame, queue_size=100),
            *(sub(name(image), sensor.Image, self._on_image, camera, queue_size=10)
              for camera, (image, _) in topics.CAMERA_TOPICS.items()),
        ]
        self._wait_connected(connect_timeout_s, uri)
        self._wait_subscribed(connect_timeout_s)
        self.clock = RosClock(ros)
        for camera, kinds in WARM_UP_FRAMES:    # both sides' first frame loads compiled code: before t = 0
            # (use_sim_time is set by a simulator before it publishes)
            self._trigger(self._pub_trigger, self._frames, camera, kinds, trigger_id=WARM_UP_TRIGGER_ID)

    # -- callbacks (rospy's threads) ------------------------------------------------------------------
    def _on_reading(self, msg: Any, queued: tuple[deque, Any, str]) -> None:
        box, decode, kind = queued
        reading = decode(msg)
        with self._cond:
            box.append(reading)
            self._taken += 1
            self._latest_s[kind] = reading.t_s
            self._cond.notify_all()

    def _on_step_done(self, msg: Any) -> None:
        with self._cond:
            self._step_done = msg
            self._cond.notify_all()

    def _step_complete(self, t_s: float) -> bool:
        done = self._step_done
        if done is None:                         # a vehicle: no step markers
            return convert.to_s(self._encoders.header.stamp) >= t_s - STAMP_TOLERANCE_S
        got = self._latest_s
        wanted = {"dvl": done.last_dvl, "ahrs": done.last_ahrs, "depth": done.last_depth,
                  "gps": done.last_gps}
        return (convert.to_s(done.header.stamp) >= t_s - STAMP_TOLERANCE_S
                and all(got[kind] >= convert.to_s(stamp) for kind, stamp in wanted.items()))

    def _on_fix(self, msg: Any) -> None:
        with self._cond:
            self._fix = msg
            self._cond.notify_all()

    def _on_encoders(self, msg: Any) -> None:
        reading = convert.msg_to_encoders(msg)
        with self._cond:
            self._encoders = msg
            self._encoder_reading = reading
            self._cond.notify_all()

    def _on_status(self, msg: Any) -> None:
        failed = tuple(bool(b) for b in msg.failed)
        with self._cond:
            self._status = msg
            if failed != self._failed:        # a new tuple only on a change: the stack compares identity
                self._failed = failed
            if not self._names:
                self._names = tuple(msg.names)
            self._cond.notify_all()

    def _on_image_frame(self, msg: Any) -> None:
        with self._cond:
            self._image_frames[int(msg.trigger_id)] = msg
            self._cond.notify_all()

    def _on_image(self, msg: Any, camera: str) -> None:
        try:
            image = convert.msg_to_image(msg)
        except ValueError as exc:
            self.ros.rospy.logwarn(f"camera image refused: {exc}")
            return
        with self._cond:
            self._images[camera].append(image)
            self._cond.notify_all()

    def _on_frame(self, msg: Any) -> None:
        with self._cond:
            self._frames[int(msg.trigger_id)] = msg
            self._cond.notify_all()

    def _wait_connected(self, timeout_s: float, uri: str) -> None:
        needed = ((topics.INITIAL_FIX, lambda: self._fix), (topics.ARM_ENCODERS, lambda: self._encoders),
                  (topics.THRUSTER_STATUS, lambda: self._status))
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                missing = [t for t, got in needed if got() is None]
                if not missing:
                    return
                left_s = deadline - time.monotonic()
                if left_s <= 0:
                    raise CommandLineError(
                        f"--vehicle ros --ros-mode devices: nothing on {missing[0].resolve(self.namespace)} "
                        f"within {timeout_s:g} s from the ROS master at {uri}; is the vehicle (or `iauv sim "
                        f"--ros --ros-mode devices`) running, under that namespace (--ros-namespace)?")
                self._cond.wait(timeout=min(left_s, 0.1))

    def _wait_subscribed(self, timeout_s: float) -> None:
        """Until the vehicle subscribes to every command topic: a message published before the connection
        is made is lost, and the first thruster setpoints start the served stub's clock."""
        pubs = (self._pub_thrusters, self._pub_joints, self._pub_jaw, self._pub_zero, self._pub_trigger)
        deadline = time.monotonic() + timeout_s
        while any(p.get_num_connections() == 0 for p in pubs):
            if time.monotonic() > deadline:
                missing = next(p for p in pubs if p.get_num_connections() == 0)
                raise CommandLineError(f"--vehicle ros --ros-mode devices: the vehicle does not subscribe to "
                                       f"{missing.resolved_name} within {timeout_s:g} s")
            time.sleep(0.02)

    # -- what the stack is built with ------------------------------------------------------------------
    def initial_fix(self) -> tuple[Array, float]:
        """The acoustic fix the filter starts from: position (NED, m) and its error per axis (m)."""
        fix = self._fix
        return np.array([fix.north, fix.east, fix.depth], dtype=float), float(fix.std)

    # -- RawDevices ------------------------------------------------------------------------------------
    def now_s(self) -> float:
        """The devices' time: the step the stack last sensed (:meth:`wait_for_step`), as in process, where
        the stack's time is the simulation's; ROS time before the first step."""
        return self.clock.now_s() if self._step_s is None else self._step_s

    def set_thruster_setpoints(self, setpoints: Array) -> None:
        self._setpoints = np.asarray(setpoints, dtype=float).copy()
        self._pub_thrusters.publish(convert.setpoints_to_msg(self.ros, self.msgs, self.now_s(), setpoints))
        self._sent_setpoints = True

    def thruster_failures(self) -> tuple[bool, ...]:
        return self._failed

    def thruster_names(self) -> tuple[str, ...]:
        return self._names

    def set_joint_velocities(self, qdot_radps: Array) -> None:
        names = list(self._encoders.names)
        self._pub_joints.publish(convert.joint_command_to_msg(self.ros, self.now_s(), names, qdot_radps))
        self._sent_joints = True

    def acted(self) -> None:
        """The end of the stack's ``act()`` for the step at ``now_s()``, on both command topics (so that it
        arrives after the commands of that step): the held setpoints sent again (they renew at the
        vehicle like new ones) and, where no joint command was sent, a joint command without velocities,
        which commands nothing. A simulator waits for these before it steps (``docs/ros.md``)."""
        t_s = self.now_s()
        if not self._sent_setpoints and self._setpoints is not None:
            self._pub_thrusters.publish(convert.setpoints_to_msg(self.ros, self.msgs, t_s, self._setpoints))
        if not self._sent_joints:
            self._pub_joints.publish(convert.joint_command_to_msg(self.ros, t_s, list(self._encoders.names),
                                                                  np.zeros(0)))
        self._sent_setpoints = self._sent_joints = False

    def set_jaw(self, closed: bool) -> None:
        self._pub_jaw.publish(self.ros.std_msgs.Bool(data=bool(closed)))

    def read_joint_encoders(self) -> JointEncoderReading:
        with self._cond:
            reading = self._encoder_reading
        assert reading is not None       # waited for in the constructor
        return reading

    def zero_joint_encoders(self) -> None:
        """The drivers' initialisation; waits until a reading taken after it arrives (RuntimeError when it
        does not within :data:`ZERO_TIMEOUT_S` of wall time)."""
        zero_id = int.from_bytes(os.urandom(4), "little") or 1
        self._pub_zero.publish(self.ros.std_msgs.UInt32(data=zero_id))
        deadline = time.monotonic() + ZERO_TIMEOUT_S
        with self._cond:
            while int(self._encoders.zero_id) != zero_id:
                left_s = deadline - time.monotonic()
                if left_s <= 0:
                    raise RuntimeError(f"the arm's drivers did not apply the initialisation within "
                                       f"{ZERO_TIMEOUT_S:g} s")
                self._cond.wait(timeout=left_s)

    def jaw_closed(self) -> bool:
        return bool(self._encoders.jaw_closed)

    def _take(self, box: deque) -> list:
        """The readings taken up to the step being sensed, oldest first; later ones wait for their step."""
        limit_s = np.inf if self._step_s is None else self._step_s + STAMP_TOLERANCE_S
        out = []
        with self._cond:
            while box and box[0].t_s <= limit_s:
                out.append(box.popleft())
            self._handed += len(out)
        return out

    def read_dvl(self) -> list[DvlReading]:
        return self._take(self._dvl)

    def read_ahrs(self) -> list[AhrsReading]:
        return self._take(self._ahrs)

    def read_depth(self) -> list[DepthReading]:
        return self._take(self._depth)

    def read_gps(self) -> list[GpsReading]:
        return self._take(self._gps)

    def readings_taken(self) -> int:
        """The readings received that are due by the step being sensed (handed over or waiting): the
        stack's cheap test for new ones. Readings of a later step that arrived early do not count yet."""
        return self._taken if self._step_s is None else self._due

    def capture(self, camera: str, looking_for: Sequence[DetectionKind]) -> list[CameraImage]:
        """One triggered frame of ``camera``'s images (``front``: one; ``stereo``: left and right, none
        during a blackout). Empty when the frame does not end within :data:`FRAME_TIMEOUT_S` of wall time."""
        marker, deadline = self._trigger(self._pub_image_trigger, self._image_frames, camera, looking_for)
        if marker is None:
            return []
        with self._cond:
            t_s = convert.to_s(marker.header.stamp)
            # The marker names the cameras whose images went out before it, on their own topics (none of
            # the stereo pair during a blackout): wait for those of its time.
            names = [n for n in str(marker.header.frame_id).split(",") if n in self._images]
            found: dict[str, CameraImage] = {}
            while True:
                for name in names:
                    for image in self._images[name]:
                        if abs(image.t_s - t_s) <= STAMP_TOLERANCE_S:
                            found[name] = image
                if len(found) == len(names):
                    break
                left_s = deadline - time.monotonic()
                if left_s <= 0:
                    break
                self._cond.wait(timeout=min(left_s, 0.05))
        return [found[name] for name in names if name in found]

    def read_detections(self, camera: str, kinds: Sequence[DetectionKind]) -> list[Detection | None]:
        """One triggered frame of ``camera``: per kind asked for, its detection or None."""
        frame, _ = self._trigger(self._pub_trigger, self._frames, camera, kinds)
        if frame is None:
            return [None for _ in kinds]
        found = {d.kind: d for d in (convert.msg_to_detection(m) for m in frame.detections)}
        return [found.get(kind) for kind in kinds]

    def _trigger(self, publisher: Any, answers: dict[int, Any], camera: str, kinds: Sequence[DetectionKind],
                 trigger_id: int | None = None) -> tuple[Any | None, float]:
        """Ask for a frame of ``camera`` (a trigger with a random non-zero id, or ``trigger_id``, on
        ``publisher``) and wait for the answer with that id to arrive in ``answers``: the answer (None
        after :data:`FRAME_TIMEOUT_S` of wall time) and the wall-clock deadline."""
        if trigger_id is None:
            trigger_id = int.from_bytes(os.urandom(4), "little") or 1
        msg = self.msgs.iauv.CameraTrigger()
        msg.header.stamp = convert.stamp(self.ros, self.now_s())
        msg.id = trigger_id
        msg.camera = camera
        msg.kinds = [k.value for k in kinds]
        publisher.publish(msg)
        deadline = time.monotonic() + FRAME_TIMEOUT_S
        with self._cond:
            while trigger_id not in answers:
                left_s = deadline - time.monotonic()
                if left_s <= 0:
                    return None, deadline
                self._cond.wait(timeout=left_s)
            return answers.pop(trigger_id), deadline

    def wait_for_step(self, t_s: float) -> None:
        """Begin sensing the step at ``t_s``: wait (at most :data:`STEP_WAIT_S` of wall time) until the
        step is complete (see the module docstring); from then on ``now_s()`` is ``t_s``
        and the readings handed over are those taken up to it. An executive that fell behind (a slow first
        cycle, a loaded machine) so works through the steps in order, as in process, however far ROS time
        has run ahead; only the frames it triggers meanwhile are of the vehicle's present."""
        deadline = time.monotonic() + STEP_WAIT_S
        with self._cond:
            while not self._step_complete(t_s):
                left_s = deadline - time.monotonic()
                if left_s <= 0:
                    break
                self._cond.wait(timeout=left_s)
            self._step_s = float(t_s)
            limit_s = self._step_s + STAMP_TOLERANCE_S
            self._due = self._handed + sum(sum(1 for r in box if r.t_s <= limit_s)
                                           for box in (self._dvl, self._ahrs, self._depth, self._gps))


class Stack(Protocol):
    """What :class:`StackCycle` needs of :class:`iauv.stack.vehicle.VehicleStack`."""

    navigation: Any

    def act(self) -> None: ...

    def sense(self) -> None: ...

    def surface(self) -> None: ...


class StackCycle:
    """The runner's ``simulation`` in devices mode: advancing is running the stack's cycles up to the next
    tick in ROS time. There is no truth on the wire and faults cannot be injected from the executive."""

    def __init__(self, stack: Stack, devices: RosDevices) -> None:
        self.stack = stack
        self.devices = devices
        self._k: int | None = None           # the step last sensed

    def advance(self, dt_s: float) -> None:
        """The cycles up to the next tick, ``dt_s`` of step time after the last one. The step at k is at
        ``k * CYCLE_S``, as the stub's clock counts its steps (so the stack and the behaviours see the
        same times as in process). An executive behind ROS time (a served stub running on without it, a
        loaded machine) does not wait while it catches up, ticking the tree at its rate in step time; one
        more than :data:`MAX_LAG_S` behind jumps to the present step (the readings of the steps in between
        are still fed to the filter, in order, at the next ``sense()``)."""
        clock = self.devices.clock
        now = clock.now_s()
        if self._k is None or now - self._k * CYCLE_S > MAX_LAG_S:
            self._k = int(round(now / CYCLE_S))
        for _ in range(max(1, int(round(dt_s / CYCLE_S)))):
            self.stack.act()
            self.devices.acted()
            self._k += 1
            t_s = self._k * CYCLE_S
            clock.wait_until(t_s - STAMP_TOLERANCE_S)     # ROS stamps are whole nanoseconds
            self.devices.wait_for_step(t_s)
            self.stack.sense()

    def truth(self) -> dict[str, Any]:
        return {}

    def inject(self, fault: Any) -> None:
        raise CommandLineError("faults cannot be injected over ROS: give the scenario to `iauv sim --ros`")

    def clear(self, fault: Any) -> None:
        self.inject(fault)


class DevicesVehicle:
    """The behaviour-side vehicle in devices mode: the stack's (``clock``, ``navigation``, ``perception``,
    ``motion``, ``arm``, ``events()``, ``docked()``, ``safe_stop()``), and a ``surface()`` that runs the
    stack's cycles while the stack ascends (it decides when the ascent ends:
    :meth:`iauv.stack.vehicle.VehicleStack.surface`) or until the clock stalls."""

    def __init__(self, stack: Any, devices: RosDevices) -> None:
        self.stack = stack
        self.devices = devices
        self.cycle = StackCycle(stack, devices)
        self.clock = stack.clock
        self.navigation = stack.navigation
        self.perception = stack.perception
        self.motion = stack.motion
        self.arm = stack.arm

    def now_s(self) -> float:
        return self.devices.now_s()

    def events(self) -> list[Any]:
        return self.stack.events()

    def docked(self) -> bool:
        return bool(self.stack.docked())

    def safe_stop(self) -> None:
        self.stack.safe_stop()

    def surface(self) -> None:
        self.stack.surface()
        clock = self.devices.clock
        while self.stack.surfacing and not clock.stalled():
            self.cycle.advance(0.1)
        self.stack.safe_stop()

    def close(self) -> None:
        self.devices.ros.rospy.signal_shutdown("iauv run finished")
