"""The stub's down-looking stereo pair: what the two cameras under the bow see of the lower panels
(paper sec. V: valve, hot-stab connector and its marker; sec. VI: the marker on the jaw).

:class:`StereoCamera` paints both images of the pair from the true poses, with the helpers of
:mod:`vehicles.stub.render` (ideal pinhole, perspective-correct planar pieces, the underwater look and
fresh sensor noise from the run's generator on every call)::

    camera = StereoCamera(load_camera_config(), load_panel(), load_layout())
    scene = StereoScene(T_world_panel=T_world_panel(panel), valve_angle_rad=0.0)
    left, right = camera.render(T_world_body, scene, rng)

What is drawn, far to near (painter's order):

1. the lower panel face (grey), a plane at the valve's P x, of the extent that holds the valve, the
   connector and the marker plus a margin; open water (the veiling colour) around it;
2. the connector's receptacle (a dark disc on the face) and the hot stab itself, a yellow cylinder along
   its axis, clipped where it enters the face (so a plugged connector shows only its handle);
3. the panel's ArUco marker (``cv2.aruco.generateImageMarker`` with a white quiet zone, warped onto its
   plane);
4. the valve: a dark hub, the T-shaped handle at ``scene.valve_angle_rad`` and its three painted ends
   (discs of ``mark_radius_m`` in the paint colour ``mark_hsv``) at 0, 90 and 180 degrees;
5. the arm (``scene.arm_segments``, capsules in dark grey), farthest segment first, over everything
   behind it;
6. the jaw's marker, if its printed face looks towards the camera.

Frames: the valve handle at angle ``a`` has its marks at ``r (0, cos(phi + a), sin(phi + a))`` in the
valve frame (``perception.valve.valve_mark_points``); markers follow ArUco's convention (x right, y up the
printed image, z out of the face), ``perception.markers.T_panel_marker``.

Simplifications: no lens distortion, no shadows or shading except the lamp model of
:func:`~vehicles.stub.render.underwater`; the only per-pixel distance is the panel face's (the valve and
the markers on it share it; the hot stab, each arm segment and the jaw marker take one distance each);
the painter's order is fixed, so the jaw marker is never hidden by the arm that carries it (it is mounted
on the jaw's camera-facing side) and the arm never passes behind the panel; the upper structure and the
funnels are out of this camera's view and not drawn.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import cv2
import numpy as np
from numpy.typing import ArrayLike

from iauv.geometry import Array, inv_T, make_T, pose_to_T, rpy_to_R, transform_points
from iauv.perception.markers import (
    MarkerDetector,
    T_panel_connector,
    T_panel_marker,
    aruco_dictionary,
    marker_corners_m,
)
from iauv.perception.valve import ValveDetector, valve_mark_points
from iauv.vehicles.cameras import CameraConfig, CameraIntrinsics, load_camera_config
from iauv.vehicles.hal import DetectionKind
from iauv.vehicles.layout import (
    CONFIG_DIR,
    LayoutConfig,
    PanelConfig,
    T_body_stereo,
    T_world_panel,
    docking_pose_in_panel,
    load_layout,
    load_panel,
)
from iauv.vehicles.stub import render
from iauv.yamlsrc import load_yaml

# Appearance: this project's choices (the paper gives none). BGR, 0..255.
FACE_BGR = (150.0, 150.0, 150.0)          # grey painted panel
WATER_DISTANCE_M = math.inf              # open water shows the veiling colour only
RECEPTACLE_BGR = (30.0, 30.0, 30.0)
HOT_STAB_BGR = (30.0, 200.0, 230.0)      # yellow: far in hue from the valve's red-orange paint
HUB_BGR = (60.0, 60.0, 60.0)
HANDLE_BGR = (110.0, 110.0, 105.0)        # bare metal
ARM_BGR = (35.0, 35.0, 35.0)

# Geometry not given by panel.yaml: this project's choices, sized to the objects it carries.
FACE_MARGIN_M = 0.15                      # lower panel face beyond the outermost object
HUB_RADIUS_M = 0.02
HANDLE_WIDTH_M = 0.014
HOT_STAB_RADIUS_M = 0.012
HOT_STAB_HANDLE_M = 0.10                  # length outside the receptacle when plugged
HOT_STAB_INSERT_M = 0.06                  # length inside the receptacle when plugged
CIRCLE_SEGMENTS = 36


class PairCalibration:
    """The stereo pair as built against its nominal calibration (``cameras.yaml``
    ``stereo.calibration_error``, the layout's mount and baseline): the true left camera in the body frame,
    and :meth:`as_calibrated`, what a detector with the nominal calibration reports for a true view."""

    def __init__(self, camera_cfg: CameraConfig, layout_cfg: LayoutConfig) -> None:
        stereo = camera_cfg.stereo
        e = stereo.calibration_error
        self.T_body_left: Array = T_body_stereo(layout_cfg, "left") @ stereo.T_nominal_true()
        nominal_baseline_m = float(layout_cfg.stereo_camera.baseline_m)
        self.true_baseline_m = nominal_baseline_m + float(e.baseline_m)
        self._K_nominal = stereo.intrinsics().K
        self._K_true = stereo.true_intrinsics().K
        fx = stereo.intrinsics().fx
        pp = e.principal_point_px
        self._pp_rotation = make_T(rpy_to_R([-pp[1] / fx, pp[0] / fx, 0.0]), [0.0, 0.0, 0.0])
        self._mono_depth_scale = 1.0 / (1.0 + e.focal_rel)
        self._stereo_scale = nominal_baseline_m / self.true_baseline_m
        self.has_error = bool(e.focal_rel or any(e.principal_point_px) or e.baseline_m)

    def as_calibrated(self, T_camera_object: ArrayLike, triangulated: bool, *,
                      marker_size_m: float | None = None) -> Array:
        """What a detector with the pair's nominal calibration makes of a view of ``T_camera_object`` (in the
        true left camera).

        - A triangulated point (the valve), to first order: a principal-point error turns the rays by
          (du / f, dv / f); its disparity is ``f B / Z``, so with the true focal ``f (1 + e)`` and baseline
          ``B + b`` the nominal ``f B / d`` puts it at ``Z / ((1 + e)(1 + b / B))`` and its lateral offsets
          at ``1 / (1 + b / B)`` of the true ones.
        - A square marker (its pose from its four corners in the left image, ``marker_size_m`` given): the
          corners are projected with the true intrinsics and the pose solved with the nominal ones, as the
          marker detector does (``cv2.solvePnP``, IPPE-square). A focal error is traded against the tilt of
          an obliquely seen square, so no first-order formula does here.
        """
        T_true = np.asarray(T_camera_object, dtype=float)
        if triangulated or marker_size_m is None:
            T = self._pp_rotation @ T_true
            if triangulated:
                T[:3, 3] *= self._stereo_scale
            T[2, 3] *= self._mono_depth_scale
            return T
        corners = marker_corners_m(marker_size_m)
        uv = render.project(self._K_true, T_true, corners)[0]
        ok, rvec, tvec = cv2.solvePnP(corners, uv.reshape(-1, 1, 2), self._K_nominal, None,
                                      flags=cv2.SOLVEPNP_IPPE_SQUARE)
        if not ok:
            return T_true.copy()
        return make_T(cv2.Rodrigues(rvec)[0], tvec.reshape(3))


@dataclass(frozen=True)
class StereoScene:
    """The true state of what the stereo pair can see.

    ``connector_T_world``: the hot stab's pose (origin at the receptacle's mouth when plugged, x along its
    axis into the receptacle); None means plugged in its receptacle. ``T_world_jaw_marker``: the pose of
    the marker on the jaw (ArUco convention), or None if not drawn. ``arm_segments``: capsules
    ``(p0_world, p1_world, radius_m)`` that hide whatever is behind them.
    """

    T_world_panel: Array
    valve_angle_rad: float = 0.0
    connector_T_world: Array | None = None
    T_world_jaw_marker: Array | None = None
    arm_segments: Sequence[tuple[ArrayLike, ArrayLike, float]] = field(default_factory=tuple)


@lru_cache(maxsize=32)
def _marker_texture(dictionary: str, marker_id: int, cells_px: int = 12) -> np.ndarray:
    """The marker's image (BGR) with a one-cell white quiet zone around the black border."""
    d = aruco_dictionary(dictionary)
    n = d.markerSize + 2                          # data cells plus the black border
    img = cv2.aruco.generateImageMarker(d, int(marker_id), n * cells_px, borderBits=1)
    img = cv2.copyMakeBorder(img, cells_px, cells_px, cells_px, cells_px, cv2.BORDER_CONSTANT, value=255)
    return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)


def _quiet_zone_scale(dictionary: str) -> float:
    """Printed width (with quiet zone) over the marker's size (outer edge of the black border)."""
    n = aruco_dictionary(dictionary).markerSize + 2
    return (n + 2) / n


@lru_cache(maxsize=4)
def _ray_grid(K_bytes: bytes, width: int, height: int) -> tuple[Array, Array]:
    """Unnormalised rays K^-1 [u, v, 1] (H, W, 3) and their norms (H, W) for a camera."""
    K = np.frombuffer(K_bytes, dtype=float).reshape(3, 3)
    u, v = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
    rays = np.stack([u, v, np.ones_like(u)], axis=-1) @ np.linalg.inv(K).T
    rays.flags.writeable = False
    norms = np.linalg.norm(rays, axis=-1)
    norms.flags.writeable = False
    return rays, norms


def _jaw_marker_defaults() -> tuple[str, int, float]:
    """Dictionary, id and size of the jaw's marker from ``vehicles/config/arm.yaml`` (section ``marker``)."""
    doc = load_yaml(CONFIG_DIR / "arm.yaml")
    m = doc.data["marker"]
    return str(m["dictionary"]), int(m["id"]), float(m["size_m"])


class StereoCamera:
    """Renders the stereo pair's two BGR images (``camera_cfg.stereo`` size) from the true scene."""

    def __init__(self, camera_cfg: CameraConfig, panel_cfg: PanelConfig, layout_cfg: LayoutConfig, *,
                 jaw_marker: tuple[str, int, float] | None = None) -> None:
        self.camera_cfg = camera_cfg
        self.panel = panel_cfg
        self.layout = layout_cfg
        # The nominal calibration (what the detectors are given) and the pair as built (what is rendered):
        # cameras.yaml stereo.calibration_error, the same errors for both cameras of the pair (calibrated
        # together), the baseline's own error and the rig's mounting error.
        stereo = camera_cfg.stereo
        self.intrinsics: CameraIntrinsics = stereo.intrinsics()
        self.K = self.intrinsics.K
        self.baseline_m = float(layout_cfg.stereo_camera.baseline_m)
        self.true_intrinsics: CameraIntrinsics = stereo.true_intrinsics()
        self._K_true = self.true_intrinsics.K
        pair = PairCalibration(camera_cfg, layout_cfg)
        self.true_baseline_m = pair.true_baseline_m
        self.T_body_camera = {"left": pair.T_body_left,
                              "right": pair.T_body_left @ make_T(np.eye(3), [self.true_baseline_m, 0.0, 0.0])}
        self.jaw_dictionary, self.jaw_marker_id, self.jaw_marker_size_m = (
            jaw_marker if jaw_marker is not None else _jaw_marker_defaults())
        self._face_polygon_panel = self._lower_face_polygon()

    # -- geometry of the panel's lower face -----------------------------------------------------------------

    def _lower_face_polygon(self) -> Array:
        p = self.panel
        r_valve = p.valve.handle_radius_m + p.valve.mark_radius_m
        half_marker = 0.5 * p.marker.size_m * _quiet_zone_scale(p.marker.dictionary)
        ys = [p.valve.position_m[1] - r_valve, p.valve.position_m[1] + r_valve,
              p.connector.position_m[1] - p.connector.receptacle_mouth_radius_m,
              p.connector.position_m[1] + p.connector.receptacle_mouth_radius_m,
              p.marker.position_m[1] - half_marker, p.marker.position_m[1] + half_marker]
        zs = [p.valve.position_m[2] - r_valve, p.valve.position_m[2] + r_valve,
              p.connector.position_m[2] - p.connector.receptacle_mouth_radius_m,
              p.connector.position_m[2] + p.connector.receptacle_mouth_radius_m,
              p.marker.position_m[2] - half_marker, p.marker.position_m[2] + half_marker]
        y0, y1 = min(ys) - FACE_MARGIN_M, max(ys) + FACE_MARGIN_M
        z0, z1 = min(zs) - FACE_MARGIN_M, max(zs) + FACE_MARGIN_M
        x = self.face_x_m
        return np.array([[x, y0, z0], [x, y1, z0], [x, y1, z1], [x, y0, z1]])

    @property
    def face_x_m(self) -> float:
        """P x of the lower panel's face (the valve handle's plane)."""
        return float(self.panel.valve.position_m[0])

    # -- rendering ------------------------------------------------------------------------------------------

    def T_world_camera(self, T_world_body: ArrayLike, side: str = "left") -> Array:
        """The optical frame of one camera of the pair in the world."""
        return np.asarray(T_world_body, dtype=float) @ self.T_body_camera[side]

    def render(self, T_world_body: ArrayLike, scene: StereoScene,
               rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Left and right BGR uint8 images, each with its own sensor noise drawn from ``rng``."""
        return tuple(self._render_one(self.T_world_camera(T_world_body, side), scene, rng)
                     for side in ("left", "right"))  # type: ignore[return-value]

    def _render_one(self, T_world_camera: Array, scene: StereoScene, rng: np.random.Generator) -> np.ndarray:
        w, h = self.true_intrinsics.width, self.true_intrinsics.height
        K = self._K_true
        T_camera_world = inv_T(T_world_camera)
        T_world_panel = np.asarray(scene.T_world_panel, dtype=float)
        T_camera_panel = T_camera_world @ T_world_panel
        image = np.zeros((h, w, 3), np.uint8)
        distance = np.full((h, w), WATER_DISTANCE_M, np.float32)

        # 1. The lower panel face, with its per-pixel distance.
        face_uv = render.project_polygon(K, T_camera_panel, self._face_polygon_panel)
        if face_uv is not None and self._faces_camera(T_camera_panel, normal=np.array([-1.0, 0.0, 0.0])):
            face_mask = np.zeros((h, w), np.uint8)
            render.draw_polygon(face_mask, face_uv, 255)
            render.draw_polygon(image, face_uv, FACE_BGR)
            d_face = self._plane_distance(T_camera_panel, self.face_x_m)
            inside = face_mask > 127
            distance[inside] = d_face[inside]

        # 2. The connector's receptacle and the hot stab.
        T_panel_conn = T_panel_connector(self.panel)
        self._disk(image, T_camera_panel @ T_panel_conn, self.panel.connector.receptacle_mouth_radius_m,
                   RECEPTACLE_BGR)
        plugged = scene.connector_T_world is None
        T_world_conn = (T_world_panel @ T_panel_conn if plugged
                        else np.asarray(scene.connector_T_world, dtype=float))
        self._hot_stab(image, distance, T_camera_panel, T_world_panel, T_world_conn)

        # 3. The panel's marker.
        self._marker(image, T_camera_panel @ T_panel_marker(self.panel), self.panel.marker.dictionary,
                     self.panel.marker.id, self.panel.marker.size_m)

        # 4. The valve.
        self._valve(image, T_camera_panel, scene.valve_angle_rad)

        # 5. The arm, farthest segment first.
        segments = []
        for p0, p1, radius in scene.arm_segments:
            c = transform_points(T_camera_world, np.vstack([np.asarray(p0, float), np.asarray(p1, float)]))
            segments.append((float(np.linalg.norm(c.mean(axis=0))), c, float(radius)))
        for dist_m, c, radius in sorted(segments, key=lambda s: -s[0]):
            mask = np.zeros((h, w), np.uint8)
            if self._capsule(mask, c[0], c[1], radius, 255):
                self._capsule(image, c[0], c[1], radius, ARM_BGR)
                distance[mask > 127] = dist_m

        # 6. The jaw's marker.
        if scene.T_world_jaw_marker is not None:
            T_camera_jaw = T_camera_world @ np.asarray(scene.T_world_jaw_marker, dtype=float)
            mask = self._marker(image, T_camera_jaw, self.jaw_dictionary, self.jaw_marker_id,
                                self.jaw_marker_size_m)
            if mask is not None:
                distance[mask > 127] = float(np.linalg.norm(T_camera_jaw[:3, 3]))

        return render.underwater(image, distance, rng, self.camera_cfg.underwater)

    # -- primitives -------------------------------------------------------------------------------------

    @staticmethod
    def _faces_camera(T_camera_plane: Array, normal: Array) -> bool:
        """True if the plane's side with outward ``normal`` (plane frame) looks towards the camera."""
        n = T_camera_plane[:3, :3] @ normal
        return float(n @ T_camera_plane[:3, 3]) < 0.0

    def _plane_distance(self, T_camera_panel: Array, x_m: float) -> Array:
        """Per-pixel camera-to-plane distance (H, W) of the plane ``P x = x_m`` (inf where not hit)."""
        rays, norms = _ray_grid(self._K_true.tobytes(), self.intrinsics.width, self.intrinsics.height)
        n = T_camera_panel[:3, 0]
        p = T_camera_panel[:3, 3] + x_m * n
        denom = rays @ n
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (n @ p) / denom
        return np.where(s > 0.0, s * norms, np.inf).astype(np.float32)

    def _circle(self, T_camera_frame: Array, radius_m: float, centre_yz: ArrayLike = (0.0, 0.0)) -> Array:
        """A circle in the frame's y-z plane (x = 0), as camera-frame points."""
        a = np.linspace(0.0, 2.0 * math.pi, CIRCLE_SEGMENTS, endpoint=False)
        cy, cz = (float(v) for v in centre_yz)
        pts = np.column_stack([np.zeros_like(a), cy + radius_m * np.cos(a), cz + radius_m * np.sin(a)])
        return transform_points(T_camera_frame, pts)

    def _polygon_camera(self, image: np.ndarray, points_camera: Array, colour) -> bool:
        uv = render.project_polygon(self._K_true, np.eye(4), points_camera)
        if uv is None:
            return False
        render.draw_polygon(image, uv, colour)
        return True

    def _disk(self, image: np.ndarray, T_camera_frame: Array, radius_m: float, colour) -> None:
        self._polygon_camera(image, self._circle(T_camera_frame, radius_m), colour)

    def _capsule(self, image: np.ndarray, c0: Array, c1: Array, radius_m: float, colour,
                 near_m: float = 0.02) -> bool:
        """A capsule between camera-frame points c0 and c1, drawn as its projected outline: a quad of the
        projected radius at each end, plus end disks. Returns False if it is wholly behind the camera."""
        c0, c1 = np.asarray(c0, float), np.asarray(c1, float)
        if c0[2] < near_m and c1[2] < near_m:
            return False
        if c0[2] < near_m or c1[2] < near_m:           # clip the segment to the near plane
            s = (near_m - c0[2]) / (c1[2] - c0[2])
            clipped = c0 + s * (c1 - c0)
            c0, c1 = (clipped, c1) if c0[2] < near_m else (c0, clipped)
        f = self.true_intrinsics.fx
        uv = render.project(self._K_true, np.eye(4), np.vstack([c0, c1]))[0]
        r_px = np.array([f * radius_m / c0[2], f * radius_m / c1[2]])
        d = uv[1] - uv[0]
        length = float(np.linalg.norm(d))
        if length > 1e-6:
            nrm = np.array([-d[1], d[0]]) / length
            quad = np.array([uv[0] + r_px[0] * nrm, uv[1] + r_px[1] * nrm,
                             uv[1] - r_px[1] * nrm, uv[0] - r_px[0] * nrm])
            render.draw_polygon(image, quad, colour)
        render.draw_disk(image, uv[0], r_px[0], colour)
        render.draw_disk(image, uv[1], r_px[1], colour)
        return True

    def _hot_stab(self, image: np.ndarray, distance: Array, T_camera_panel: Array, T_world_panel: Array,
                  T_world_conn: Array) -> None:
        """The hot stab's cylinder, clipped to the part in front of the plane of the panel's face."""
        axis = T_world_conn[:3, 0]
        tip = T_world_conn[:3, 3] + HOT_STAB_INSERT_M * axis
        back = T_world_conn[:3, 3] - HOT_STAB_HANDLE_M * axis
        ends_panel = transform_points(inv_T(T_world_panel), np.vstack([back, tip]))
        x0, x1 = ends_panel[:, 0]
        if min(x0, x1) >= self.face_x_m:
            return                                       # wholly inside the receptacle
        if max(x0, x1) > self.face_x_m:                  # keep the part in front of the face
            s = (self.face_x_m - x0) / (x1 - x0)
            cut = ends_panel[0] + s * (ends_panel[1] - ends_panel[0])
            ends_panel = np.vstack([ends_panel[0], cut]) if x1 > x0 else np.vstack([cut, ends_panel[1]])
        c = transform_points(T_camera_panel, ends_panel)
        mask = np.zeros(distance.shape, np.uint8)
        if self._capsule(mask, c[0], c[1], HOT_STAB_RADIUS_M, 255):
            self._capsule(image, c[0], c[1], HOT_STAB_RADIUS_M, HOT_STAB_BGR)
            distance[mask > 127] = float(np.linalg.norm(c.mean(axis=0)))

    def _marker(self, image: np.ndarray, T_camera_marker: Array, dictionary: str, marker_id: int,
                size_m: float) -> np.ndarray | None:
        """Warp a marker's image onto its plane if its printed face looks at the camera; returns the mask."""
        z = T_camera_marker[:3, 2]
        if float(z @ T_camera_marker[:3, 3]) >= 0.0:     # printed face turned away
            return None
        h = 0.5 * size_m * _quiet_zone_scale(dictionary)
        corners = transform_points(T_camera_marker, np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0],
                                                             [-h, -h, 0.0]]))
        if np.any(corners[:, 2] <= 0.02):
            return None
        uv = render.project(self._K_true, np.eye(4), corners)[0]
        return render.warp_planar_texture(image, _marker_texture(dictionary, int(marker_id)), uv)

    def _valve(self, image: np.ndarray, T_camera_panel: Array, angle_rad: float) -> None:
        v = self.panel.valve
        T_camera_valve_body = T_camera_panel @ make_T(np.eye(3), v.position_m)
        self._disk(image, T_camera_valve_body, HUB_RADIUS_M, HUB_BGR)
        marks = valve_mark_points(v, angle_rad)        # rows: 0, 90, 180 deg, valve body frame
        half = 0.5 * HANDLE_WIDTH_M
        for end in (marks[0], marks[1], marks[2]):     # three spokes: a T from the hub
            d = end / np.linalg.norm(end)
            perp = np.array([0.0, -d[2], d[1]])
            spoke = np.array([half * perp, end + half * perp, end - half * perp, -half * perp])
            self._polygon_camera(image, transform_points(T_camera_valve_body, spoke), HANDLE_BGR)
        paint = _hsv_to_bgr(v.mark_hsv)
        for end in marks:
            self._polygon_camera(image, self._circle(T_camera_valve_body, v.mark_radius_m, end[1:]), paint)


def _hsv_to_bgr(hsv: Sequence[int]) -> tuple[float, float, float]:
    pixel = np.array([[list(hsv)]], np.uint8)
    b, g, r = cv2.cvtColor(pixel, cv2.COLOR_HSV2BGR)[0, 0]
    return float(b), float(g), float(r)



# ---------------------------------------------------------------------------------------------------------
# The paper's static test (sec. VIII, Fig. 7)


def repeatability_mm(positions_m: ArrayLike) -> tuple[float, float]:
    """Mean and standard deviation (mm) of each estimate's distance to the mean estimate: the paper's
    repeatability figure for its static test."""
    P = np.asarray(positions_m, dtype=float).reshape(-1, 3)
    d = np.linalg.norm(P - P.mean(axis=0), axis=1)
    return 1000.0 * float(d.mean()), 1000.0 * float(d.std())


def static_test(rng: np.random.Generator, duration_s: float = 30.0, valve_angle_rad: float = 0.0,
                seat_offset_std: tuple[float, float] = (0.002, math.radians(0.2))) -> dict[str, Array | int]:
    """Docked and still for ``duration_s``; one stereo pair per period of ``cameras.yaml`` ``stereo``, each
    with new sensor noise; the valve detector on the pair and the marker detector on the left image.

    The vehicle is seated once, off the nominal docked pose by a draw of ``seat_offset_std`` (position in
    m, attitude in rad), then does not move. Returns ``frames`` and the ``valve`` and ``marker`` position
    estimates (N x 3, left camera frame), one row per frame where the detector answered.
    """
    panel, layout, cameras = load_panel(), load_layout(), load_camera_config()
    camera = StereoCamera(cameras, panel, layout)
    T_wp = T_world_panel(panel)
    pos_std_m, rpy_std_rad = seat_offset_std
    seat = pose_to_T(rng.normal(0.0, pos_std_m, 3), rng.normal(0.0, rpy_std_rad, 3))
    T_world_body = T_wp @ docking_pose_in_panel(layout.docked_x_m) @ seat
    scene = StereoScene(T_wp, valve_angle_rad=valve_angle_rad)
    valve = ValveDetector(panel.valve, camera.intrinsics, camera.baseline_m)
    marker = MarkerDetector(panel.marker.dictionary, camera.intrinsics)
    n_frames = int(round(duration_s * cameras.stereo.rate_hz))
    valve_positions, marker_positions = [], []
    for k in range(n_frames):
        t_s = k * cameras.stereo.period_s
        left, right = camera.render(T_world_body, scene, rng)
        v = valve.detect(left, right, t_s)
        if v is not None:
            valve_positions.append(v.T_camera_object[:3, 3])
        m = marker.detect(left, t_s, panel.marker.id, panel.marker.size_m, DetectionKind.CONNECTOR)
        if m is not None:
            marker_positions.append(m.T_camera_object[:3, 3])
    return {"frames": n_frames, "valve": np.array(valve_positions).reshape(-1, 3),
            "marker": np.array(marker_positions).reshape(-1, 3)}
