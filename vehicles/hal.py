"""The hardware abstraction interface: everything a behaviour may use, and the raw devices beneath it.

Two layers, so that the same estimators, perception and controllers run on the stub vehicle and on a real
one:

- **The behaviour side** (:class:`Vehicle`): navigation estimate, detections, motion requests in the cola2
  style, the arm, the clock and vehicle events. Behaviours see nothing else.
- **The device side** (:class:`RawDevices`): thruster setpoints out; DVL, AHRS, depth, GPS, camera images
  and joint encoders in, each stamped with the time it was taken. The stub (:mod:`iauv.vehicles.stub`)
  implements it by simulation; an adapter to a real Girona 500 would implement it over ROS topics
  (``docs/architecture.md``).

The vehicle stack (:class:`iauv.stack.vehicle.VehicleStack`) turns any :class:`RawDevices` into a
:class:`Vehicle`: the navigation filter, the controllers, the detectors and the arm's control run there,
once, for the stub and for a real vehicle alike.

A third, separate interface, :class:`SimulationControl`, belongs to simulations only: advancing time, the
true world state for reports and tests, and fault injection. No decision may use it.

Motion requests follow cola2's conventions (``docs/parameters.md``, "Motion requests"): each carries a 6-DoF
disable-axis mask ``[x, y, z, roll, pitch, yaw]`` (True = this request leaves that axis alone), a requester
name, a priority and an expiry. Requests are merged per DoF by priority; a request that is not renewed
expires, so a silent executive leaves the vehicle with zero thrust.
"""

from __future__ import annotations

import enum
import functools
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from iauv.geometry import Array
from iauv.vehicles.arm_kinematics import ArmConfig

# ---------------------------------------------------------------------------------------------------------
# Priorities (cola2)


class Priority(enum.IntEnum):
    TELEOP_LOW = 0
    SAFETY_LOW = 5
    NORMAL = 10
    SAFETY = 30
    TELEOP = 40
    SAFETY_HIGH = 50
    TELEOP_HIGH = 60


class RequestKind(enum.Enum):
    POSE = "pose"      # values: x, y, z (NED, m), roll, pitch, yaw (rad)
    TWIST = "twist"    # values: u, v, w (body, m/s), p, q, r (rad/s)
    WRENCH = "wrench"  # values: X, Y, Z (body, N), K, M, N (N m)


DOF_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")


@functools.cache          # behaviours ask for the same few masks every tick
def axes_mask(*free: str) -> tuple[bool, ...]:
    """A disable-axis mask that leaves only the named DoFs active: ``axes_mask("z", "yaw")``."""
    unknown = set(free) - set(DOF_NAMES)
    if unknown:
        raise ValueError(f"unknown axes {sorted(unknown)}; expected some of {DOF_NAMES}")
    return tuple(name not in free for name in DOF_NAMES)


@dataclass(frozen=True)
class MotionRequest:
    """One pose, twist or wrench request. ``disable_axis[i]`` True means this request ignores DoF i."""

    kind: RequestKind
    values: tuple[float, float, float, float, float, float]
    disable_axis: tuple[bool, bool, bool, bool, bool, bool]
    requester: str
    priority: int = Priority.NORMAL
    stamp_s: float = 0.0
    expiry_s: float = 0.3   # about three control periods at 10 Hz, as in cola2

    def active(self, now_s: float) -> bool:
        return now_s - self.stamp_s <= self.expiry_s


# ---------------------------------------------------------------------------------------------------------
# What behaviours read


@dataclass(frozen=True)
class LandmarkEstimate:
    """The mapped panel: its pose in the world (P in NED) and the 6 x 6 covariance of
    ``[lx, ly, lz, lphi, ltheta, lpsi]``. ``relative_position_covariance`` (3 x 3), where the filter gives
    it, is the covariance of the panel's position relative to the vehicle's, ``l - p``: in SLAM the absolute
    uncertainty never drops below the vehicle's own, but the relative one does, and docking needs it."""

    position_m: Array
    rpy_rad: Array
    covariance: Array
    relative_position_covariance: Array | None = None


@dataclass(frozen=True)
class NavigationEstimate:
    """The filter's current estimate. Position in NED, velocity in the body frame."""

    t_s: float
    position_m: Array            # x, y, z (NED)
    rpy_rad: Array               # roll, pitch, yaw (from the AHRS, as in the paper's filter)
    velocity_mps: Array          # u, v, w (body)
    angular_velocity_radps: Array  # p, q, r (body)
    position_covariance: Array   # 3 x 3
    velocity_covariance: Array   # 3 x 3
    landmark: LandmarkEstimate | None = None

    @property
    def yaw_rad(self) -> float:
        return float(self.rpy_rad[2])


class DetectionKind(enum.Enum):
    PANEL = "panel"
    VALVE = "valve"
    CONNECTOR = "connector"
    JAW_MARKER = "jaw_marker"


@dataclass(frozen=True)
class Detection:
    """One detection: the object's pose in the camera's optical frame, with its quality.

    ``covariance`` is 6 x 6 on ``[x, y, z, rx, ry, rz]`` of ``T_camera_object`` where the detector can say
    it, else None: the object's position in the camera frame and a small rotation vector about the camera
    axes (``R = exp([r]x) R_hat``). Not roll-pitch-yaw: a panel facing the camera sits at the ZYX gimbal
    lock of ``T_camera_object``. ``extras`` holds detector-specific results (``valve_angle_rad`` for the
    valve, ``inliers`` for the panel, ...).
    """

    kind: DetectionKind
    t_s: float
    camera: str                  # "front", "stereo_left", ...
    T_camera_object: Array       # 4 x 4
    covariance: Array | None = None
    quality: float = 1.0
    extras: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class ArmState:
    t_s: float
    joint_positions_rad: Array   # best estimate: hall-effect readings plus visual-servo offsets (eq. 14)
    hall_positions_rad: Array    # raw relative encoder readings after initialisation
    initialised: bool
    jaw_closed: bool
    at_limits: tuple[bool, ...]  # per joint, the stack's estimate: driven, yet its hall counts stand still


@dataclass(frozen=True)
class ArmGoalStatus:
    """The vehicle's arm control on a tool or joint request, from its current joint estimate.

    ``reached``: within the controller's tolerance (tool: the waypoint tolerance and, with a jaw target,
    the jaw tolerance; joints: the joint tolerance on every joint). ``stalled`` (tool requests): the last
    control update commanded no position joint, every joint's next minimum-speed step overshooting.
    ``position_error_m``: the estimated tool point's distance to the target (tool requests; 0 for joints);
    ``jaw_error_rad``: the jaw rotation's error (0 without a jaw target)."""

    requester: str
    kind: str                    # "tool" or "joints"
    reached: bool
    stalled: bool
    position_error_m: float
    jaw_error_rad: float


class VehicleEvent(enum.Enum):
    DOCKED = "docked"
    UNDOCKED = "undocked"
    FAULT = "fault"


@dataclass(frozen=True)
class Event:
    kind: VehicleEvent
    t_s: float
    detail: str = ""


# ---------------------------------------------------------------------------------------------------------
# The behaviour side


@runtime_checkable
class Clock(Protocol):
    def now_s(self) -> float: ...


@runtime_checkable
class Navigation(Protocol):
    def estimate(self) -> NavigationEstimate: ...

    def forget_panel(self) -> None:
        """Unmap the panel: its next detection maps it afresh. The remedy when the map is wrong (the panel
        is not where the map says, so the vehicle does not see it where it looks)."""
        ...


@runtime_checkable
class Perception(Protocol):
    def latest(self, kind: DetectionKind) -> Detection | None:
        """The most recent detection of that kind, or None if there has never been one."""
        ...

    def enable(self, kind: DetectionKind, enabled: bool) -> None:
        """Switch a detector on or off (detectors cost time; the executive runs only those it needs)."""
        ...


@runtime_checkable
class Motion(Protocol):
    def request(self, request: MotionRequest) -> None:
        """Send or renew a request; it expires ``request.expiry_s`` after ``request.stamp_s``."""
        ...

    def cancel(self, requester: str) -> None:
        """Drop every active request from ``requester`` at once."""
        ...

    def active_requests(self) -> list[MotionRequest]: ...


@runtime_checkable
class Arm(Protocol):
    """The arm. Three kinds of request, the latest of any kind replacing the one before, each expiring
    like motion requests (renew it every tick): joint velocities (the drivers directly), a tool-point
    target (the vehicle's resolved-rate control, eq. 16) and a joint target (a joint-space move). The
    vehicle runs the control of the last two at its arm control rate on its joint estimate (hall plus
    visual servoing, eq. 14) and reports on them through :meth:`goal_status`."""

    def state(self) -> ArmState: ...

    def request_joint_velocities(self, qdot_radps: Array, requester: str) -> None:
        """Joint velocities for the next control period; like motion requests they expire."""
        ...

    def request_tool(self, target_base_m: Array, requester: str, jaw_angle_rad: float | None = None) -> None:
        """Drive the tool point to ``target_base_m`` (arm base frame) with the resolved-rate law (eq. 16),
        the jaw rotation to ``jaw_angle_rad`` (None: held)."""
        ...

    def request_joints(self, q_rad: Array, requester: str) -> None:
        """Drive the joints to ``q_rad`` (joint-space move)."""
        ...

    def goal_status(self, requester: str) -> ArmGoalStatus | None:
        """How the last tool or joint request of ``requester`` is going (None: no such request)."""
        ...

    def set_jaw(self, closed: bool) -> None: ...

    def set_zero(self) -> None:
        """Initialisation: the current encoder readings become the joints' mechanical-limit angles."""
        ...

    def config(self) -> ArmConfig:
        """The arm's description: its kinematic model, joint limits and speeds, named poses, tolerances."""
        ...

    def camera_calibration(self) -> Array:
        """``^bM_c``, the stereo camera's pose in the arm base (4 x 4) the vehicle uses (eq. 15): from the
        jaw marker once :meth:`calibrate_camera` has run, else from the camera's mounting."""
        ...

    def calibrate_camera(self, since_s: float) -> Array:
        """Eq. (12), ``^bM_c = ^bM_e (^cM_m ^mM_e)^-1``, from the jaw-marker views taken since ``since_s``
        with the arm still; the vehicle's visual servoing uses it from then on. Returns it; raises
        RuntimeError when there is no view."""
        ...


@runtime_checkable
class Vehicle(Protocol):
    """What a behaviour is handed. ``events()`` returns events since the last call, oldest first."""

    clock: Clock
    navigation: Navigation
    perception: Perception
    motion: Motion
    arm: Arm

    def events(self) -> list[Event]: ...

    def docked(self) -> bool:
        """Whether the vehicle is docked (all probes seated), as the vehicle estimates it from what it
        senses."""
        ...

    def safe_stop(self) -> None:
        """Cancel every motion and arm request at once: zero thrust, arm still."""
        ...

    def surface(self) -> None:
        """Request an ascent to the surface (the safe action on failure when configured)."""
        ...


# ---------------------------------------------------------------------------------------------------------
# The device side


@dataclass(frozen=True)
class DvlReading:
    t_s: float
    velocity_mps: Array          # u, v, w (body)
    std_mps: float


@dataclass(frozen=True)
class AhrsReading:
    t_s: float
    rpy_rad: Array
    angular_velocity_radps: Array
    std_rad: float


@dataclass(frozen=True)
class DepthReading:
    t_s: float
    depth_m: float
    std_m: float


@dataclass(frozen=True)
class GpsReading:
    t_s: float
    north_east_m: Array          # x, y (NED)
    std_m: float


@dataclass(frozen=True)
class CameraImage:
    t_s: float
    camera: str
    image: np.ndarray            # H x W x 3 uint8 (BGR), or H x W uint8


@dataclass(frozen=True)
class JointEncoderReading:
    t_s: float
    hall_counts_rad: Array       # relative: offset by an unknown zero until initialised


@runtime_checkable
class RawDevices(Protocol):
    """Raw sensors and actuators of one vehicle, as its drivers give them.

    Each ``read_dvl/ahrs/depth/gps`` returns the readings taken since the last call, oldest first.
    Cameras are pulled: :meth:`capture` gives the camera's current frame(s) when the stack's detectors
    want one. A simulated device may instead deliver the detections themselves as a sensor
    (:meth:`read_detections`, the stub's ``--perception model``); a real vehicle returns none there.
    """

    def now_s(self) -> float: ...

    # -- actuators
    def set_thruster_setpoints(self, setpoints: Array) -> None:
        """One setpoint per thruster in [-1, 1], held until the next call."""
        ...

    def thruster_failures(self) -> tuple[bool, ...]:
        """The thruster drivers' fault flags, one per thruster (True = failed)."""
        ...

    def thruster_names(self) -> tuple[str, ...]: ...

    def set_joint_velocities(self, qdot_radps: Array) -> None:
        """Joint velocities for the arm's drivers (rad/s; zeros stop the arm)."""
        ...

    def set_jaw(self, closed: bool) -> None: ...

    # -- the arm's sensors
    def read_joint_encoders(self) -> JointEncoderReading:
        """The arm's hall-effect encoders now (a driver's latest reading)."""
        ...

    def zero_joint_encoders(self) -> None:
        """The drivers' initialisation: the current counts become each joint's initialisation-limit value
        (right only when every joint is pressed against that limit, as the paper's procedure ensures)."""
        ...

    def jaw_closed(self) -> bool:
        """The jaw's end-of-travel switch: True once fully closed."""
        ...

    # -- navigation sensors
    def read_dvl(self) -> list[DvlReading]: ...

    def read_ahrs(self) -> list[AhrsReading]: ...

    def read_depth(self) -> list[DepthReading]: ...

    def read_gps(self) -> list[GpsReading]: ...

    def readings_taken(self) -> int:
        """How many navigation readings the sensors have delivered so far: a cheap test for new ones (a
        real adapter counts the messages it received)."""
        ...

    # -- cameras
    def capture(self, camera: str, looking_for: Sequence[DetectionKind]) -> list[CameraImage]:
        """The current frame of ``camera`` (``"front"``; ``"stereo"`` gives ``stereo_left`` and, when a
        valve is looked for, ``stereo_right``). ``looking_for`` says what the frame will be searched for:
        a simulated device may skip a frame in which none of it can be found; a real one ignores it."""
        ...

    def read_detections(self, camera: str, kinds: Sequence[DetectionKind]) -> list[Detection | None]:
        """Detections delivered by the device itself (a simulated detection sensor), one per kind asked
        for (None: not detected), or none at all (an empty list) from a device without such a sensor."""
        ...


@runtime_checkable
class CameraFeed(Protocol):
    """Optional: the image each camera last took, as the detectors saw it. For displays and logs only; a
    behaviour never reads images (it reads detections)."""

    def latest_images(self) -> list[CameraImage]: ...


@runtime_checkable
class SimulationControl(Protocol):
    """What a simulation offers besides the vehicle: its time, its truth and its faults. Runners, reports
    and tests use it; behaviours, the stack, controllers, estimators and detectors never do."""

    def advance(self, dt_s: float) -> None:
        """Advance the simulation by ``dt_s`` (several fixed physics steps)."""
        ...

    def truth(self) -> dict:
        """The true world state (vehicle, panel objects, contact) as plain JSON-able data."""
        ...

    def inject(self, fault: Any) -> None:
        """Start a scenario fault now."""
        ...

    def clear(self, fault: Any) -> None:
        """End a fault started by :meth:`inject` (a no-op if it is not active)."""
        ...
