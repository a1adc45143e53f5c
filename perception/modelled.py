"""The modelled perception mode: detections from the true poses, without rendering images.

Monte Carlo runs of a mission need many simulated minutes; rendering and running the image detectors
would dominate their cost. In the modelled mode a detection is produced straight from the truth, under the
same rules that make the image detectors succeed or fail, and with their accuracy as Gaussian noise:

- **Field of view.** A grid of points on the object (the panel's texture, the valve's three painted ends,
  a marker's four corners) is projected with the camera's intrinsics; at least ``min_visible_fraction`` of
  them must be in front of the camera and inside the image, ``edge_margin_px`` from its border. Close
  up, the panel also counts as visible when its texture covers ``min_image_coverage`` of the image. The
  valve must be seen by both stereo cameras.
- **Range and incidence.** The object's distance must be within ``[min_distance_m, max_distance_m]`` and
  the angle between the viewing ray and the object's face normal below ``max_incidence_deg``.
- **Dropout.** A visible object is still missed with ``dropout_probability`` (one draw per call).
- **Noise.** The true ``T_camera_object`` gets position noise along the camera axes and a small rotation
  about them, std ``std * (d / reference_distance_m) ** distance_exponent`` (or one exponent per axis,
  ``distance_exponents``); the panel also gets the image detector's systematic depth error
  ``depth_bias_m (d / reference_distance_m) ** depth_bias_exponent``.
- **Reported covariance.** For the panel, what the image detector reports from its own residuals and
  inliers, ``reported_*_std (d / reference_distance_m) ** reported_distance_exponent`` with ``d`` the
  detected pose's own distance (the law fitted on rendered images by
  :mod:`iauv.tools.perception_calibration`), not the true noise; for the other objects, the noise's own std,
  on ``[x, y, z, rx, ry, rz]`` as :mod:`iauv.perception.panel` documents.

Parameters are in ``vehicles/config/cameras.yaml`` ``modelled``; their sources are given there (the
image-mode panel detector's measured accuracy; the paper's repeatability figures for the valve and the
marker).

The detections have the image detectors' conventions (kind, camera name, object frame), so the same
consumers read them: the panel is P in the front camera; the valve is the handle frame of
:func:`perception.valve.T_panel_valve` in the left stereo camera, with ``extras["valve_angle_rad"]``
snapped to a quarter turn; the connector detection is, as the image mode's, the pose of the panel's
marker (:func:`perception.markers.T_panel_marker`), from which the consumer derives the connector; the jaw
marker is the marker's own frame. ``extras`` carry what the image detectors report where it can be modelled
(``inliers`` for the panel is a modelled count: ``nominal_inliers`` scaled by the visible fraction, flat
up to ``reference_distance_m`` and falling linearly to zero at ``inliers_zero_distance_m``, as the image
detector's count does), plus ``modelled = 1`` and ``visible_fraction``.

**Calibration errors.** The front camera is the unit as built (``cameras.yaml`` ``front.calibration_error``):
its true mount and intrinsics decide what it sees, and the reported pose is what a detector with the nominal
calibration makes of it (first order: the principal-point error turns it, the focal error scales its depth).

Simplifications: occlusion by the arm or the vehicle itself is not modelled, nor is lighting; noise is
independent from one call to the next (the image detectors' errors are partly correlated in time, e.g. the
valve marks' centroid shift the paper reports depends on the vantage point).

    perception = ModelledPerception(load_camera_config(), load_panel(), load_layout())
    detection = perception.panel(T_world_body, T_world_panel(panel), t_s, rng)
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from iauv.geometry import Array, inv_T, make_T, rpy_to_R, transform_points, wrap_angle
from iauv.perception import modelled_kernels as kernels
from iauv.perception.markers import T_panel_marker, marker_corners_m
from iauv.perception.valve import T_panel_valve, snap_quarter_turn, valve_mark_points
from iauv.vehicles.cameras import CameraConfig, CameraIntrinsics, ModelledConfig, ModelledObject
from iauv.vehicles.hal import Detection, DetectionKind
from iauv.vehicles.layout import CONFIG_DIR, LayoutConfig, PanelConfig, T_body_front_camera
from iauv.yamlsrc import load_yaml

_PANEL_GRID = (9, 7)     # points across the texture used for the visible fraction
# Lower bounds of the five in-image conditions of ModelledPerception._fraction_in_image: the four image
# bounds (>= 0) and the depth (> 1 mm).
_IN_IMAGE_LOWER = np.array([0.0, 0.0, 0.0, 0.0, np.nextafter(1e-3, 1.0)])


def _norm3(T: Array) -> float:
    """The length of a transform's translation, ``sqrt(x^2 + y^2 + z^2)`` summed in that order (as
    ``sum()`` of the squares did, bit for bit)."""
    x, y, z = T[:3, 3].tolist()
    return math.sqrt(x * x + y * y + z * z)


def _jaw_marker_size_m() -> float:
    """The jaw marker's side from ``vehicles/config/arm.yaml`` (section ``marker``)."""
    return float(load_yaml(CONFIG_DIR / "arm.yaml").data["marker"]["size_m"])


class ModelledPerception:
    """Detections of the panel, valve, connector and jaw marker from true poses (see the module doc)."""

    def __init__(self, camera_cfg: CameraConfig, panel_cfg: PanelConfig, layout_cfg: LayoutConfig,
                 noise_cfg: ModelledConfig | None = None) -> None:
        self.camera_cfg = camera_cfg
        self.panel_cfg = panel_cfg
        self.layout_cfg = layout_cfg
        self.cfg = noise_cfg or camera_cfg.modelled
        # The front camera as built (its true intrinsics and mount decide what it sees); what a detector
        # with the nominal calibration would report is :meth:`_as_calibrated`.
        front = camera_cfg.front
        self.front = front.true_intrinsics()
        self.stereo = camera_cfg.stereo.intrinsics()
        self.T_body_front = T_body_front_camera(layout_cfg) @ front.T_nominal_true()
        e = front.calibration_error
        nominal = front.intrinsics()
        self._pp_rotation = make_T(rpy_to_R([-e.principal_point_px[1] / nominal.fx,
                                             e.principal_point_px[0] / nominal.fx, 0.0]), [0.0, 0.0, 0.0])
        self._depth_scale = 1.0 / (1.0 + e.focal_rel)
        self._calibrated = bool(e.focal_rel or any(e.principal_point_px))
        self.T_left_right = make_T(np.eye(3), [layout_cfg.stereo_camera.baseline_m, 0.0, 0.0])
        w, h = panel_cfg.texture.width_m, panel_cfg.texture.height_m
        gy, gz = np.meshgrid(np.linspace(-w / 2, w / 2, _PANEL_GRID[0]),
                             np.linspace(-h / 2, h / 2, _PANEL_GRID[1]))
        self._panel_points = np.column_stack([np.zeros(gy.size), gy.ravel(), gz.ravel()])
        self._jaw_size_m: float | None = None
        self._bounds: dict[tuple[int, float], tuple[CameraIntrinsics, Array]] = {}
        self._std: dict[int, tuple[ModelledObject, Array]] = {}
        u, v = np.meshgrid(np.linspace(0, self.front.width - 1, 16),
                           np.linspace(0, self.front.height - 1, 12))
        pix = np.column_stack([u.ravel(), v.ravel(), np.ones(u.size)])
        self._front_rays = pix @ np.linalg.inv(self.front.K).T

    # -- the generic rule -----------------------------------------------------------------------------
    def visible_fraction(self, intrinsics: CameraIntrinsics, T_world_camera: ArrayLike,
                         points_world: ArrayLike, margin_px: float = 0.0) -> float:
        """Fraction of the points in front of the camera and inside the image (``margin_px`` in)."""
        return self._fraction_in_image(intrinsics, inv_T(T_world_camera), points_world, margin_px)

    def _fraction_in_image(self, intrinsics: CameraIntrinsics, T_camera_frame: Array, points: ArrayLike,
                           margin_px: float) -> float:
        """:meth:`visible_fraction` of points given in a frame F, with ``T_camera_frame`` = T_camera_F.

        With q = K (R p + t) a point's homogeneous pixel, "in front and inside the image" is five linear
        conditions on q: ``q_z > 0`` (taken as > 1 mm) and ``lo q_z <= q_x <= hi q_z`` and the same for
        ``q_y``, with the image bounds ``lo``, ``hi`` of each axis. They are the columns of one (3 x 5)
        matrix ``B`` (cached per camera and margin), so the test is one product and one comparison per point
        (:func:`perception.modelled_kernels.fraction_in_image`)."""
        key = (id(intrinsics), margin_px)
        cached = self._bounds.get(key)
        if cached is None or cached[0] is not intrinsics:
            lo = -0.5 + margin_px
            B = np.array([[1.0, -1.0, 0.0, 0.0, 0.0],
                          [0.0, 0.0, 1.0, -1.0, 0.0],
                          [-lo, intrinsics.width - 0.5 - margin_px, -lo, intrinsics.height - 0.5 - margin_px,
                           1.0]])
            cached = (intrinsics, intrinsics.K.T @ B)
            self._bounds[key] = cached
        P = np.asarray(points, dtype=float).reshape(-1, 3)
        return kernels.fraction_in_image(cached[1], np.asarray(T_camera_frame, dtype=float), P,
                                         _IN_IMAGE_LOWER)

    def image_coverage(self, T_world_camera: ArrayLike, T_world_panel: ArrayLike) -> float:
        """Fraction of the front image (a 16 x 12 grid of pixels) whose rays meet the panel's texture."""
        return self._coverage(inv_T(T_world_camera) @ np.asarray(T_world_panel, dtype=float))

    def _coverage(self, T_camera_panel: Array) -> float:
        """:meth:`image_coverage` given ``T_camera_panel``."""
        T = T_camera_panel
        n, t = T[:3, 0], T[:3, 3]
        rays = self._front_rays
        along = rays @ n
        hit = along * float(n @ t) > 0             # the ray meets the panel's plane in front of the camera
        s = float(n @ t) / np.where(hit, along, 1.0)
        yz = (rays * s[:, None] - t) @ T[:3, 1:3]  # P (y, z) of the ray's point on the plane
        w, h = self.panel_cfg.texture.width_m, self.panel_cfg.texture.height_m
        inside = hit & (np.abs(yz[:, 0]) <= w / 2) & (np.abs(yz[:, 1]) <= h / 2)
        return int(np.count_nonzero(inside)) / len(rays)

    def observe(self, kind: DetectionKind, camera: str, intrinsics: CameraIntrinsics,
                T_world_camera: ArrayLike, T_world_object: ArrayLike, visible_points_world: ArrayLike | None,
                rng: np.random.Generator, t_s: float, *, params: ModelledObject,
                into_face_world: ArrayLike | None = None, also_seen_by: ArrayLike | None = None,
                extras: dict[str, float] | None = None) -> Detection | None:
        """One modelled detection, or None when the object is not visible or the frame drops out.

        ``into_face_world`` is the object's face normal pointing away from a viewer in front of it (the
        incidence rule is skipped without it); ``also_seen_by`` is another camera pose (same intrinsics)
        that must see the points too (the right camera of the stereo pair). ``visible_points_world`` None
        means the caller has checked visibility itself (its ``extras`` should then say how much is seen).
        """
        T_camera_world = inv_T(T_world_camera)
        T_camera_object = T_camera_world @ np.asarray(T_world_object, dtype=float)
        into_face = None if into_face_world is None else \
            T_camera_world[:3, :3] @ np.asarray(into_face_world, dtype=float)
        if not self._in_range(T_camera_object, params, into_face):
            return None
        margin = params.edge_margin_px
        fraction = 1.0
        if visible_points_world is not None:
            fraction = self._fraction_in_image(intrinsics, T_camera_world, visible_points_world, margin)
            if fraction < params.min_visible_fraction:
                return None
        if also_seen_by is not None and visible_points_world is not None:
            other = self.visible_fraction(intrinsics, also_seen_by, visible_points_world, margin)
            if other < params.min_visible_fraction:
                return None
            fraction = min(fraction, other)
        return self._noisy(kind, camera, T_camera_object, rng, t_s, params, fraction, extras)

    @staticmethod
    def _in_range(T_camera_object: Array, params: ModelledObject, into_face_camera: Array | None) -> bool:
        """The range and incidence rules (``into_face_camera``: the face normal in the camera frame)."""
        x, y, z = T_camera_object[:3, 3].tolist()
        d = math.sqrt(x * x + y * y + z * z)
        if not (params.min_distance_m <= d <= params.max_distance_m) or z <= 0:
            return False
        if into_face_camera is not None:
            n0, n1, n2 = into_face_camera.tolist()
            # The viewing ray (camera to object) against the normal: the incidence angle's cosine.
            cos_incidence = (x * n0 + y * n1 + z * n2) / (d * math.sqrt(n0 * n0 + n1 * n1 + n2 * n2))
            if cos_incidence < math.cos(math.radians(params.max_incidence_deg)):
                return False
        return True

    def _noisy(self, kind: DetectionKind, camera: str, T_camera_object: Array, rng: np.random.Generator,
               t_s: float, params: ModelledObject, fraction: float,
               extras: dict[str, float] | None) -> Detection | None:
        """The dropout draw and the pose noise of a visible object (see the module docstring)."""
        if rng.random() < params.dropout_probability:
            return None
        cached = self._std.get(id(params))
        if cached is None or cached[0] is not params:
            exponents = np.array(params.distance_exponents if params.distance_exponents is not None
                                 else [params.distance_exponent] * 6)
            reported = getattr(params, "reported_position_std_m", None)
            rep = None if reported is None else np.array([*reported, *params.reported_rotation_std_rad])
            cached = (params, np.array([*params.position_std_m, *params.rotation_std_rad]), exponents, rep)
            self._std[id(params)] = cached
        d = _norm3(T_camera_object)
        ratio = d / params.reference_distance_m
        std = cached[1] * ratio ** cached[2]
        noise = rng.standard_normal(6) * std            # position along the camera axes, then rotation
        bias = getattr(params, "depth_bias_m", 0.0)
        if bias:
            noise[2] += bias * ratio ** params.depth_bias_exponent
        T = kernels.perturbed_pose(T_camera_object, noise)
        ex = {"modelled": 1.0, "visible_fraction": fraction}
        if extras:
            ex.update(extras)
        if cached[3] is None:
            reported = std
        else:       # the image detector's law, at the distance the detection itself gives (not the truth's)
            d_detected = _norm3(T)
            ratio_detected = d_detected / params.reference_distance_m
            reported = cached[3] * ratio_detected ** params.reported_distance_exponent
        covariance = np.zeros(36)
        covariance[::7] = reported * reported          # np.diag's values, without its generic checks
        return Detection(kind=kind, t_s=float(t_s), camera=camera, T_camera_object=T,
                         covariance=covariance.reshape(6, 6), quality=1.0, extras=ex)

    # -- the four objects -----------------------------------------------------------------------------
    def panel(self, T_world_body: ArrayLike, T_world_panel: ArrayLike, t_s: float,
              rng: np.random.Generator) -> Detection | None:
        """The panel frame P in the front camera (as :class:`perception.panel.PanelDetector`). Visible when
        at least ``min_visible_fraction`` of the texture is in the image, or, close up, when the texture
        covers at least ``min_image_coverage`` of the image (the image detector needs enough texture in
        view, not the whole panel)."""
        T_camera_panel = kernels.relative_pose(np.asarray(T_world_body, dtype=float), self.T_body_front,
                                               np.asarray(T_world_panel, dtype=float))
        p = self.cfg.panel
        fraction = self._fraction_in_image(self.front, T_camera_panel, self._panel_points, p.edge_margin_px)
        if fraction < p.min_visible_fraction and self._coverage(T_camera_panel) < p.min_image_coverage:
            return None
        if not self._in_range(T_camera_panel, p, T_camera_panel[:3, 0]):   # P's x points into the face
            return None
        reported = self._as_calibrated(T_camera_panel) if self._calibrated else T_camera_panel
        det = self._noisy(DetectionKind.PANEL, "front", reported, rng, t_s, p, fraction, None)
        if det is None:
            return None
        d = _norm3(det.T_camera_object)
        falloff = (p.inliers_zero_distance_m - d) / (p.inliers_zero_distance_m - p.reference_distance_m)
        inliers = round(p.nominal_inliers * fraction * min(1.0, max(0.0, falloff)))
        det.extras["inliers"] = float(inliers)
        return det

    def _as_calibrated(self, T_camera_object: Array) -> Array:
        """The pose a detector with the nominal intrinsics reports for the true ``T_camera_object``, to first
        order: a principal-point error turns the rays by (du / f, dv / f); a focal error ``e`` makes the
        object look ``1 + e`` times larger, hence that much nearer along the optical axis."""
        T = self._pp_rotation @ T_camera_object
        T[2, 3] *= self._depth_scale
        return T

    def valve(self, T_world_left_camera: ArrayLike, T_world_panel: ArrayLike, valve_angle_rad: float,
              t_s: float, rng: np.random.Generator) -> Detection | None:
        """The valve handle's frame in the left stereo camera (as :class:`perception.valve.ValveDetector`):
        the three painted ends must be seen by both cameras. ``valve_angle_rad`` is the true handle angle;
        the reported one is measured with the rotation noise about the valve axis, then snapped."""
        T_world_panel = np.asarray(T_world_panel, dtype=float)
        T_world_valve = T_world_panel @ T_panel_valve(self.panel_cfg, valve_angle_rad)
        marks = transform_points(T_world_valve, valve_mark_points(self.panel_cfg.valve))
        T_left = np.asarray(T_world_left_camera, dtype=float)
        det = self.observe(DetectionKind.VALVE, "stereo_left", self.stereo, T_left, T_world_valve, marks, rng,
                           t_s, params=self.cfg.valve, into_face_world=T_world_panel[:3, 0],
                           also_seen_by=T_left @ self.T_left_right)
        if det is None:
            return None
        # The handle angle as measured: the noisy handle frame's rotation about the valve axis, in P.
        R_panel_handle = (inv_T(T_world_panel) @ T_left)[:3, :3] @ det.T_camera_object[:3, :3]
        raw = float(wrap_angle(math.atan2(R_panel_handle[2, 1], R_panel_handle[1, 1])))
        det.extras["valve_angle_raw_rad"] = raw
        det.extras["valve_angle_rad"] = snap_quarter_turn(raw)
        return det

    def connector(self, T_world_left_camera: ArrayLike, T_world_panel: ArrayLike, t_s: float,
                  rng: np.random.Generator) -> Detection | None:
        """The panel marker beside the connector, in the left stereo camera, kind CONNECTOR (as the image
        mode's marker detector: the consumer derives the connector with ``connector_from_marker``)."""
        T_world_marker = np.asarray(T_world_panel, dtype=float) @ T_panel_marker(self.panel_cfg)
        m = self.panel_cfg.marker
        return self.marker(DetectionKind.CONNECTOR, T_world_left_camera, T_world_marker, m.size_m, t_s, rng,
                           self.cfg.connector, marker_id=m.id)

    def jaw_marker(self, T_world_left_camera: ArrayLike, T_world_object: ArrayLike, t_s: float,
                   rng: np.random.Generator, size_m: float | None = None) -> Detection | None:
        """The jaw's marker (its frame ``T_world_object``) in the left stereo camera, kind JAW_MARKER; the
        marker's side defaults to ``vehicles/config/arm.yaml`` ``marker.size_m``."""
        if size_m is None:
            if self._jaw_size_m is None:
                self._jaw_size_m = _jaw_marker_size_m()
            size_m = self._jaw_size_m
        return self.marker(DetectionKind.JAW_MARKER, T_world_left_camera, T_world_object, size_m, t_s, rng,
                           self.cfg.jaw_marker)

    def marker(self, kind: DetectionKind, T_world_camera: ArrayLike, T_world_marker: ArrayLike, size_m: float,
               t_s: float, rng: np.random.Generator, params: ModelledObject,
               marker_id: int | None = None) -> Detection | None:
        """A square marker (ArUco frame: z out of the printed face) seen by the left stereo camera."""
        T_world_marker = np.asarray(T_world_marker, dtype=float)
        corners = transform_points(T_world_marker, marker_corners_m(size_m))
        extras = {} if marker_id is None else {"marker_id": float(marker_id)}
        return self.observe(kind, "stereo_left", self.stereo, T_world_camera, T_world_marker, corners, rng,
                            t_s, params=params, into_face_world=-T_world_marker[:3, 2], extras=extras)
