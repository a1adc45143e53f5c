"""Valve detection with the stereo pair: colour marks, triangulation and an SVD rigid fit (paper sec. V).

The quarter-turn valve's T-shaped handle has three painted ends, at ``handle_radius_m`` from the valve
axis and at 0, 90 and 180 degrees about it. The detector follows the paper:

1. **Colour.** A hue-saturation histogram of the paint is built once from a sample patch of the
   configured colour (``panel.yaml`` ``valve.mark_hsv``, spread a little in hue, saturation and value to
   stand for shading). Each image is converted to HSV and back-projected onto that histogram
   (``cv2.calcBackProject``, the method the paper cites as [10]); dark or grey pixels are masked out, the
   result is thresholded, cleaned by a morphological opening and closing, and split into connected
   components. Each component of plausible size is a mark; its centre is the back-projection-weighted
   centroid (sub-pixel).
2. **Stereo.** Exactly three marks must be found in each image. Left and right marks are paired on the
   same image row within a tolerance and with a disparity inside the working depth range
   (:mod:`perception.stereo`); every pairing that passes is triangulated and the one whose triangle best
   matches the handle's model (sides ``2 r``, ``r sqrt 2``, ``r sqrt 2``) is kept.
3. **Pose.** The marks are labelled from the T's shape (the stem end is opposite the longest side; of the
   two bar ends, the 0-degree one is the one that makes the valve axis point away from the camera, into the
   panel) and the rigid transform between them and the 3D model is found by SVD (eqs. 7-11,
   :func:`estimators.rigid_transform.rigid_transform`).
4. **Angle.** The handle's rotation about the valve axis is measured against the panel's orientation as
   seen from the docked vehicle (``R_panel_camera``) and snapped to the nearest quarter turn.

The reported pose ``T_camera_object`` is the handle's frame in the left camera's optical frame: origin at
the valve centre (the middle of the bar), x along the valve axis into the panel, and oriented like the
panel frame P when the handle is at angle 0 (at angle ``a`` it is P rotated by ``a`` about x). Its
``extras`` hold ``valve_angle_rad`` (snapped to 0, pi/2, pi or 3 pi/2), ``valve_angle_raw_rad`` (the
measurement, in [-pi, pi)) and ``model_error_m`` (worst difference between a measured and a model side).
Its ``covariance`` is on ``[x, y, z, rx, ry, rz]`` (position, and a small rotation vector about the camera
axes, as :mod:`perception.panel`), propagated from an assumed noise on the marks' centres.

Rejections (``detect`` returns None, never a guess): not exactly three marks in either image, marks of very
different sizes, no left-right pairing that passes the stereo checks, a triangle inconsistent with the
model by more than ``max_model_error_m``, a mark whose area differs from the area a whole mark at its
triangulated position would have by more than ``mark_area_tolerance``, or whose left and right areas
disagree by more than ``max_stereo_area_mismatch`` (a mark partly hidden, whose centroid is shifted), or
an angle far from any quarter turn. A sliver of a mark hidden passes these checks and shifts the estimate
by up to 2-3 mm; tighter tolerances would also reject good frames in murky water or dim light.

Simplifications: marks are assumed to be the only paint-coloured things in view; the histogram is built
from a synthetic patch of the configured colour, not from a sample image of the real paint, so it does not
adapt to changes of light (the paper's conclusions note that colour detection needed such adjustments).

    detector = ValveDetector(panel.valve, intrinsics, baseline_m=0.12)
    detection = detector.detect(left_bgr, right_bgr, t_s=12.3)
    if detection is not None:
        angle = detection.extras["valve_angle_rad"]
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Annotated, Any

import cv2
import numpy as np
from numpy.typing import ArrayLike
from pydantic import Field

from iauv.estimators.rigid_transform import DegeneratePointsError, rigid_transform
from iauv.geometry import Array, inv_T, make_T, rot_x, wrap_angle
from iauv.perception.stereo import disparity_range_px, stereo_pairs_ok, triangulate
from iauv.vehicles.hal import Detection, DetectionKind
from iauv.vehicles.layout import PanelConfig, Positive, Strict, T_body_stereo, Valve, load_layout

# The three painted ends, as angles about the valve axis from the handle's 0 direction (P y at angle 0).
MARK_ANGLES_RAD = (0.0, math.pi / 2, math.pi)
QUARTER_TURN_RAD = math.pi / 2


class ValveDetectorParams(Strict):
    """Tuning of the colour segmentation and of the plausibility checks. All defaults are this project's
    choices for 640 x 480 images of marks 15 mm in radius seen from about 0.6 m (about 10-15 px in radius)."""

    hue_bins: Annotated[int, Field(ge=2, le=180)] = 30          # 6 hue units per bin
    saturation_bins: Annotated[int, Field(ge=2, le=256)] = 32   # 8 saturation units per bin
    sample_hue_spread: Annotated[int, Field(ge=0, le=45)] = 6   # +/- H units around the paint's hue
    sample_saturation_spread: Annotated[int, Field(ge=0, le=255)] = 70
    min_saturation: Annotated[int, Field(ge=0, le=255)] = 70    # greys and the dark arm are not paint
    min_value: Annotated[int, Field(ge=0, le=255)] = 40
    backprojection_threshold: Annotated[int, Field(ge=1, le=255)] = 40
    morphology_kernel_px: Annotated[int, Field(ge=1, le=15)] = 3
    min_mark_area_px: Annotated[int, Field(ge=1)] = 20
    max_mark_area_px: Annotated[int, Field(ge=1)] = 6000
    max_mark_area_ratio: Annotated[float, Field(ge=1.0)] = 2.5  # largest / smallest mark in one image
    mark_area_tolerance: Annotated[float, Field(gt=0, lt=1)] = 0.3  # measured vs expected area, relative
    max_stereo_area_mismatch: Annotated[float, Field(gt=0, lt=1)] = 0.10  # same mark, left vs right
    max_row_error_px: Positive = 3.0                            # epipolar tolerance (rectified pair)
    min_depth_m: Positive = 0.2                                 # working range of the docked pair
    max_depth_m: Positive = 2.0
    max_model_error_m: Positive = 0.006                         # side lengths vs the handle model
    max_snap_error_rad: Positive = 0.35                         # about 20 deg off a quarter turn
    centroid_noise_px: Positive = 0.15  # std of a mark's centre, for the covariance: chosen so that the
                                        # normalised pose errors on the stub's renders average just below
                                        # their expected value (tests/test_valve_detector.py)


@dataclass(frozen=True)
class Mark:
    """One colour blob: sub-pixel centre and area in pixels."""

    uv: tuple[float, float]
    area_px: int


# ---------------------------------------------------------------------------------------------------------
# The valve's model


def valve_mark_points(valve: Valve, angle_rad: float = 0.0) -> Array:
    """The three painted ends (3 x 3, rows in MARK_ANGLES_RAD order) in the valve body frame (parallel to P,
    origin at the valve centre) with the handle at ``angle_rad``: ``r (0, cos(phi + a), sin(phi + a))``."""
    r = valve.handle_radius_m
    return np.array([[0.0, r * math.cos(phi + angle_rad), r * math.sin(phi + angle_rad)]
                     for phi in MARK_ANGLES_RAD])


def T_panel_valve(panel: PanelConfig, angle_rad: float = 0.0) -> Array:
    """The valve handle's frame in P: at the valve centre, P's axes turned by ``angle_rad`` about P x."""
    return make_T(rot_x(angle_rad), panel.valve.position_m)


def snap_quarter_turn(angle_rad: float) -> float:
    """The nearest multiple of pi/2, in [0, 2 pi)."""
    k = int(round(float(angle_rad) / QUARTER_TURN_RAD)) % 4
    return k * QUARTER_TURN_RAD


# ---------------------------------------------------------------------------------------------------------
# The detector


def _default_R_panel_camera() -> Array:
    """R_panel_camera of the left stereo camera when docked: the body's axes are then parallel to P's."""
    return T_body_stereo(load_layout(), "left")[:3, :3].copy()


def _intrinsics_K(intrinsics: Any) -> Array:
    K = getattr(intrinsics, "K", intrinsics)
    K = K() if callable(K) else K
    return np.asarray(K, dtype=float).reshape(3, 3)


class ValveDetector:
    """Finds the valve's three painted ends in a stereo pair and returns the valve pose and angle.

    ``intrinsics`` is a camera model with a 3 x 3 ``K`` (``CameraIntrinsics``) or the matrix itself; both
    cameras of the pair share it. ``R_panel_camera`` is the orientation of the left camera in P that the
    angle is measured against; by default the docked one from ``vehicles/config/layout.yaml``.
    """

    def __init__(self, valve_cfg: Valve, intrinsics: Any, baseline_m: float, *,
                 params: ValveDetectorParams | None = None, R_panel_camera: ArrayLike | None = None,
                 camera: str = "stereo_left") -> None:
        self.valve = valve_cfg
        self.K = _intrinsics_K(intrinsics)
        self.baseline_m = float(baseline_m)
        self.params = params or ValveDetectorParams()
        self.R_panel_camera = (np.asarray(R_panel_camera, dtype=float).reshape(3, 3)
                               if R_panel_camera is not None else _default_R_panel_camera())
        self.camera = camera
        self.model_points = valve_mark_points(valve_cfg, 0.0)
        r = valve_cfg.handle_radius_m
        self.model_sides_m = np.array([r * math.sqrt(2.0), r * math.sqrt(2.0), 2.0 * r])  # sorted
        self.hist = self._paint_histogram()
        k = self.params.morphology_kernel_px
        self._kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))

    # -- colour -------------------------------------------------------------------------------------------

    def _paint_histogram(self) -> np.ndarray:
        """Hue-saturation histogram of a synthetic sample patch of the paint (built once)."""
        p = self.params
        h0, s0, _ = (int(v) for v in self.valve.mark_hsv)
        hues = (h0 + np.arange(-p.sample_hue_spread, p.sample_hue_spread + 1)) % 180
        sats = np.arange(max(p.min_saturation, s0 - p.sample_saturation_spread),
                         min(255, s0 + p.sample_saturation_spread) + 1, 2)
        vals = np.arange(max(p.min_value, 60), 256, 16)
        H, S, V = np.meshgrid(hues, sats, vals, indexing="ij")
        patch = np.stack([H, S, V], axis=-1).reshape(1, -1, 3).astype(np.uint8)
        hist = cv2.calcHist([patch], [0, 1], None, [p.hue_bins, p.saturation_bins], [0, 180, 0, 256])
        cv2.normalize(hist, hist, 0, 255, cv2.NORM_MINMAX)
        return hist

    def backprojection(self, image_bgr: np.ndarray) -> np.ndarray:
        """Paint likelihood per pixel (uint8, 0..255), with too dark or too grey pixels set to 0."""
        p = self.params
        hsv = cv2.cvtColor(image_bgr, cv2.COLOR_BGR2HSV)
        bp = cv2.calcBackProject([hsv], [0, 1], self.hist, [0, 180, 0, 256], 1)
        colourful = cv2.inRange(hsv, (0, p.min_saturation, p.min_value), (180, 255, 255))
        return cv2.bitwise_and(bp, colourful)

    def find_marks(self, image_bgr: np.ndarray) -> list[Mark]:
        """Paint-coloured blobs of plausible size, with back-projection-weighted sub-pixel centres."""
        p = self.params
        bp = self.backprojection(image_bgr)
        _, binary = cv2.threshold(bp, p.backprojection_threshold, 255, cv2.THRESH_BINARY)
        binary = cv2.morphologyEx(binary, cv2.MORPH_OPEN, self._kernel)
        binary = cv2.morphologyEx(binary, cv2.MORPH_CLOSE, self._kernel)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(binary, connectivity=8)
        marks = []
        for i in range(1, n):
            x, y, w, h, area = (int(v) for v in stats[i])
            if not p.min_mark_area_px <= area <= p.max_mark_area_px:
                continue
            roi = (labels[y:y + h, x:x + w] == i) * bp[y:y + h, x:x + w].astype(float)
            total = roi.sum()
            if total <= 0.0:
                continue
            vs, us = np.mgrid[y:y + h, x:x + w]
            marks.append(Mark(uv=(float((roi * us).sum() / total), float((roi * vs).sum() / total)),
                              area_px=area))
        return marks

    # -- stereo and pose ----------------------------------------------------------------------------------

    def _areas_consistent(self, marks: list[Mark]) -> bool:
        areas = [m.area_px for m in marks]
        return max(areas) <= self.params.max_mark_area_ratio * min(areas)

    def _best_triangle(self, left: list[Mark], right: list[Mark]
                       ) -> tuple[Array, float, tuple[int, ...]] | None:
        """Triangulated marks (3 x 3, left frame, in the order of ``left``) of the left-right pairing that
        best fits the model, its model error and the pairing (``right[perm[i]]`` is ``left[i]``)."""
        p = self.params
        d_min, d_max = disparity_range_px(self.K, self.baseline_m, p.min_depth_m, p.max_depth_m)
        uv_left = np.array([m.uv for m in left])
        best: tuple[Array, float, tuple[int, ...]] | None = None
        for perm in itertools.permutations(range(3)):
            uv_right = np.array([right[j].uv for j in perm])
            if not stereo_pairs_ok(uv_left, uv_right, max_row_error_px=p.max_row_error_px,
                                   min_disparity_px=d_min, max_disparity_px=d_max).all():
                continue
            X = triangulate(self.K, self.baseline_m, uv_left, uv_right,
                            max_row_error_px=p.max_row_error_px, min_disparity_px=d_min)
            sides = np.sort([np.linalg.norm(X[a] - X[b]) for a, b in ((0, 1), (1, 2), (0, 2))])
            error = float(np.abs(sides - self.model_sides_m).max())
            if best is None or error < best[1]:
                best = (X, error, perm)
        return best

    def expected_mark_areas_px(self, X: Array, axis: Array) -> Array:
        """Image areas of whole discs of ``mark_radius_m`` at ``X`` (camera frame) with normal ``axis``:
        ``f^2 pi r^2 |n . X| / z^3``."""
        f2 = float(self.K[0, 0] * self.K[1, 1])
        return f2 * math.pi * self.valve.mark_radius_m ** 2 * np.abs(X @ axis) / X[:, 2] ** 3

    def _areas_as_expected(self, X: Array, left: list[Mark], right: list[Mark], axis: Array) -> bool:
        """A partly hidden mark is smaller than a whole one, and it is hidden differently in the two views
        (the occluder is close to the cameras): check each mark's area against the model's, and the ratio of
        its left and right areas against the model's ratio."""
        p = self.params
        expected_left = self.expected_mark_areas_px(X, axis)
        expected_right = self.expected_mark_areas_px(X - np.array([self.baseline_m, 0.0, 0.0]), axis)
        area_left = np.array([m.area_px for m in left], dtype=float)
        area_right = np.array([m.area_px for m in right], dtype=float)
        whole = np.all(np.abs(area_left / expected_left - 1.0) <= p.mark_area_tolerance) and \
            np.all(np.abs(area_right / expected_right - 1.0) <= p.mark_area_tolerance)
        mismatch = np.abs((area_left / area_right) / (expected_left / expected_right) - 1.0)
        return bool(whole and np.all(mismatch <= p.max_stereo_area_mismatch))

    def _pose_from_pixels(self, uv: Array, order: list[int]) -> Array:
        """T_camera_valve from paired mark centres (rows 0-2 left, 3-5 right) in a known labelling."""
        X = triangulate(self.K, self.baseline_m, uv[:3], uv[3:], max_row_error_px=np.inf,
                        min_disparity_px=1e-6)
        R, t = rigid_transform(X[order], self.model_points)
        return inv_T(make_T(R, t))

    def _covariance(self, uv: Array, order: list[int], T_camera_valve: Array, step_px: float = 0.05
                    ) -> Array | None:
        """Covariance (6 x 6) on ``[x, y, z, rx, ry, rz]`` (position in the camera frame and a small
        rotation vector about the camera axes, ``R = exp([r]x) R_hat``, as :mod:`perception.panel`):
        ``sigma^2 J J^T``, J the Jacobian of the pose with respect to the 12 mark coordinates (central
        differences), sigma = ``centroid_noise_px``."""
        J = np.empty((6, uv.size))
        R0 = T_camera_valve[:3, :3]
        for k in range(uv.size):
            cols = []
            for sign in (1.0, -1.0):
                d = np.zeros(uv.size)
                d[k] = sign * step_px
                try:
                    T = self._pose_from_pixels(uv + d.reshape(uv.shape), order)
                except (DegeneratePointsError, ValueError):
                    return None
                rvec, _ = cv2.Rodrigues(T[:3, :3] @ R0.T)
                cols.append(np.concatenate([T[:3, 3], rvec.ravel()]))
            J[:, k] = (cols[0] - cols[1]) / (2.0 * step_px)
        cov = self.params.centroid_noise_px ** 2 * (J @ J.T)
        cov = 0.5 * (cov + cov.T)
        return cov if np.all(np.isfinite(cov)) else None

    @staticmethod
    def _label_order(X: Array) -> list[int]:
        """Order the three points as the model's (0, 90, 180 deg): the 90-degree stem end is opposite the
        longest side; the 0-degree end is the bar end that makes the valve axis (0 deg x 90 deg, from the
        centre) point away from the camera, i.e. into the panel."""
        sides = [np.linalg.norm(X[(i + 1) % 3] - X[(i + 2) % 3]) for i in range(3)]  # side opposite i
        stem = int(np.argmax(sides))
        a, c = [i for i in range(3) if i != stem]
        centre = 0.5 * (X[a] + X[c])
        axis = np.cross(X[a] - centre, X[stem] - centre)
        if float(axis @ centre) < 0.0:      # camera at the origin: "into the panel" is along +centre
            a, c = c, a
        return [a, stem, c]

    def detect(self, left: np.ndarray, right: np.ndarray, t_s: float) -> Detection | None:
        """The valve's pose and angle from one stereo pair, or None if it is not seen reliably."""
        return self.estimate(self.find_marks(left), self.find_marks(right), t_s)

    def estimate(self, marks_left: list[Mark], marks_right: list[Mark], t_s: float) -> Detection | None:
        """Steps 2-4 (stereo, pose, angle) on marks already found in the left and right images."""
        p = self.params
        if len(marks_left) != 3 or len(marks_right) != 3:
            return None
        if not (self._areas_consistent(marks_left) and self._areas_consistent(marks_right)):
            return None
        found = self._best_triangle(marks_left, marks_right)
        if found is None or found[1] > p.max_model_error_m:
            return None
        X, model_error_m, perm = found
        order = self._label_order(X)
        A = X[order]                          # detected points, camera frame, in the model's order
        try:
            R, t = rigid_transform(A, self.model_points)    # B = R A + t (eq. 7), solved by eqs. 8-11
        except DegeneratePointsError:
            return None
        T_camera_valve = inv_T(make_T(R, t))  # (R, t) maps camera to valve coordinates
        marks_right = [marks_right[j] for j in perm]            # now paired with marks_left, row by row
        if not self._areas_as_expected(X, marks_left, marks_right, T_camera_valve[:3, 0]):
            return None
        R_panel_valve = self.R_panel_camera @ T_camera_valve[:3, :3]
        raw = float(wrap_angle(math.atan2(R_panel_valve[2, 1], R_panel_valve[1, 1])))  # roll about P x
        snapped = snap_quarter_turn(raw)
        if abs(float(wrap_angle(raw - snapped))) > p.max_snap_error_rad:
            return None
        uv = np.array([m.uv for m in marks_left] + [m.uv for m in marks_right])   # (6, 2)
        return Detection(
            kind=DetectionKind.VALVE, t_s=float(t_s), camera=self.camera, T_camera_object=T_camera_valve,
            covariance=self._covariance(uv, order, T_camera_valve),
            quality=float(max(0.0, 1.0 - model_error_m / p.max_model_error_m)),
            extras={"valve_angle_rad": snapped, "valve_angle_raw_rad": raw, "model_error_m": model_error_m},
        )
