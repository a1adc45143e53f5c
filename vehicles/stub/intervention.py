"""The stub's intervention world: the arm, its visual-servo joint estimate, the quarter-turn valve and the
hot-stab connector on the panel's lower faces, and the stereo detections of them (paper secs. V-VII).

:class:`Intervention` is built by :class:`vehicles.stub.vehicle.StubVehicle`, which calls, every physics
step, ``command_arm(qdot or None)`` then ``step(dt_s)``, and at the stereo camera's rate ``detect(t_s,
enabled_kinds, blackout)``. Behaviours reach it only through the vehicle's arm (``arm_state``,
``set_jaw``, ``set_zero``) and its detections; ``truth()`` is for summaries and tests.

What it simulates:

- **The arm** (:class:`vehicles.stub.arm.StubArm`: drivers' speed shaping, relative hall encoders through
  the piston transmission, a true kinematics that differs slightly from the nominal model).
- **Visual servoing** (sec. VI): a :class:`estimators.visual_servo.VisualServoJointEstimator` whose
  camera-to-base transform ``^bM_c`` comes from the layout (``inv(T_body_arm_base) T_body_stereo``; the
  stub's mounts are exact, so this is the calibration of eq. 12 without its error). Every jaw-marker
  detection refreshes the joint offsets (eqs. 13-14); ``arm_state().joint_positions_rad`` is the hall
  readings plus the offsets.
- **The valve**: it turns with the jaw rotation while the V-shaped tool point is within
  ``valve.engage_tolerance_m`` of the valve's centre and the vehicle is docked, between its stops at the
  initial angle and the initial angle plus ``turn_angle_rad``. A stuck valve (``valve.stuck`` or an active
  ``valve_stuck`` fault), or one at a stop, stalls the jaw rotation.
- **The hot stab**: plugged in its receptacle at start (``connector.plugged``). Closing the jaw with the
  tool point within ``grasp_tolerance_m`` of the handle's grasp point grasps it, wherever on the handle
  the tool is (the grip then holds). In the receptacle it slides along the receptacle's axis only, follows
  the tool's motion along that axis, and is free once pulled out by ``unplug_distance_m``; pushed against
  the bottom of the receptacle it stops the arm. A free stab moves with the tool, and so with the vehicle.
  Brought back with its axis within ``receptacle_mouth_radius_m`` of the receptacle's (the funnel's capture
  radius) it enters the funnel, is guided onto the axis and is plugged once pushed to within
  ``seat_tolerance_m`` of the seat; brought back farther off the axis it hits the panel face and the arm
  stalls. Opening the jaw releases it: a plugged or half-inserted stab stays, a free one falls (it is
  lost).
- **Stereo detections**: in ``images`` mode both images are rendered (:class:`StereoCamera`, with the
  arm's capsules as occluders, the jaw marker, the valve's angle and the stab) and the valve and marker
  detectors run on them; in ``model`` mode :class:`perception.modelled.ModelledPerception` gives them from
  the true poses. The panel's marker is reported as the ``connector`` detection (the connector follows
  from its static transform).

Objects live in the panel frame P, which moves with ``vehicle.world.T_world_panel``; the tool's pose in P
uses the vehicle's true pose. ``receptacle_offset_m`` (P frame, default zero) displaces the true
receptacle from where the panel's marker and its measured static transform put it: a calibration error of
that transform, used to test plugging failures.

Simplifications: contacts are kinematic (no forces, no compliance): the valve's handle is engaged by
distance alone, whatever the V notch's orientation; a grasped stab in its receptacle follows only the
tool's motion along the axis; a stuck valve, or a stab against the panel face or the bottom of its
receptacle, stops the arm at once. There is no collision between the arm and the panel or the vehicle.
The camera calibration is exact.
"""

from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from iauv.errors import ConfigError
from iauv.estimators.visual_servo import VisualServoJointEstimator
from iauv.geometry import Array, inv_T, pose_to_T
from iauv.perception.markers import T_panel_connector, marker_corners_m
from iauv.vehicles.arm_kinematics import N_JOINTS, ArmKinematics, load_arm_config
from iauv.vehicles.hal import ArmState, Detection, DetectionKind
from iauv.vehicles.layout import CONFIG_DIR, Positive, Strict, T_body_arm_base, T_body_stereo
from iauv.vehicles.stub.arm import StubArm
from iauv.yamlsrc import load_yaml, validate

if TYPE_CHECKING:
    from iauv.vehicles.stub.vehicle import StubVehicle

VALVE_STUCK = "valve_stuck"
FACE_HALF_SIZE_M = 0.3     # the lower panels' extent around the receptacle (stereo_camera.py draws ~0.3 m)


class InterventionWorldConfig(Strict):
    """The ``world`` section of ``vehicles/config/intervention.yaml``: the stub's contact model."""

    grasp_offset_m: Positive
    grasp_tolerance_m: Positive
    seat_tolerance_m: Positive
    servo_max_jump_rad: Positive
    drop_depth_m: Positive


@lru_cache(maxsize=4)
def _load(path: str) -> InterventionWorldConfig:
    doc = load_yaml(path, error=ConfigError)
    if not isinstance(doc.data, dict) or "world" not in doc.data:
        raise doc.error(ConfigError, "missing section 'world'")
    return validate(InterventionWorldConfig, doc, error=ConfigError, data=doc.data["world"],
                    prefix=("world",))


def load_intervention_world_config(path: str | Path | None = None) -> InterventionWorldConfig:
    """The ``world`` section of ``vehicles/config/intervention.yaml`` (or of another file of that form)."""
    return _load(str(path or CONFIG_DIR / "intervention.yaml"))


_STILL = np.zeros(N_JOINTS)
_STILL.flags.writeable = False


class _Arm(StubArm):
    """The stub arm, with what contacts need (undoing a step the world does not allow) and a cheap step
    while it stands still."""

    def step(self, dt_s: float) -> bool:
        """As :meth:`StubArm.step`; returns False (and only advances the clock) when nothing moves: no
        command (or an expired one) and the jaw at its target."""
        if self.idle_step(dt_s):
            return False
        super().step(dt_s)
        return True

    def idle_step(self, dt_s: float) -> bool:
        """If nothing moves this step, advance the clock only and return True; else do nothing and return
        False."""
        if self._jaw != self._jaw_target or dt_s <= 0.0:
            return False
        stale = self._t - self._cmd_t > self.cfg.command_timeout_s + 1e-12
        if not stale and self._cmd.any():
            return False
        self._t += dt_s
        if self._qdot is not _STILL:
            self._qdot = _STILL          # shared and never written in place (every update assigns anew)
        return True

    def hold_joints(self, q_rad: ArrayLike, dt_s: float) -> None:
        """Put the joints back at ``q_rad`` (a stalled motion); the applied velocity becomes the change."""
        q = np.asarray(q_rad, dtype=float).reshape(N_JOINTS)
        if dt_s > 0.0:
            self._qdot = self._qdot + (q - self._q) / dt_s
        self._q = q.copy()


# Connector states.
PLUGGED, IN_FUNNEL, FREE, DROPPED = "plugged", "in_funnel", "free", "dropped"


class Intervention:
    """The arm and the intervention objects of one stub vehicle (see the module docstring)."""

    def __init__(self, vehicle: StubVehicle, rng: np.random.Generator,
                 config: InterventionWorldConfig | None = None) -> None:
        self._v = vehicle
        self.cfg = config or load_intervention_world_config()
        rng_arm, self._rng_stereo = rng.spawn(2)
        self.arm_cfg = load_arm_config()
        self.arm = _Arm(self.arm_cfg, rng_arm)
        self.kin = ArmKinematics(self.arm_cfg)          # the nominal model, as the vehicle's software has
        self.panel = vehicle.config.panel
        self.layout = vehicle.config.layout
        self.T_body_base = T_body_arm_base(self.layout)
        self.T_body_left = T_body_stereo(self.layout, "left")
        self.T_base_camera = inv_T(self.T_body_base) @ self.T_body_left     # ^bM_c from the layout
        self.estimator = VisualServoJointEstimator(self.kin, self.T_base_camera, self.arm_cfg.T_marker_ee(),
                                                   max_jump_rad=self.cfg.servo_max_jump_rad)
        # The valve.
        v = self.panel.valve
        self.valve_angle_rad = float(v.initial_angle_rad)
        self._valve_stops = (min(v.initial_angle_rad, v.initial_angle_rad + v.turn_angle_rad),
                             max(v.initial_angle_rad, v.initial_angle_rad + v.turn_angle_rad))
        self._valve_centre_P = np.asarray(v.position_m, dtype=float)
        self._stuck_faults: list[tuple[Any, float]] = []   # (fault, the world time it ends)
        # The hot stab: its pose in P while not held (the seat when plugged), in the tool frame while held.
        self.receptacle_offset_m = np.zeros(3)
        self._T_P_seat_nominal = T_panel_connector(self.panel)
        self.connector_state = PLUGGED if self.panel.connector.plugged else FREE
        self.connector_held = False
        self._T_P_conn = self._T_P_seat_nominal.copy()
        self._T_tool_conn: Array | None = None
        self._T_world_dropped: Array | None = None
        self._was_closed = self.arm.jaw_closed
        # Readings.
        self._reading: Any = self.arm.read_encoders()
        self._last_reading: Any = self._reading   # kept when the arm moves; what truth() reports from
        self.servo_updates = 0
        self._stereo_camera: Any = None
        self._valve_detector: Any = None
        self._marker_detector: Any = None

    # ------------------------------------------------------------------------------------------------------
    # Geometry

    @property
    def T_P_seat(self) -> Array:
        """The true receptacle seat in P (the nominal one plus ``receptacle_offset_m``)."""
        T = self._T_P_seat_nominal.copy()
        T[:3, 3] += self.receptacle_offset_m
        return T

    def T_panel_body(self) -> Array:
        """The vehicle's true pose in P."""
        world = self._v.world
        return world.T_panel_world @ world.T_world_body()

    def T_panel_tool(self, T_P_body: Array | None = None) -> Array:
        """The tool point's true pose in P (z along the forearm)."""
        T_P_body = self.T_panel_body() if T_P_body is None else T_P_body
        return T_P_body @ self.T_body_base @ self.arm.T_base_tool()

    def T_P_connector(self) -> Array:
        """The hot stab's true pose in P (origin at the receptacle's mouth when plugged, x along its axis)."""
        if self.connector_state == DROPPED and self._T_world_dropped is not None:
            return self._v.world.T_panel_world @ self._T_world_dropped
        if self.connector_held and self.connector_state == FREE and self._T_tool_conn is not None:
            return self.T_panel_tool() @ self._T_tool_conn
        return self._T_P_conn

    @property
    def valve_stuck(self) -> bool:
        now_s = self._v.world.t_s + 1e-9
        return bool(self.panel.valve.stuck or any(ends_s > now_s for _, ends_s in self._stuck_faults)
                    or self._v.world.fault_active(VALVE_STUCK))

    # ------------------------------------------------------------------------------------------------------
    # Called by the vehicle every physics step

    def command_arm(self, qdot_radps: ArrayLike | None) -> None:
        """The active joint-velocity request, or None (no request: the arm stands still)."""
        self.arm.set_joint_velocities(np.zeros(N_JOINTS) if qdot_radps is None else qdot_radps)

    def step(self, dt_s: float) -> None:
        docked = bool(self._v.world.docked)
        if not (self.connector_held and docked) and self.arm.idle_step(dt_s):
            return                       # the usual case: an idle arm, nothing to update
        q_prev = self.arm.q_true_rad
        moved = self.arm.step(dt_s)
        if not moved and not (self.connector_held and docked):
            return                       # nothing moved: the encoders read as before, no contact changes
        T_P_body = self.T_panel_body()
        T_P_tool = self.T_panel_tool(T_P_body)
        self._valve(q_prev, T_P_tool, docked, dt_s)
        self._connector(q_prev, T_P_body, T_P_tool, docked, dt_s)
        self._reading = None             # read on demand

    def _valve(self, q_prev: Array, T_P_tool: Array, docked: bool, dt_s: float) -> None:
        dq4 = float(self.arm.q_true_rad[3] - q_prev[3])
        if dq4 == 0.0 or not docked:
            return
        reach_m = float(np.linalg.norm(T_P_tool[:3, 3] - self._valve_centre_P))
        if reach_m > self.panel.valve.engage_tolerance_m:
            return
        lo, hi = self._valve_stops
        applied = 0.0 if self.valve_stuck else float(np.clip(self.valve_angle_rad + dq4, lo, hi)
                                                      - self.valve_angle_rad)
        self.valve_angle_rad += applied
        if applied != dq4:                       # the handle stops the jaw rotation
            q = self.arm.q_true_rad
            q[3] = q_prev[3] + applied
            self.arm.hold_joints(q, dt_s)

    def _connector(self, q_prev: Array, T_P_body: Array, T_P_tool: Array, docked: bool, dt_s: float) -> None:
        w = self.cfg
        closed = self.arm.jaw_closed
        if closed and not self._was_closed and not self.connector_held and docked \
                and self.connector_state != DROPPED:
            T_P_conn = self.T_P_connector()
            grasp = T_P_conn[:3, 3] - w.grasp_offset_m * T_P_conn[:3, 0]
            if float(np.linalg.norm(T_P_tool[:3, 3] - grasp)) <= w.grasp_tolerance_m:
                self.connector_held = True
                self._T_tool_conn = inv_T(T_P_tool) @ T_P_conn
        if not closed and self.connector_held:                       # released
            self.connector_held = False
            if self.connector_state == FREE and self._T_tool_conn is not None:
                T_world_conn = self._v.world.T_world_panel @ T_P_tool @ self._T_tool_conn
                T_world_conn[2, 3] += w.drop_depth_m
                self._T_world_dropped = T_world_conn
                self.connector_state = DROPPED
            self._T_tool_conn = None
        self._was_closed = closed
        if not self.connector_held or self._T_tool_conn is None:
            return

        seat = self.T_P_seat
        axis = seat[:3, 0]
        wanted = T_P_tool @ self._T_tool_conn                         # where the grasp would take the stab
        d = wanted[:3, 3] - seat[:3, 3]
        axial = float(d @ axis)
        lateral = float(np.linalg.norm(d - axial * axis))
        depth = self.panel.connector.unplug_distance_m
        if self.connector_state in (PLUGGED, IN_FUNNEL):
            if axial < -depth:                                        # pulled out of the receptacle
                self.connector_state = FREE
                return
            if axial > 0.0:
                # The stab against the bottom of the receptacle: the arm cannot push it further.
                self.arm.hold_joints(q_prev, dt_s)
                T_P_tool = self.T_panel_tool(T_P_body)
                axial = min(0.0, float(((T_P_tool @ self._T_tool_conn)[:3, 3] - seat[:3, 3]) @ axis))
            # In the receptacle the stab slides along its axis only.
            self._T_P_conn = seat.copy()
            self._T_P_conn[:3, 3] += axial * axis
            self.connector_state = PLUGGED if axial >= -w.seat_tolerance_m else IN_FUNNEL
            return
        # FREE, held: does it reach the receptacle?
        if axial > -depth:
            if lateral <= self.panel.connector.receptacle_mouth_radius_m and docked:
                self.connector_state = IN_FUNNEL          # captured by the funnel, guided onto the axis
                self._T_P_conn = seat.copy()
                self._T_P_conn[:3, 3] += min(0.0, axial) * axis
                self._T_tool_conn = inv_T(T_P_tool) @ self._T_P_conn
            elif lateral < FACE_HALF_SIZE_M:
                # The stab's tip against the panel face beside the mouth: the arm cannot go on.
                self.arm.hold_joints(q_prev, dt_s)
        if self.connector_state == FREE:
            self._T_P_conn = T_P_tool @ self._T_tool_conn

    # ------------------------------------------------------------------------------------------------------
    # The arm as the vehicle's software sees it

    def _encoders(self) -> Any:
        if self._reading is None:
            self._reading = self._last_reading = self.arm.read_encoders()
        return self._reading

    def arm_state(self) -> ArmState:
        r = self._encoders()
        hall = np.asarray(r.hall_counts_rad, dtype=float)
        joints = self._joint_estimate(hall)
        return ArmState(t_s=float(self._v.world.t_s), joint_positions_rad=joints,
                        hall_positions_rad=hall.copy(), initialised=self.arm.initialised,
                        jaw_closed=self.arm.jaw_closed, at_limits=tuple(r.at_limits))

    def _joint_estimate(self, hall: Array) -> Array:
        return self.estimator.joints(hall) if self.arm.initialised else hall.copy()

    def set_jaw(self, closed: bool) -> None:
        self.arm.set_jaw(bool(closed))

    def set_zero(self) -> None:
        """Initialise the encoders (raises :class:`vehicles.stub.arm.ArmNotAtLimitsError` if a joint is not
        against a limit); the visual-servo offsets are forgotten."""
        self.arm.set_zero()
        self.estimator.reset()
        self._reading = self._last_reading = self.arm.read_encoders()

    # ------------------------------------------------------------------------------------------------------
    # Stereo detections

    def _T_world_left(self) -> Array:
        return self._v.world.T_world_body() @ self.T_body_left

    def _T_world_jaw_marker(self) -> Array:
        return self._v.world.T_world_body() @ self.T_body_base @ self.arm.T_base_jaw_marker()

    def detect(self, t_s: float, enabled_kinds: set[DetectionKind], blackout: bool) -> list[Detection]:
        """Detections of the enabled stereo kinds in the current frame (none in a blackout). A jaw-marker
        detection also refreshes the visual-servo offsets, unless the jaw-marker detector is dropped out."""
        if blackout:
            return []
        kinds = [k for k in (DetectionKind.VALVE, DetectionKind.CONNECTOR, DetectionKind.JAW_MARKER)
                 if k in enabled_kinds]
        if not kinds:
            return []
        if self._v.options.perception == "images":
            found = self._detect_images(t_s, kinds)
        else:
            found = self._detect_modelled(t_s, kinds)
        out = [d for d in found if d is not None]
        for det in out:
            if det.kind == DetectionKind.JAW_MARKER and self.arm.initialised \
                    and not self._v.world.fault_active("detection_dropout", detector="jaw_marker"):
                if self.estimator.update(det.T_camera_object, self._encoders().hall_counts_rad, t_s):
                    self.servo_updates += 1
        return out

    def _detect_modelled(self, t_s: float, kinds: list[DetectionKind]) -> list[Detection | None]:
        model = self._v._modelled
        rng = self._rng_stereo
        T_left = self._T_world_left()
        T_world_panel = self._v.world.T_world_panel
        out: list[Detection | None] = []
        for kind in kinds:
            if kind == DetectionKind.VALVE:
                out.append(model.valve(T_left, T_world_panel, self.valve_angle_rad, t_s, rng))
            elif kind == DetectionKind.CONNECTOR:
                out.append(model.connector(T_left, T_world_panel, t_s, rng))
            else:
                out.append(model.jaw_marker(T_left, self._T_world_jaw_marker(), t_s, rng))
        return out

    def _jaw_marker_in_view(self) -> bool:
        """Whether the jaw marker's four corners are in front of the left camera and inside its image,
        with its printed face towards the camera: if not, the marker detector cannot find it."""
        T_camera_marker = inv_T(self._T_world_left()) @ self._T_world_jaw_marker()
        if float(T_camera_marker[:3, 2] @ T_camera_marker[:3, 3]) >= 0.0:     # seen from behind
            return False
        corners = marker_corners_m(self.arm_cfg.marker.size_m) @ T_camera_marker[:3, :3].T \
            + T_camera_marker[:3, 3]
        if np.any(corners[:, 2] <= 0.05):
            return False
        intr = self._v.cameras.stereo.intrinsics()
        uv = corners @ intr.K.T
        uv = uv[:, :2] / uv[:, 2:3]
        return bool(np.all((uv[:, 0] >= 0) & (uv[:, 0] <= intr.width - 1)
                           & (uv[:, 1] >= 0) & (uv[:, 1] <= intr.height - 1)))

    def _detect_images(self, t_s: float, kinds: list[DetectionKind]) -> list[Detection | None]:
        if self._stereo_camera is None:
            from iauv.perception.markers import MarkerDetector
            from iauv.perception.valve import ValveDetector
            from iauv.vehicles.stub.stereo_camera import StereoCamera

            cams = self._v.cameras
            self._stereo_camera = StereoCamera(cams, self.panel, self.layout)
            self._valve_detector = ValveDetector(self.panel.valve, cams.stereo.intrinsics(),
                                                 self.layout.stereo_camera.baseline_m)
            self._marker_detector = MarkerDetector(self.panel.marker.dictionary, cams.stereo.intrinsics())
        from iauv.vehicles.stub.stereo_camera import StereoScene

        if kinds == [DetectionKind.JAW_MARKER] and not self._jaw_marker_in_view():
            return []                    # nothing to find: skip rendering (a shortcut, not a detection)
        eta = self._v.world.state.eta
        T_world_body = pose_to_T(eta[:3], eta[3:])
        T_world_panel = self._v.world.T_world_panel
        T_world_base = T_world_body @ self.T_body_base
        plugged = self.connector_state == PLUGGED and not np.any(self.receptacle_offset_m)
        scene = StereoScene(
            T_world_panel=T_world_panel, valve_angle_rad=self.valve_angle_rad,
            connector_T_world=None if plugged else T_world_panel @ self.T_P_connector(),
            T_world_jaw_marker=T_world_base @ self.arm.T_base_jaw_marker(),
            arm_segments=[(T_world_base[:3, :3] @ p0 + T_world_base[:3, 3], T_world_base[:3, :3] @ p1
                           + T_world_base[:3, 3], r) for p0, p1, r in self.arm.segments_base()])
        cam = self._stereo_camera
        left = cam._render_one(cam.T_world_camera(T_world_body, "left"), scene, self._rng_stereo)
        # The right image only serves the valve detector.
        right = (cam._render_one(cam.T_world_camera(T_world_body, "right"), scene, self._rng_stereo)
                 if DetectionKind.VALVE in kinds else None)
        out: list[Detection | None] = []
        for kind in kinds:
            if kind == DetectionKind.VALVE:
                out.append(self._valve_detector.detect(left, right, t_s))
            elif kind == DetectionKind.CONNECTOR:
                m = self.panel.marker
                out.append(self._marker_detector.detect(left, t_s, m.id, m.size_m, DetectionKind.CONNECTOR))
            else:
                m = self.arm_cfg.marker
                out.append(self._marker_detector.detect(left, t_s, m.id, m.size_m, DetectionKind.JAW_MARKER))
        return out

    # ------------------------------------------------------------------------------------------------------
    # Faults and truth

    def handles(self, fault: Any) -> bool:
        return getattr(fault, "kind", None) == VALVE_STUCK

    def inject(self, fault: Any) -> None:
        """Hold the valve from now, for the fault's ``duration_s`` (None: until cleared)."""
        if not any(f is fault for f, _ in self._stuck_faults):
            duration_s = getattr(fault, "duration_s", None)
            ends_s = self._v.world.t_s + duration_s if duration_s is not None else math.inf
            self._stuck_faults.append((fault, ends_s))

    def clear(self, fault: Any) -> None:
        self._stuck_faults = [(f, e) for f, e in self._stuck_faults if f is not fault]

    def truth(self) -> dict[str, Any]:
        v = self.panel.valve
        T_P_conn = self.T_P_connector()
        T_world_conn = self._v.world.T_world_panel @ T_P_conn
        seat = self.T_P_seat
        T_P_tool = self.T_panel_tool()
        # The estimate from the last encoder reading taken: truth() must not take a reading itself, which
        # would draw encoder noise and make a recorded run (truth sampled every second) differ from the
        # same run unrecorded.
        q_est = self._joint_estimate(np.asarray(self._last_reading.hall_counts_rad, dtype=float))
        turned = abs(self.valve_angle_rad - v.initial_angle_rad) >= abs(v.turn_angle_rad) - math.radians(2.0)
        return {
            "valve": {"angle_rad": self.valve_angle_rad, "turned": bool(turned), "stuck": self.valve_stuck},
            "connector": {
                "plugged": self.connector_state == PLUGGED, "held": self.connector_held,
                "state": self.connector_state,
                "position_m": T_world_conn[:3, 3].tolist(),
                "in_panel_m": T_P_conn[:3, 3].tolist(),
                "offset_from_seat_m": (T_P_conn[:3, 3] - seat[:3, 3]).tolist(),
            },
            "arm": {
                "q_true_rad": self.arm.q_true_rad.tolist(),
                "q_estimated_rad": np.asarray(q_est).tolist(),
                "initialised": self.arm.initialised,
                "jaw_closed": self.arm.jaw_closed,
                "tool_position_m": self.arm.T_base_tool()[:3, 3].tolist(),
                "tool_in_panel_m": T_P_tool[:3, 3].tolist(),
                "tool_estimated_m": self.kin.fk(q_est)[:3, 3].tolist(),
                "servo_updates": self.servo_updates,
            },
        }

