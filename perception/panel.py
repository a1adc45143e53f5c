"""Panel detection with ORB features against the known template (paper sec. III).

"For each gathered image, a set of features is extracted and matched against the pre-computed set of
features detected in the a priori known template. When a sufficient number of these features are matched,
the position/orientation of the panel can be accurately estimated." The pipeline here:

1. ORB features of the template, computed once, at several template scales (full size, 1/2, 1/4, 1/8) so
   that the panel is matched from 0.3 m to 6-7 m; each template keypoint is stored as a point on the
   panel face in metres (frame P, x = 0).
2. ORB on the image (or on the region ``roi_hint`` around where the filter predicts the panel).
3. Brute-force Hamming k-NN (k = 2) matching with Lowe's ratio test, against all template scales, or,
   with a region hint, only those whose size can match the panel's expected size in the image.
4. RANSAC homography from panel-face metres to pixels; plausibility checks on it (enough inliers, the
   projected texture outline is a convex, non-degenerate quadrilateral of reasonable size).
5. Pose of P in the camera from the inlier correspondences: ``cv2.solvePnP`` with IPPE (planar), refined
   by Levenberg-Marquardt.
6. Dense refinement (this project's addition; the paper stops at the features): ECC alignment of a
   template mip level onto the image from that pose's homography, then IPPE on a grid of texture points
   through the refined homography. ORB keypoints sit on pyramid grids (at the template's 1/8 scale a
   keypoint is only good to ~1 cm on the panel), so the feature pose is tilted by up to a few degrees;
   the refinement brings that to a few tenths. When the whole texture correlates poorly (part of it is
   hidden) the alignment is redone on the matched region only; when that fails too, or moves the matched
   region more than a few pixels, the feature pose is kept.
7. Checks that the panel is in front of the camera, facing it, within the range and with a small
   reprojection error of the features; an unrefined pose whose tilt is poorly determined (features on a
   small part of a mostly hidden panel) is dropped.
8. Covariance from the features' reprojection residual: ``sigma^2 (J^T J)^-1`` with J the Jacobian of the
   projections with respect to the pose, times a configurable inflation for unmodelled errors (and a
   configured factor when refined).

The detected pose is ``T_camera_object`` = the pose of P in the camera optical frame (x right, y down,
z forward). P has its origin at the texture's centre, x into the panel, y right, z down; the texture
image's x axis runs along P y and its y axis along P z.

The covariance in :attr:`vehicles.hal.Detection.covariance` is on ``[x, y, z, rx, ry, rz]``: position of
P in the camera frame and a small rotation vector about the camera axes (``R = exp([r]x) R_hat``). It is
not on roll-pitch-yaw of ``T_camera_object``: a panel facing the camera sits exactly at the ZYX gimbal
lock of that rotation (pitch = -90 deg), where roll-pitch-yaw covariances are undefined.

Algorithmic defaults are in ``vehicles/config/cameras.yaml`` ``panel_detector``. On rendered 640 x 480
images (``tests/test_panel_detector.py``) the position error is about a millimetre at 2 m (95th
percentile < 5 mm within 2.5 m) and the rotation error a few tenths of a degree; with a region hint a
frame takes well under 16 ms on one core (``benchmarks/bench_panel.py``). A blank, noisy, texture-free or
wrong-texture image gives None. Simplification: rendered images have no lens distortion, motion blur or
changing light, so real images would do worse.

    detector = PanelDetector.from_config()
    detection = detector.detect(image, t_s=12.4, roi_hint=(200, 150, 460, 340))
    if detection is not None:
        T_camera_panel = detection.T_camera_object
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import ArrayLike

from iauv.geometry import Array, make_T
from iauv.perception.texture import load_panel_texture, texture_px_to_panel, texture_to_panel_homography
from iauv.vehicles.cameras import CameraIntrinsics, PanelDetectorConfig, load_camera_config
from iauv.vehicles.hal import Detection, DetectionKind
from iauv.vehicles.layout import PanelConfig, load_panel

RoiHint = Sequence[float]   # (x0, y0, x1, y1) in pixels
_RANSAC_SEED = 20140914


def _rodrigues_left(R: Array, r: Array) -> Array:
    """exp([r]x) @ R."""
    dR, _ = cv2.Rodrigues(np.asarray(r, dtype=float).reshape(3, 1))
    return dR @ R


def panel_roi(intrinsics: CameraIntrinsics, T_camera_panel: ArrayLike, texture_size_m: tuple[float, float],
              margin_px: float = 0.0) -> tuple[float, float, float, float] | None:
    """Bounding box (x0, y0, x1, y1) in pixels of the texture as seen from the pose ``T_camera_panel``
    (e.g. the filter's prediction), grown by ``margin_px`` and clipped to the image; None if not in view."""
    w, h = texture_size_m
    corners = np.array([[0.0, -w / 2, -h / 2], [0.0, w / 2, -h / 2], [0.0, w / 2, h / 2],
                        [0.0, -w / 2, h / 2]])
    T = np.asarray(T_camera_panel, dtype=float)
    p = corners @ T[:3, :3].T + T[:3, 3]
    if np.any(p[:, 2] <= 0.05):
        return None
    q = p @ intrinsics.K.T
    uv = q[:, :2] / q[:, 2:3]
    x0, y0 = uv.min(axis=0) - margin_px
    x1, y1 = uv.max(axis=0) + margin_px
    x0, y0 = max(0.0, x0), max(0.0, y0)
    x1, y1 = min(float(intrinsics.width), x1), min(float(intrinsics.height), y1)
    if x1 <= x0 or y1 <= y0:
        return None
    return (float(x0), float(y0), float(x1), float(y1))


class PanelDetector:
    """ORB template matching, RANSAC homography and planar PnP for the pose of the textured panel."""

    kind = DetectionKind.PANEL

    def __init__(self, template_image: np.ndarray, texture_size_m: tuple[float, float],
                 intrinsics: CameraIntrinsics, n_features: int | None = None, *,
                 config: PanelDetectorConfig | None = None, camera: str = "front") -> None:
        self.config = config or load_camera_config().panel_detector
        self.intrinsics = intrinsics
        self.texture_size_m = (float(texture_size_m[0]), float(texture_size_m[1]))
        self.camera = camera
        c = self.config
        self.n_features = int(n_features or c.n_features)
        self._orb = cv2.ORB_create(nfeatures=self.n_features, scaleFactor=c.scale_factor, nlevels=c.n_levels,
                                   edgeThreshold=c.patch_size_px, patchSize=c.patch_size_px,
                                   fastThreshold=c.fast_threshold)
        self._matcher = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=False)
        gray = template_image if template_image.ndim == 2 else \
            cv2.cvtColor(template_image, cv2.COLOR_BGR2GRAY)
        self._template_shape = gray.shape
        self._template = self._template_features(gray)
        self._all_points = np.vstack([p for _, p, _ in self._template])
        self._all_descriptors = np.vstack([d for _, _, d in self._template])
        self._subsets: dict[tuple[int, ...], tuple[Array, np.ndarray]] = {}
        self._ecc_pyramid = [gray.astype(np.float32)]
        while min(self._ecc_pyramid[-1].shape) > 48:
            self._ecc_pyramid.append(cv2.pyrDown(self._ecc_pyramid[-1]))
        gy, gz = np.meshgrid(np.linspace(-0.45, 0.45, 10) * self.texture_size_m[0],
                             np.linspace(-0.45, 0.45, 8) * self.texture_size_m[1])
        self._ecc_grid_m = np.column_stack([gy.ravel(), gz.ravel()])
        w, h = self.texture_size_m
        self._outline_m = np.array([[-w / 2, -h / 2], [w / 2, -h / 2], [w / 2, h / 2], [-w / 2, h / 2]])

    @classmethod
    def from_config(cls, panel_cfg: PanelConfig | None = None, intrinsics: CameraIntrinsics | None = None,
                    template_image: np.ndarray | None = None) -> PanelDetector:
        """The detector as the vehicle uses it: shipped texture, panel size, front camera intrinsics."""
        panel_cfg = panel_cfg or load_panel()
        cams = load_camera_config()
        return cls(load_panel_texture() if template_image is None else template_image,
                   (panel_cfg.texture.width_m, panel_cfg.texture.height_m),
                   intrinsics or cams.front.intrinsics(), config=cams.panel_detector)

    # -----------------------------------------------------------------------------------------------
    def _template_features(self, gray: np.ndarray) -> list[tuple[float, Array, np.ndarray]]:
        """ORB keypoints of the template at each configured scale: (scale, panel-face points (y, z) in
        metres, descriptors) per scale."""
        c = self.config
        out: list[tuple[float, Array, np.ndarray]] = []
        per_scale = max(50, c.template_features // len(c.template_scales))
        orb = cv2.ORB_create(nfeatures=per_scale, scaleFactor=c.scale_factor, nlevels=c.template_levels,
                             edgeThreshold=c.patch_size_px, patchSize=c.patch_size_px,
                             fastThreshold=c.fast_threshold)
        h, w = gray.shape
        for s in c.template_scales:
            img = gray if s == 1.0 else cv2.resize(gray, (round(w * s), round(h * s)),
                                                   interpolation=cv2.INTER_AREA)
            # Pad with the border colour so features near the texture's edge are described too.
            pad = c.patch_size_px
            padded = cv2.copyMakeBorder(img, pad, pad, pad, pad, cv2.BORDER_REPLICATE)
            kps, desc = orb.detectAndCompute(padded, None)
            if desc is None:
                continue
            uv = np.array([k.pt for k in kps], dtype=float) - pad
            uv0 = (uv + 0.5) * (w / img.shape[1]) - 0.5            # back to full-size texture pixels
            out.append((float(s), texture_px_to_panel(uv0, gray.shape, self.texture_size_m)[:, 1:], desc))
        if not out:
            raise ValueError("the template has no ORB features")
        return out

    def _template_subset(self, roi_hint: RoiHint | None) -> tuple[Array, np.ndarray]:
        """Template points and descriptors to match against. With a region hint, only the template scales
        whose size can match the panel's expected size in the image (the hint's size) through the two ORB
        pyramids, with a margin of ``template_scale_margin``; without one, all of them."""
        if roi_hint is None:
            return self._all_points, self._all_descriptors
        c = self.config
        x0, y0, x1, y1 = (float(v) for v in roi_hint)
        width_px = max(x1 - x0, (y1 - y0) * self.texture_size_m[0] / self.texture_size_m[1], 1.0)
        tex_w = self._template_shape[1]
        lo = c.scale_factor ** -(c.n_levels - 1) / c.template_scale_margin
        hi = c.scale_factor ** (c.template_levels - 1) * c.template_scale_margin
        key = tuple(i for i, (s, _, _) in enumerate(self._template) if lo <= tex_w * s / width_px <= hi)
        if not key:
            return self._all_points, self._all_descriptors
        if key not in self._subsets:
            self._subsets[key] = (np.vstack([self._template[i][1] for i in key]),
                                  np.vstack([self._template[i][2] for i in key]))
        return self._subsets[key]

    @property
    def template_size(self) -> int:
        return len(self._all_descriptors)

    # -----------------------------------------------------------------------------------------------
    def detect(self, image: np.ndarray, t_s: float, roi_hint: RoiHint | None = None) -> Detection | None:
        """Detect the panel in ``image`` (BGR or grey); None when it is not found reliably.

        ``roi_hint`` (x0, y0, x1, y1) in pixels restricts the search to that box, grown by
        ``roi_margin_px`` (features outside it are not looked for: a wrong hint loses the detection, it
        cannot produce a wrong pose more easily than a full search).
        """
        c = self.config
        gray = full_gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        ih, iw = gray.shape
        ox, oy = 0, 0
        if roi_hint is not None:
            x0, y0, x1, y1 = (float(v) for v in roi_hint)
            m = c.roi_margin_px
            ox, oy = int(max(0, math.floor(x0 - m))), int(max(0, math.floor(y0 - m)))
            ex, ey = int(min(iw, math.ceil(x1 + m))), int(min(ih, math.ceil(y1 + m)))
            if ex - ox < 2 * c.patch_size_px or ey - oy < 2 * c.patch_size_px:
                return None
            gray = gray[oy:ey, ox:ex]
        kps, desc = self._orb.detectAndCompute(gray, None)
        if desc is None or len(kps) < c.min_inliers:
            return None
        points_m, descriptors = self._template_subset(roi_hint)
        pairs = self._matcher.knnMatch(desc, descriptors, k=2)
        q_idx, t_idx = [], []
        for pair in pairs:
            if len(pair) == 2 and pair[0].distance < c.ratio * pair[1].distance:
                q_idx.append(pair[0].queryIdx)
                t_idx.append(pair[0].trainIdx)
        if len(q_idx) < c.min_inliers:
            return None
        uv = np.array([kps[i].pt for i in q_idx], dtype=np.float64) + (ox, oy)
        yz = points_m[t_idx]
        # RANSAC draws from OpenCV's global generator: reseed it so that a detection depends on the image
        # only, not on what ran before (runs stay reproducible from their seed).
        cv2.setRNGSeed(_RANSAC_SEED)
        H, inl = cv2.findHomography(yz, uv, cv2.RANSAC, c.ransac_threshold_px, maxIters=c.ransac_iterations,
                                    confidence=0.999)
        if H is None or inl is None:
            return None
        inl = inl.ravel().astype(bool)
        n_inliers = int(inl.sum())
        if n_inliers < c.min_inliers or not self._plausible_homography(H):
            return None
        return self._pose(yz[inl], uv[inl], t_s, n_inliers, len(q_idx), full_gray)

    def _plausible_homography(self, H: Array) -> bool:
        c = self.config
        q = np.column_stack([self._outline_m, np.ones(4)]) @ H.T
        if not (np.all(q[:, 2] > 0) or np.all(q[:, 2] < 0)):
            return False                                   # the outline crosses the horizon: degenerate
        quad = q[:, :2] / q[:, 2:3]
        if not np.all(np.isfinite(quad)) or np.abs(quad).max() > 1e5:
            return False
        if not cv2.isContourConvex(quad.astype(np.float32).reshape(-1, 1, 2)):
            return False
        area = 0.5 * abs(float(np.dot(quad[:, 0], np.roll(quad[:, 1], 1)) -
                               np.dot(quad[:, 1], np.roll(quad[:, 0], 1))))
        if area < c.min_outline_area_px:
            return False
        sides = np.linalg.norm(quad - np.roll(quad, 1, axis=0), axis=1)
        if sides.min() <= 0 or sides.max() / sides.min() > c.max_outline_side_ratio:
            return False
        sv = np.linalg.svd(H / np.linalg.norm(H), compute_uv=False)
        return bool(sv[-1] / sv[0] > 1e-7)

    def _pose(self, yz: Array, uv: Array, t_s: float, n_inliers: int, n_matches: int,
              gray: np.ndarray) -> Detection | None:
        c = self.config
        K, dist = self.intrinsics.K, self.intrinsics.dist
        obj = np.column_stack([np.zeros(len(yz)), yz])               # panel-face points in P (x = 0)
        ok, rvec, tvec = cv2.solvePnP(obj, uv, K, dist, flags=cv2.SOLVEPNP_IPPE)
        if not ok:
            return None
        rvec, tvec = cv2.solvePnPRefineLM(obj, uv, K, dist, rvec, tvec)
        R, _ = cv2.Rodrigues(rvec)
        t = tvec.ravel()
        R_final, t_final, extras = R, t, {}
        if c.ecc_refinement:
            refined = self._refine_ecc(gray, R, t, uv)
            if refined is not None:
                R_final, t_final, correlation = refined
                extras = {"ecc_correlation": correlation}
        distance = float(np.linalg.norm(t_final))
        if t_final[2] <= 0 or not (c.min_distance_m <= distance <= c.max_distance_m):
            return None
        # Facing: P's x axis (into the panel) points away from the camera, within the incidence limit.
        if float(R_final[:, 0] @ (t_final / distance)) < math.cos(math.radians(c.max_incidence_deg)):
            return None
        proj, _ = cv2.projectPoints(obj, rvec, tvec, K, dist)
        res = (proj.reshape(-1, 2) - uv).ravel()
        rms = float(np.sqrt(np.mean(res * res) * 2.0))               # per point, in pixels
        if rms > c.max_reprojection_rms_px:
            return None
        cov = self._covariance(obj, R, t, res)
        if cov is None:
            return None
        whole = self._outline_in_image(R_final, t_final)
        if extras and whole:                           # refined by ECC: more accurate than the feature fit
            cov = cov * c.ecc_covariance_factor
        if not whole:
            # The texture runs off the image (close up): the tilt, and so the panel's yaw in the body,
            # is then far worse than the features' residual says (measured: several degrees at 0.6 m).
            floor = math.radians(c.partial_view_rotation_std_floor_deg) ** 2
            for i in (3, 4):
                cov[i, i] += max(0.0, floor - cov[i, i])
        elif math.degrees(math.sqrt(max(cov[3, 3], cov[4, 4]))) > c.max_unrefined_tilt_std_deg:
            return None                                # few features on a small part of the panel: the
            #                                            tilt is too weakly determined to be trusted
        quality = float(min(1.0, n_inliers / c.full_quality_inliers))
        extras.update({"inliers": float(n_inliers), "matches": float(n_matches), "reprojection_rms_px": rms})
        return Detection(kind=DetectionKind.PANEL, t_s=float(t_s), camera=self.camera,
                         T_camera_object=make_T(R_final, t_final), covariance=cov, quality=quality,
                         extras=extras)

    @staticmethod
    def _hull_mask(shape: tuple[int, ...], hull: np.ndarray) -> np.ndarray:
        mask = np.zeros(shape[:2], np.uint8)
        cv2.fillConvexPoly(mask, hull, 255)
        return mask

    def _refine_ecc(self, gray: np.ndarray, R: Array, t: Array,
                    inliers_uv: Array) -> tuple[Array, Array, float] | None:
        """Dense refinement of the feature-based pose: ECC image alignment (Evangelidis and Psarakis,
        "Parametric image alignment using enhanced correlation coefficient maximization", PAMI 2008) of a
        template mip level, at most ``ecc_max_template_px`` wide, onto the image, starting from the pose's
        homography; then planar PnP on a grid of texture points mapped through the refined homography.
        The whole texture is aligned first; when that correlates poorly (something hides part of it),
        only the region where the texture was matched takes part, disks around the inlier features within
        their convex hull, so that an occluder, which has no features, does not pull the alignment, and
        only grid points in that region are used. None (keep the feature pose) when ECC fails, correlates
        poorly or moves the matched region's corners more than ``ecc_max_corner_shift_px``."""
        c = self.config
        K = self.intrinsics.K
        H_img_m = K @ np.column_stack([R[:, 1], R[:, 2], t])             # panel face (y, z) -> pixels
        outline = np.column_stack([self._outline_m, np.ones(4)]) @ H_img_m.T
        if np.any(outline[:, 2] <= 0):
            return None
        quad = outline[:, :2] / outline[:, 2:3]
        width_px = max(float(np.linalg.norm(quad[1] - quad[0])), float(np.linalg.norm(quad[2] - quad[3])),
                       1.0)
        tex_w = self._template_shape[1]
        level = max(math.floor(math.log2(max(tex_w / width_px, 1.0))),
                    math.ceil(math.log2(max(tex_w / c.ecc_max_template_px, 1.0))))
        level = min(level, len(self._ecc_pyramid) - 1)
        template = self._ecc_pyramid[level]
        # Level pixels -> full-size texture pixels (pyrDown keeps pixel i of a level at pixel 2 i of the
        # level below) -> panel face (y, z).
        A = texture_to_panel_homography(self._template_shape, self.texture_size_m) @ \
            np.diag([2.0 ** level, 2.0 ** level, 1.0])
        # Align on the image region around the panel only (ECC differentiates its whole input image).
        h, w = gray.shape
        m = 2.0 * c.ecc_max_corner_shift_px + 4.0
        x0, y0 = int(max(0, math.floor(quad[:, 0].min() - m))), int(max(0, math.floor(quad[:, 1].min() - m)))
        x1, y1 = int(min(w, math.ceil(quad[:, 0].max() + m))), int(min(h, math.ceil(quad[:, 1].max() + m)))
        if x1 - x0 < 16 or y1 - y0 < 16:
            return None
        crop = gray[y0:y1, x0:x1].astype(np.float32)
        offset = np.array([[1.0, 0.0, -x0], [0.0, 1.0, -y0], [0.0, 0.0, 1.0]])
        # First the whole texture (its edges and dark frame constrain the alignment best); if that
        # correlates poorly (something hides part of it), disks around the inlier features, within their
        # convex hull (an occluder has no features).
        pts = np.round(inliers_uv - [x0, y0]).astype(np.int32)
        hull = cv2.convexHull(pts)
        hull_mask = self._hull_mask(crop.shape, hull)
        H0 = offset @ H_img_m @ A
        H0 = (H0 / H0[2, 2]).astype(np.float32)
        refined = self._ecc_pose(template, crop, H0, None, c.ecc_whole_min_correlation, hull, offset, A,
                                 H_img_m)
        if refined is None:
            radius = int(np.clip(c.ecc_mask_radius_fraction * math.sqrt(max(cv2.contourArea(hull), 1.0)),
                                 6, 40))
            disks = np.zeros(crop.shape, np.uint8)
            for u, v in pts:
                cv2.circle(disks, (int(u), int(v)), radius, 255, -1)
            refined = self._ecc_pose(template, crop, H0, disks & hull_mask, c.ecc_min_correlation, hull,
                                     offset, A, H_img_m)
        return refined

    def _ecc_pose(self, template: np.ndarray, crop: np.ndarray, H0: np.ndarray, mask: np.ndarray | None,
                  min_correlation: float, hull: np.ndarray, offset: Array, A: Array,
                  H_img_m: Array) -> tuple[Array, Array, float] | None:
        """One ECC alignment over ``mask`` (crop pixels; None: the whole texture) and the pose from it."""
        c = self.config
        criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, c.ecc_iterations, 1e-3)
        try:
            correlation, H1 = cv2.findTransformECC(template, crop, H0.copy(), cv2.MOTION_HOMOGRAPHY, criteria,
                                                   mask, c.ecc_gauss_filter_px)
        except cv2.error:
            return None
        if not np.isfinite(correlation) or correlation < min_correlation:
            return None
        H1m = np.linalg.inv(offset) @ H1.astype(float) @ np.linalg.inv(A)   # refined (y, z) -> pixels
        # How far the refinement moves the matched region (the hull's corners), in pixels.
        x0, y0 = -offset[0, 2], -offset[1, 2]
        hull_px = np.column_stack([hull.reshape(-1, 2) + [x0, y0], np.ones(len(hull))]).astype(float)
        moved = hull_px @ (H1m @ np.linalg.inv(H_img_m)).T
        if np.any(moved[:, 2] <= 0):
            return None
        if np.abs(moved[:, :2] / moved[:, 2:3] - hull_px[:, :2]).max() > c.ecc_max_corner_shift_px:
            return None
        grid = np.column_stack([self._ecc_grid_m, np.ones(len(self._ecc_grid_m))]) @ H1m.T
        uv = grid[:, :2] / grid[:, 2:3]
        iu, iv = np.round(uv[:, 0] - x0).astype(int), np.round(uv[:, 1] - y0).astype(int)
        inside = (iu >= 0) & (iu < crop.shape[1]) & (iv >= 0) & (iv < crop.shape[0])
        if mask is not None:
            inside[inside] = mask[iv[inside], iu[inside]] > 0
        if inside.sum() < c.ecc_min_grid_points:
            return None
        obj = np.column_stack([np.zeros(int(inside.sum())), self._ecc_grid_m[inside]])
        ok, rvec, tvec = cv2.solvePnP(obj, uv[inside], self.intrinsics.K, self.intrinsics.dist,
                                      flags=cv2.SOLVEPNP_IPPE)
        if not ok:
            return None
        R1, _ = cv2.Rodrigues(rvec)
        return R1, tvec.ravel(), float(correlation)

    def _outline_in_image(self, R: Array, t: Array) -> bool:
        """Whether the whole texture outline, seen from the pose (R, t), lies inside the image."""
        corners = np.column_stack([np.zeros(4), self._outline_m]) @ R.T + t
        if np.any(corners[:, 2] <= 0):
            return False
        q = corners @ self.intrinsics.K.T
        uv = q[:, :2] / q[:, 2:3]
        return bool(np.all(uv >= -0.5) and np.all(uv[:, 0] <= self.intrinsics.width - 0.5)
                    and np.all(uv[:, 1] <= self.intrinsics.height - 0.5))

    def _covariance(self, obj: Array, R: Array, t: Array, res: Array) -> Array | None:
        """sigma^2 (J^T J)^-1 on [x, y, z, rx, ry, rz], J by central differences."""
        c = self.config
        K = self.intrinsics.K
        n = len(obj)
        dof = max(1, 2 * n - 6)
        sigma2 = max(float(res @ res) / dof, c.pixel_noise_floor_px ** 2)

        def proj(Rm: Array, tv: Array) -> Array:
            p = obj @ Rm.T + tv
            q = p @ K.T
            return (q[:, :2] / q[:, 2:3]).ravel()

        J = np.empty((2 * n, 6))
        for k in range(6):
            step = 1e-4 if k < 3 else 1e-5
            d = np.zeros(6)
            d[k] = step
            plus = proj(_rodrigues_left(R, d[3:]), t + d[:3])
            minus = proj(_rodrigues_left(R, -d[3:]), t - d[:3])
            J[:, k] = (plus - minus) / (2 * step)
        try:
            cov = sigma2 * np.linalg.inv(J.T @ J)
        except np.linalg.LinAlgError:
            return None
        cov = 0.5 * (cov + cov.T) * c.covariance_inflation
        return cov if np.all(np.isfinite(cov)) else None
