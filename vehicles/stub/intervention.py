"""The stub's intervention world: the arm, the quarter-turn valve and the hot-stab connector on the panel's
lower faces, and what the stereo camera sees of them (paper secs. V-VII). Devices only: the arm's control,
its visual-servo joint estimate and the valve and marker detectors belong to the vehicle stack
(:mod:`iauv.stack`).

:class:`Intervention` is built by :class:`iauv.vehicles.stub.devices.StubDevices`, which calls, every
physics step, ``command_arm(qdot)`` (when a command changed) then ``step(dt_s)``, and offers the vehicle
stack the arm's encoders (``read_encoders``, ``set_zero``), the jaw, and the stereo frames
(``capture_stereo``) or the modelled stereo detections (``detect_modelled``); ``truth()`` is for
summaries and tests.

What it simulates:

- **The arm** (:class:`vehicles.stub.arm.StubArm`: drivers' speed shaping, relative hall encoders through
  the piston transmission, a true kinematics that differs slightly from the nominal model).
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
- **The stereo camera**: ``capture_stereo`` renders the images (:class:`StereoCamera`, with the arm's
  capsules as occluders, the jaw marker, the valve's angle and the stab) for the stack's valve and marker
  detectors; ``detect_modelled`` gives the detections themselves from the true poses
  (:class:`iauv.perception.modelled.ModelledPerception`, the ``model`` perception mode). The panel's marker
  is reported as the ``connector`` detection (the connector follows from its static transform).

Objects live in the panel frame P, which moves with ``world.T_world_panel``; the tool's pose in P
uses the vehicle's true pose. ``receptacle_offset_m`` (P frame, default zero), plus the offsets of any
active ``receptacle_offset`` scenario faults, displaces the true receptacle from where the panel's marker
and its measured static transform put it: a calibration error of that transform, used to test plugging
failures.

Simplifications: contacts are kinematic (no forces, no compliance): the valve's handle is engaged by
distance alone, whatever the V notch's orientation; a grasped stab in its receptacle follows only the
tool's motion along the axis; a stuck valve, or a stab against the panel face or the bottom of its
receptacle, stops the arm at once. There is no collision between the arm and the panel or the vehicle.
The stereo pair has residual calibration errors (``cameras.yaml`` ``stereo.calibration_error``: focal
length, principal point, baseline and the rig's mount): it is rendered, and its modelled detections are
made, with the pair as built, while the detectors and the stack keep the nominal calibration and the
layout's ^bM_c; the stack's marker-based calibration (eq. 12, ``stack/arm.py``) estimates the camera's
mount from the jaw marker (absorbing the mounting error) and inherits the hall readings' errors at the
calibration pose.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from iauv.errors import ConfigError
from iauv.geometry import Array, inv_T, pose_to_T
from iauv.perception.markers import T_panel_connector, T_panel_marker, marker_corners_m
from iauv.perception.modelled import ModelledPerception
from iauv.vehicles.arm_kinematics import N_JOINTS, load_arm_config
from iauv.vehicles.cameras import CameraConfig
from iauv.vehicles.hal import CameraImage, Detection, DetectionKind, JointEncoderReading
from iauv.vehicles.layout import (
    CONFIG_DIR,
    LayoutConfig,
    PanelConfig,
    Positive,
    Strict,
    T_body_arm_base,
)
from iauv.vehicles.stub.arm import StubArm
from iauv.vehicles.stub.stereo_camera import PairCalibration, StereoCamera, StereoScene
from iauv.vehicles.stub.world import StubWorld
from iauv.yamlsrc import load_yaml, validate

VALVE_STUCK = "valve_stuck"
ARM_JOINT_STUCK = "arm_joint_stuck"
RECEPTACLE_OFFSET = "receptacle_offset"
FACE_HALF_SIZE_M = 0.3     # the lower panels' extent around the receptacle (stereo_camera.py draws ~0.3 m)


class InterventionWorldConfig(Strict):
    """The ``world`` section of ``vehicles/config/intervention.yaml``: the stub's contact model."""

    grasp_offset_m: Positive
    grasp_tolerance_m: Positive
    seat_tolerance_m: Positive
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
    """The arm and the intervention objects of one stub (see the module docstring)."""

    def __init__(self, world: StubWorld, panel: PanelConfig, layout: LayoutConfig, cameras: CameraConfig,
                 modelled: ModelledPerception, rng: np.random.Generator,
                 config: InterventionWorldConfig | None = None) -> None:
        self.world = world
        self.cfg = config or load_intervention_world_config()
        rng_arm, self._rng_stereo = rng.spawn(2)
        self.arm_cfg = load_arm_config()
        self.arm = _Arm(self.arm_cfg, rng_arm)
        self.panel = panel
        self.layout = layout
        self.cameras = cameras
        self._modelled = modelled
        self.T_body_base = T_body_arm_base(self.layout)
        # The stereo pair as built (cameras.yaml stereo.calibration_error): its true mount, and what its
        # nominal intrinsics and baseline make of a true view, to first order (see detect_modelled).
        self._pair = PairCalibration(cameras, self.layout)
        self.T_body_left = self._pair.T_body_left
        self.T_camera_base = inv_T(self.T_body_left) @ self.T_body_base     # the true mounting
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
        self._reading: JointEncoderReading | None = self.arm.read_encoders()
        self.last_reading: JointEncoderReading = self._reading   # kept when the arm moves (for truth())
        self._stereo_camera: StereoCamera | None = None

    # ------------------------------------------------------------------------------------------------------
    # Geometry

    @property
    def T_P_seat(self) -> Array:
        """The true receptacle seat in P (the nominal one plus :attr:`seat_offset_m`)."""
        T = self._T_P_seat_nominal.copy()
        T[:3, 3] += self.seat_offset_m
        return T

    @property
    def seat_offset_m(self) -> Array:
        """``receptacle_offset_m`` plus the offsets of the active ``receptacle_offset`` faults (P frame)."""
        offset = np.array(self.receptacle_offset_m, dtype=float)
        for fault in self.world.active_faults:
            if fault.kind == RECEPTACLE_OFFSET:
                offset += np.asarray(fault.params["offset_m"], dtype=float)
        return offset

    def T_panel_body(self) -> Array:
        """The vehicle's true pose in P."""
        world = self.world
        return world.T_panel_world @ world.T_world_body()

    def T_panel_tool(self, T_P_body: Array | None = None, T_base_tool: Array | None = None) -> Array:
        """The tool point's true pose in P (z along the forearm)."""
        T_P_body = self.T_panel_body() if T_P_body is None else T_P_body
        return T_P_body @ self.T_body_base @ (self.arm.T_base_tool() if T_base_tool is None else T_base_tool)

    def T_P_connector(self) -> Array:
        """The hot stab's true pose in P (origin at the receptacle's mouth when plugged, x along its axis)."""
        if self.connector_state == DROPPED and self._T_world_dropped is not None:
            return self.world.T_panel_world @ self._T_world_dropped
        if self.connector_held and self.connector_state == FREE and self._T_tool_conn is not None:
            return self.T_panel_tool() @ self._T_tool_conn
        return self._T_P_conn

    @property
    def valve_stuck(self) -> bool:
        now_s = self.world.t_s + 1e-9
        return bool(self.panel.valve.stuck or any(ends_s > now_s for _, ends_s in self._stuck_faults)
                    or self.world.fault_active(VALVE_STUCK))

    # ------------------------------------------------------------------------------------------------------
    # Called by the vehicle every physics step

    def command_arm(self, qdot_radps: ArrayLike | None) -> None:
        """The active joint-velocity request, or None (no request: the arm stands still). A joint with an
        active ``arm_joint_stuck`` fault does not move, whatever it is asked."""
        qdot = np.zeros(N_JOINTS) if qdot_radps is None else np.array(qdot_radps, dtype=float)
        for joint in range(N_JOINTS):
            if self.world.fault_active(ARM_JOINT_STUCK, joint=joint):
                qdot[joint] = 0.0
        self.arm.set_joint_velocities(qdot)

    def step(self, dt_s: float) -> None:
        docked = bool(self.world.docked)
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
                T_world_conn = self.world.T_world_panel @ T_P_tool @ self._T_tool_conn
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
    # The arm's devices

    def read_encoders(self) -> JointEncoderReading:
        """The hall-effect readings now: a reading is taken when the arm has moved since the last one (it
        draws encoder noise), else the last one is given again."""
        if self._reading is None:
            self._reading = self.last_reading = self.arm.read_encoders()
        return self._reading

    def set_jaw(self, closed: bool) -> None:
        self.arm.set_jaw(bool(closed))

    def set_zero(self) -> None:
        """The drivers' initialisation of the encoders (see :meth:`StubArm.set_zero`)."""
        self.arm.set_zero()
        self._reading = self.last_reading = self.arm.read_encoders()

    # ------------------------------------------------------------------------------------------------------
    # The stereo camera

    def _T_world_left(self) -> Array:
        return self.world.T_world_body() @ self.T_body_left

    def _T_world_jaw_marker(self) -> Array:
        return self.world.T_world_body() @ self.T_body_base @ self.arm.T_base_jaw_marker()

    def detect_modelled(self, t_s: float, kinds: list[DetectionKind]) -> list[Detection | None]:
        """The modelled detections of ``kinds`` (in that order) in the current stereo frame."""
        model = self._modelled
        rng = self._rng_stereo
        T_left = self._T_world_left()
        T_world_panel = self.world.T_world_panel
        out: list[Detection | None] = []
        for kind in kinds:
            if kind == DetectionKind.VALVE:
                det = model.valve(T_left, T_world_panel, self.valve_angle_rad, t_s, rng)
                if det is not None and self._pair.has_error:
                    det = replace(det, T_camera_object=self._pair.as_calibrated(det.T_camera_object, True))
            else:
                if kind == DetectionKind.CONNECTOR:
                    det = model.connector(T_left, T_world_panel, t_s, rng)
                    T_world_marker = T_world_panel @ T_panel_marker(self.panel)
                    size_m = self.panel.marker.size_m
                else:
                    T_world_marker = self._T_world_jaw_marker()
                    det = model.jaw_marker(T_left, T_world_marker, t_s, rng)
                    size_m = self.arm_cfg.marker.size_m
                if det is not None and self._pair.has_error:
                    # The calibration's effect on the noiseless view, applied to the noisy detection.
                    T_true = inv_T(T_left) @ T_world_marker
                    shift = self._pair.as_calibrated(T_true, False, marker_size_m=size_m) @ inv_T(T_true)
                    det = replace(det, T_camera_object=shift @ det.T_camera_object)
            out.append(det)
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
        intr = self.cameras.stereo.true_intrinsics()
        uv = corners @ intr.K.T
        uv = uv[:, :2] / uv[:, 2:3]
        return bool(np.all((uv[:, 0] >= 0) & (uv[:, 0] <= intr.width - 1)
                           & (uv[:, 1] >= 0) & (uv[:, 1] <= intr.height - 1)))

    def capture_stereo(self, t_s: float, kinds: list[DetectionKind]) -> list[CameraImage]:
        """The stereo frame to search for ``kinds``: the left image, and the right one when the valve is
        looked for (only the valve detector uses it). When only the jaw marker is looked for and it cannot
        be in the image, no frame is rendered (a shortcut of the simulation, not a detection)."""
        if self._stereo_camera is None:
            self._stereo_camera = StereoCamera(self.cameras, self.panel, self.layout)
        if kinds == [DetectionKind.JAW_MARKER] and not self._jaw_marker_in_view():
            return []
        eta = self.world.state.eta
        T_world_body = pose_to_T(eta[:3], eta[3:])
        T_world_panel = self.world.T_world_panel
        T_world_base = T_world_body @ self.T_body_base
        plugged = self.connector_state == PLUGGED and not np.any(self.seat_offset_m)
        scene = StereoScene(
            T_world_panel=T_world_panel, valve_angle_rad=self.valve_angle_rad,
            connector_T_world=None if plugged else T_world_panel @ self.T_P_connector(),
            T_world_jaw_marker=T_world_base @ self.arm.T_base_jaw_marker(),
            arm_segments=[(T_world_base[:3, :3] @ p0 + T_world_base[:3, 3], T_world_base[:3, :3] @ p1
                           + T_world_base[:3, 3], r) for p0, p1, r in self.arm.segments_base()])
        cam = self._stereo_camera
        left = cam._render_one(cam.T_world_camera(T_world_body, "left"), scene, self._rng_stereo)
        images = [CameraImage(t_s, "stereo_left", left)]
        if DetectionKind.VALVE in kinds:
            images.append(CameraImage(t_s, "stereo_right", cam._render_one(
                cam.T_world_camera(T_world_body, "right"), scene, self._rng_stereo)))
        return images

    # ------------------------------------------------------------------------------------------------------
    # Faults and truth

    def handles(self, fault: Any) -> bool:
        return getattr(fault, "kind", None) == VALVE_STUCK

    def inject(self, fault: Any) -> None:
        """Hold the valve from now, for the fault's ``duration_s`` (None: until cleared)."""
        if not any(f is fault for f, _ in self._stuck_faults):
            duration_s = getattr(fault, "duration_s", None)
            ends_s = self.world.t_s + duration_s if duration_s is not None else math.inf
            self._stuck_faults.append((fault, ends_s))

    def clear(self, fault: Any) -> None:
        self._stuck_faults = [(f, e) for f, e in self._stuck_faults if f is not fault]

    def active_faults(self) -> list[Any]:
        """The faults injected here that are active now (the world lists its own)."""
        now_s = self.world.t_s + 1e-9
        return [f for f, ends_s in self._stuck_faults if ends_s > now_s]

    def truth(self) -> dict[str, Any]:
        """The true state of the valve, the hot stab and the arm (the arm's estimates are the stack's, so
        they are not here)."""
        v = self.panel.valve
        T_P_conn = self.T_P_connector()
        T_world_conn = self.world.T_world_panel @ T_P_conn
        seat = self.T_P_seat
        T_base_tool = self.arm.T_base_tool()    # (once: the arm's forward kinematics)
        T_P_tool = self.T_panel_tool(T_base_tool=T_base_tool)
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
                "jaw_closed": self.arm.jaw_closed,
                "tool_position_m": T_base_tool[:3, 3].tolist(),
                "tool_in_panel_m": T_P_tool[:3, 3].tolist(),
                # the true tool point in the left stereo camera's frame, where the objects are seen
                "tool_in_camera_m": (self.T_camera_base @ T_base_tool)[:3, 3].tolist(),
            },
        }
