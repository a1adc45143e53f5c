"""The perception service: the detectors the executive has switched on, run at the cameras' frame rates on
what the devices give (paper secs. IV-VI).

:class:`PerceptionService` is the behaviour side's ``vehicle.perception``
(:class:`iauv.vehicles.hal.Perception`: ``latest(kind)``, ``enable(kind, on)``). After every batch of
readings :meth:`PerceptionService.run` does, at time t:

- **front camera** (panel), when the panel detector is on and a frame is due: in ``images`` mode the
  device's image goes to the ORB panel detector (:class:`iauv.perception.panel.PanelDetector`) with a
  region of interest where the filter expects the panel (:func:`iauv.perception.panel.panel_roi`, once
  mapped); in ``model`` mode the device's own detection is taken (a simulated detection sensor). A
  detection feeds the EKF-SLAM's landmark update (eq. 4).
- **stereo pair** (valve, connector marker, jaw marker), when a frame is due and one of them is on: the
  valve detector (:class:`iauv.perception.valve.ValveDetector`) on the left and right images and the
  marker detector (:class:`iauv.perception.markers.MarkerDetector`) on the left one, or the device's
  modelled detections. A jaw-marker detection refreshes the arm's visual-servo offsets (eq. 13).

The frame schedule runs at each camera's rate (``vehicles/config/cameras.yaml``); the front camera's only
while its detector is on. ``dropped_detectors`` is a fault hook for simulations and tests: the detectors
named there (``"panel"``, ``"valve"``, ``"connector"``, ``"jaw_marker"``) find something but report
nothing, as with a ``detection_dropout`` fault. ``stats`` counts frames and detections.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from iauv.geometry import Array, inv_T, pose_to_T
from iauv.perception.markers import MarkerDetector
from iauv.perception.panel import PanelDetector, RoiHint, panel_roi
from iauv.perception.valve import ValveDetector
from iauv.stack.arm import ArmService
from iauv.stack.navigation import NavigationService
from iauv.vehicles.arm_kinematics import ArmConfig
from iauv.vehicles.cameras import CameraConfig
from iauv.vehicles.hal import CameraImage, Detection, DetectionKind, RawDevices
from iauv.vehicles.layout import LayoutConfig, PanelConfig

PerceptionMode = Literal["images", "model"]
PERCEPTION_MODES: tuple[str, ...] = ("images", "model")
STEREO_KINDS = (DetectionKind.VALVE, DetectionKind.CONNECTOR, DetectionKind.JAW_MARKER)


@dataclass
class FrameSchedule:
    """A camera's frames: one due every ``period_s``, never more than one period behind."""

    period_s: float
    next_s: float = 0.0

    def due(self, t_s: float) -> bool:
        if t_s + 1e-9 >= self.next_s:
            self.next_s += self.period_s
            if self.next_s <= t_s:
                self.next_s = t_s + self.period_s
            return True
        return False


@dataclass
class PerceptionStats:
    frames: dict[str, int] = field(default_factory=dict)
    detections: dict[str, int] = field(default_factory=dict)

    def count(self, table: dict[str, int], key: str) -> None:
        table[key] = table.get(key, 0) + 1


class PerceptionService:
    """The detectors over the cameras (see the module docstring)."""

    def __init__(self, devices: RawDevices, mode: PerceptionMode, cameras: CameraConfig, panel: PanelConfig,
                 layout: LayoutConfig, arm_config: ArmConfig, T_body_front_camera: Array,
                 navigation: NavigationService, arm: ArmService) -> None:
        if mode not in PERCEPTION_MODES:
            raise ValueError(f"perception mode must be one of {', '.join(PERCEPTION_MODES)}, got '{mode}'")
        self._devices = devices
        self.mode = mode
        self.cameras = cameras
        self._panel = panel
        self._arm_cfg = arm_config
        self._T_body_front = T_body_front_camera
        self._navigation = navigation
        self._arm = arm
        self._front = FrameSchedule(cameras.front.period_s)
        self._stereo = FrameSchedule(cameras.stereo.period_s)
        self._enabled: set[DetectionKind] = {DetectionKind.PANEL}
        self._latest: dict[DetectionKind, Detection] = {}
        self.stats = PerceptionStats()
        self.dropped_detectors: frozenset[str] = frozenset()
        self._panel_detector: PanelDetector | None = None
        self._valve_detector: ValveDetector | None = None
        self._marker_detector: MarkerDetector | None = None
        if mode == "images":
            self._panel_detector = PanelDetector.from_config(panel, cameras.front.intrinsics())
            self._valve_detector = ValveDetector(panel.valve, cameras.stereo.intrinsics(),
                                                 layout.stereo_camera.baseline_m)
            self._marker_detector = MarkerDetector(panel.marker.dictionary, cameras.stereo.intrinsics())

    # -- the behaviour side (iauv.vehicles.hal.Perception)
    def latest(self, kind: DetectionKind) -> Detection | None:
        return self._latest.get(kind)

    def enable(self, kind: DetectionKind, enabled: bool) -> None:
        if enabled:
            self._enabled.add(kind)
        else:
            self._enabled.discard(kind)

    def enabled(self, kind: DetectionKind) -> bool:
        return kind in self._enabled

    # -- the stack's side
    def run(self, t_s: float) -> None:
        """Run the detectors whose frames are due at ``t_s`` (see the module docstring)."""
        stats = self.stats
        if DetectionKind.PANEL in self._enabled and self._front.due(t_s):
            stats.count(stats.frames, "front")
            det = self._detect_panel(t_s)
            if det is not None and "panel" not in self.dropped_detectors:
                self._latest[DetectionKind.PANEL] = det
                stats.count(stats.detections, "panel")
                self._navigation.update_landmark(det)
        if self._stereo.due(t_s):
            kinds = [k for k in STEREO_KINDS if k in self._enabled]
            if kinds:
                stats.count(stats.frames, "stereo")
                for det in self._detect_stereo(t_s, kinds):
                    if det.kind.value in self.dropped_detectors:
                        continue
                    self._latest[det.kind] = det
                    stats.count(stats.detections, det.kind.value)

    def _detect_panel(self, t_s: float) -> Detection | None:
        if self.mode == "model":
            found = self._devices.read_detections("front", [DetectionKind.PANEL])
            return found[0] if found else None
        assert self._panel_detector is not None
        images = self._devices.capture("front", [DetectionKind.PANEL])
        if not images:
            return None
        return self._panel_detector.detect(images[0].image, t_s, roi_hint=self._panel_roi())

    def _panel_roi(self) -> RoiHint | None:
        """Where the filter expects the panel in the front image (None before it is mapped)."""
        if not self._navigation.mapped:
            return None
        est = self._navigation.estimate()
        lm = est.landmark
        assert lm is not None
        T_world_body = pose_to_T(est.position_m, est.rpy_rad)
        T_world_panel = pose_to_T(lm.position_m, lm.rpy_rad)
        T_camera_panel = inv_T(T_world_body @ self._T_body_front) @ T_world_panel
        tex = self._panel.texture
        return panel_roi(self.cameras.front.intrinsics(), T_camera_panel, (tex.width_m, tex.height_m),
                         margin_px=self.cameras.panel_detector.roi_margin_px)

    def _detect_stereo(self, t_s: float, kinds: list[DetectionKind]) -> list[Detection]:
        """Detections of ``kinds`` in the current stereo frame; a jaw marker refreshes the visual servo."""
        if self.mode == "model":
            found = self._devices.read_detections("stereo", kinds)
        else:
            found = self._detect_images(t_s, kinds, self._devices.capture("stereo", kinds))
        out = [d for d in found if d is not None]
        for det in out:
            if det.kind == DetectionKind.JAW_MARKER and "jaw_marker" not in self.dropped_detectors:
                self._arm.servo_update(det.T_camera_object, t_s)
        return out

    def _detect_images(self, t_s: float, kinds: list[DetectionKind],
                       images: list[CameraImage]) -> list[Detection | None]:
        by_camera = {img.camera: img.image for img in images}
        left = by_camera.get("stereo_left")
        if left is None:
            return []
        assert self._valve_detector is not None and self._marker_detector is not None
        out: list[Detection | None] = []
        for kind in kinds:
            if kind == DetectionKind.VALVE:
                out.append(self._valve_detector.detect(left, by_camera.get("stereo_right"), t_s))
            elif kind == DetectionKind.CONNECTOR:
                m = self._panel.marker
                out.append(self._marker_detector.detect(left, t_s, m.id, m.size_m, DetectionKind.CONNECTOR))
            else:
                jm = self._arm_cfg.marker
                out.append(self._marker_detector.detect(left, t_s, jm.id, jm.size_m,
                                                        DetectionKind.JAW_MARKER))
        return out
