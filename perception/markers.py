"""Square fiducial markers: the connector's marker on the panel and the marker on the arm's jaw
(paper secs. V and VI).

The paper uses ARToolkit markers [20]; this project uses ArUco markers (``cv2.aruco``), which play the same
role: one camera, four corners, a metric pose. :class:`MarkerDetector` finds the requested marker id with
``cv2.aruco.ArucoDetector`` (sub-pixel corner refinement), refits the corners from lines fitted to the
marker's four outer edges (:func:`refine_corners_by_edges`, as ARToolkit fits the square's sides) and
solves its pose with ``cv2.solvePnP`` and the IPPE-square solver, which is exact for the four coplanar
corners of a square. The detection's covariance is on ``[x, y, z, rx, ry, rz]`` (position, and a small
rotation vector about the camera axes, as :mod:`perception.panel`).

Marker frame (OpenCV's ArUco convention): origin at the marker's centre, x to the right of the printed
image, y up the image, z out of the printed face towards the viewer. The panel's marker faces the vehicle
(its z is -P x, its x is P y, its y is -P z: :func:`T_panel_marker`).

The paper's fallback (sec. V) lives here too: the valve and the connector are joined by a rigid structure,
so when only one of the two detectors runs, the other object's pose follows from the measured static
transform between them (:func:`valve_from_connector`, :func:`connector_from_valve`), and the connector's
pose follows from its marker's (:func:`connector_from_marker`), the marker being near, not on, the
connector. Here "measured" means taken from ``panel.yaml``.

    detector = MarkerDetector("DICT_4X4_50", intrinsics)
    marker = detector.detect(left_bgr, t_s, marker_id=7, size_m=0.06, kind=DetectionKind.CONNECTOR)
    if marker is not None:
        T_camera_connector = connector_from_marker(marker.T_camera_object, T_marker_connector(panel))
"""

from __future__ import annotations

from typing import Annotated, Any

import cv2
import numpy as np
from numpy.typing import ArrayLike
from pydantic import Field

from iauv.geometry import Array, inv_T, make_T
from iauv.perception.stereo import project
from iauv.perception.valve import T_panel_valve
from iauv.vehicles.hal import Detection, DetectionKind
from iauv.vehicles.layout import PanelConfig, Positive, Strict

# Rotation of the panel marker's frame in P: x = P y, y = -P z, z = -P x (facing the vehicle).
R_PANEL_MARKER: Array = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


class MarkerDetectorParams(Strict):
    """Detector tuning; the defaults are this project's choices (OpenCV's own defaults except where said)."""

    corner_refinement_win_px: Annotated[int, Field(ge=1, le=15)] = 5   # sub-pixel window half-size
    corner_refinement_max_iterations: Annotated[int, Field(ge=1)] = 50
    corner_refinement_min_accuracy_px: Positive = 0.01
    max_reprojection_error_px: Positive = 2.0     # reject a pose whose corners reproject worse than this
    edge_refinement: bool = True                  # refit the corners from the border's four edges
    edge_profile_half_px: Annotated[int, Field(ge=2, le=10)] = 4
    edge_samples_per_side: Annotated[int, Field(ge=4, le=100)] = 24
    corner_noise_px: Positive = 0.15   # std of a refined corner, for the covariance: chosen so that the
                                       # normalised pose errors on the stub's renders average just below
                                       # their expected value (tests/test_marker_detector.py)


def aruco_dictionary(name_or_dictionary: str | Any) -> Any:
    """A ``cv2.aruco.Dictionary`` from its name (``"DICT_4X4_50"``) or the dictionary itself."""
    if isinstance(name_or_dictionary, str):
        if not name_or_dictionary.startswith("DICT_") or not hasattr(cv2.aruco, name_or_dictionary):
            raise ValueError(f"unknown ArUco dictionary {name_or_dictionary!r}")
        return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name_or_dictionary))
    return name_or_dictionary


def marker_corners_m(size_m: float) -> Array:
    """The four corners (4 x 3) in the marker frame, in ArUco's order (top-left, top-right, bottom-right,
    bottom-left of the printed image), as ``SOLVEPNP_IPPE_SQUARE`` requires."""
    h = 0.5 * float(size_m)
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def refine_corners_by_edges(gray: np.ndarray, corners_px: ArrayLike, *, profile_half_px: int = 4,
                            samples_per_side: int = 24, min_valid_fraction: float = 0.6) -> Array | None:
    """Corners re-estimated as the intersections of lines fitted to the marker's four outer edges.

    Like ARToolkit, which fits lines to the square's sides: along each side (its middle 70 %), the image is
    sampled across the edge, the edge point is where the profile crosses the level halfway between the
    black border and the white quiet zone, and a line is fitted to these points by total least squares
    (refitted once without the points more than half a pixel off). This is free of the inward bias that a
    corner-point refinement (``cornerSubPix``) shows at the blurred, L-shaped outer corners of a marker.

    A sample counts only if its profile crosses the level once and its outer end is brighter than its
    inner end by at least 60 % of the marker's median contrast: where something dark (the arm) hides the
    quiet zone there is no edge to find. Returns None if a side keeps fewer than ``min_valid_fraction``
    of its samples (the corners would be guesses) or the lines do not make a plausible square.
    """
    C = np.asarray(corners_px, dtype=float).reshape(4, 2)
    img = gray.astype(np.float32)
    offsets = np.arange(-profile_half_px, profile_half_px + 0.25, 0.5)     # negative: outside the marker
    sides = []
    for i in range(4):
        a, b = C[i], C[(i + 1) % 4]
        d = b - a
        length = float(np.linalg.norm(d))
        if length < 4.0:
            return None
        d /= length
        n = np.array([-d[1], d[0]])       # into the marker: ArUco's corners run clockwise in the image
        s = np.linspace(0.15, 0.85, samples_per_side)
        base = a + s[:, None] * (b - a)                                      # (S, 2)
        pts = base[:, None, :] + offsets[None, :, None] * n                 # (S, P, 2)
        prof = cv2.remap(img, pts[..., 0].astype(np.float32), pts[..., 1].astype(np.float32),
                         cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)  # (S, P)
        sides.append((base, n, prof))
    contrast = [prof[:, :2].mean(axis=1) - prof[:, -2:].mean(axis=1) for _, _, prof in sides]
    reference = float(np.median(np.concatenate(contrast)))
    if reference <= 10.0:
        return None
    lines = []
    for (base, n, prof), c in zip(sides, contrast, strict=True):
        # The edge is where the profile crosses the level halfway between its two ends, linearly
        # interpolated: unbiased for a symmetric blur.
        level = 0.5 * (prof[:, :2].mean(axis=1) + prof[:, -2:].mean(axis=1))
        above = prof > level[:, None]
        crossings = above[:, 1:] != above[:, :-1]
        ok = (crossings.sum(axis=1) == 1) & (c > 0.6 * reference)
        if ok.sum() < max(3, min_valid_fraction * len(ok)):
            return None
        rows = np.flatnonzero(ok)
        k = np.argmax(crossings[rows], axis=1)
        p0, p1 = prof[rows, k], prof[rows, k + 1]
        t = offsets[k] + (level[rows] - p0) / (p1 - p0) * (offsets[1] - offsets[0])
        edge = base[rows] + t[:, None] * n
        for _ in range(2):
            centre = edge.mean(axis=0)
            _, _, Vt = np.linalg.svd(edge - centre)
            residual = np.abs((edge - centre) @ np.array([-Vt[0, 1], Vt[0, 0]]))
            keep = residual <= 0.5
            if keep.all():
                break
            if keep.sum() < max(3, min_valid_fraction * len(ok)):
                return None
            edge = edge[keep]
        lines.append((centre, Vt[0]))
    out = np.zeros((4, 2))
    for i in range(4):                  # corner i is where side i-1 (into it) meets side i (out of it)
        (p0, d0), (p1, d1) = lines[i - 1], lines[i]
        A = np.column_stack([d0, -d1])
        if abs(np.linalg.det(A)) < 1e-6:
            return None
        u = np.linalg.solve(A, p1 - p0)
        out[i] = p0 + u[0] * d0
    if np.abs(out - C).max() > profile_half_px:
        return None
    return out


def _intrinsics_K(intrinsics: Any) -> Array:
    K = getattr(intrinsics, "K", intrinsics)
    K = K() if callable(K) else K
    return np.asarray(K, dtype=float).reshape(3, 3)


class MarkerDetector:
    """ArUco detection and single-marker pose (no lens distortion: the simulated cameras have none)."""

    def __init__(self, dictionary: str | Any, intrinsics: Any, *,
                 params: MarkerDetectorParams | None = None, camera: str = "stereo_left") -> None:
        self.dictionary = aruco_dictionary(dictionary)
        self.K = _intrinsics_K(intrinsics)
        self.params = params or MarkerDetectorParams()
        self.camera = camera
        p = self.params
        detector_params = cv2.aruco.DetectorParameters()
        detector_params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        detector_params.cornerRefinementWinSize = p.corner_refinement_win_px
        detector_params.cornerRefinementMaxIterations = p.corner_refinement_max_iterations
        detector_params.cornerRefinementMinAccuracy = p.corner_refinement_min_accuracy_px
        self._detector = cv2.aruco.ArucoDetector(self.dictionary, detector_params)
        self._dist = np.zeros(5)

    def find(self, image: np.ndarray) -> dict[int, Array]:
        """Every decoded marker in the image: id -> corners (4 x 2, sub-pixel, ArUco order). An id seen
        more than once is left out."""
        gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        corners, ids, _ = self._detector.detectMarkers(gray)
        if ids is None:
            return {}
        found: dict[int, Array] = {}
        repeated: set[int] = set()
        for i, c in zip(ids.ravel(), corners, strict=True):
            if int(i) in found:
                repeated.add(int(i))
            found[int(i)] = np.asarray(c, dtype=float).reshape(4, 2)
        for i in repeated:              # the same id twice: which one is ours is unknown
            del found[i]
        return found

    def pose(self, corners_px: ArrayLike, size_m: float) -> tuple[Array, float] | None:
        """``T_camera_marker`` and the RMS corner reprojection error (px) from four image corners."""
        obj = marker_corners_m(size_m)
        img = np.asarray(corners_px, dtype=float).reshape(4, 2)
        ok, rvec, tvec = cv2.solvePnP(obj, img, self.K, self._dist, flags=cv2.SOLVEPNP_IPPE_SQUARE)
        if not ok:
            return None
        R, _ = cv2.Rodrigues(rvec)
        T = make_T(R, tvec.ravel())
        if T[2, 3] <= 0.0:
            return None
        reprojected = project(self.K, obj @ R.T + tvec.ravel())
        rms = float(np.sqrt(np.mean(np.sum((reprojected - img) ** 2, axis=1))))
        return T, rms

    def covariance(self, T_camera_marker: Array, size_m: float) -> Array | None:
        """Covariance (6 x 6) on ``[x, y, z, rx, ry, rz]`` (position in the camera frame and a small
        rotation vector about the camera axes, ``R = exp([r]x) R_hat``, as :mod:`perception.panel`):
        ``sigma^2 (J^T J)^-1``, J the Jacobian of the four corners' projections with respect to the pose
        (central differences), sigma = ``corner_noise_px``. Four corners leave two degrees of freedom for
        a residual-based sigma, too few to trust, so sigma is the configured one."""
        obj = marker_corners_m(size_m)
        R0, t0 = T_camera_marker[:3, :3], T_camera_marker[:3, 3]
        J = np.empty((8, 6))
        for k in range(6):
            step = 1e-5
            cols = []
            for sign in (1.0, -1.0):
                d = np.zeros(6)
                d[k] = sign * step
                dR, _ = cv2.Rodrigues(d[3:].reshape(3, 1))
                cols.append(project(self.K, obj @ (dR @ R0).T + t0 + d[:3]).ravel())
            J[:, k] = (cols[0] - cols[1]) / (2.0 * step)
        try:
            cov = self.params.corner_noise_px ** 2 * np.linalg.inv(J.T @ J)
        except np.linalg.LinAlgError:
            return None
        cov = 0.5 * (cov + cov.T)
        return cov if np.all(np.isfinite(cov)) else None

    def detect(self, image: np.ndarray, t_s: float, marker_id: int, size_m: float,
               kind: DetectionKind) -> Detection | None:
        """The pose of marker ``marker_id`` (``T_camera_object`` = ``T_camera_marker``), or None.

        ``kind`` labels the detection (``CONNECTOR`` for the panel's marker, ``JAW_MARKER`` for the arm's);
        the pose is the marker's own: use :func:`connector_from_marker` for the connector. ``extras`` holds
        ``reprojection_error_px`` and ``marker_id``.
        """
        gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        found = self.find(gray).get(int(marker_id))
        if found is None:
            return None
        if self.params.edge_refinement:
            found = refine_corners_by_edges(gray, found, profile_half_px=self.params.edge_profile_half_px,
                                            samples_per_side=self.params.edge_samples_per_side)
            if found is None:
                return None
        solved = self.pose(found, size_m)
        if solved is None or solved[1] > self.params.max_reprojection_error_px:
            return None
        T, rms = solved
        return Detection(kind=kind, t_s=float(t_s), camera=self.camera, T_camera_object=T,
                         covariance=self.covariance(T, size_m),
                         quality=float(max(0.0, 1.0 - rms / self.params.max_reprojection_error_px)),
                         extras={"reprojection_error_px": rms, "marker_id": float(marker_id)})


# ---------------------------------------------------------------------------------------------------------
# Static transforms on the panel and the paper's fallback


def T_panel_marker(panel: PanelConfig) -> Array:
    """The panel marker's frame in P (on the lower panel's face, facing the vehicle)."""
    return make_T(R_PANEL_MARKER, panel.marker.position_m)


def T_panel_connector(panel: PanelConfig) -> Array:
    """The connector (in its receptacle) in P: at ``connector.position_m``, axes parallel to P's (x along
    the hot stab's axis, into the panel)."""
    return make_T(np.eye(3), panel.connector.position_m)


def T_marker_connector(panel: PanelConfig) -> Array:
    """The measured static transform from the panel marker to the plugged connector."""
    return inv_T(T_panel_marker(panel)) @ T_panel_connector(panel)


def T_valve_connector(panel: PanelConfig, valve_angle_rad: float = 0.0) -> Array:
    """The static transform from the valve handle's frame (at ``valve_angle_rad``) to the connector."""
    return inv_T(T_panel_valve(panel, valve_angle_rad)) @ T_panel_connector(panel)


def connector_from_marker(T_camera_marker: ArrayLike, T_marker_connector: ArrayLike) -> Array:
    """``T_camera_connector = T_camera_marker @ T_marker_connector`` (the marker is beside the connector)."""
    return np.asarray(T_camera_marker, dtype=float) @ np.asarray(T_marker_connector, dtype=float)


def connector_from_valve(T_camera_valve: ArrayLike, panel: PanelConfig, valve_angle_rad: float) -> Array:
    """The connector's pose from the valve's, when only the valve detector runs (paper sec. V).

    ``T_camera_valve`` is the handle frame the valve detector reports and ``valve_angle_rad`` its snapped
    angle (the handle frame turns with the handle; the structure joining valve and connector does not).
    """
    return np.asarray(T_camera_valve, dtype=float) @ T_valve_connector(panel, valve_angle_rad)


def valve_from_connector(T_camera_connector: ArrayLike, panel: PanelConfig,
                         valve_angle_rad: float = 0.0) -> Array:
    """The valve handle's pose from the connector's, when only the marker detector runs (paper sec. V).

    The marker says nothing about the handle's angle: pass the last known one (by default angle 0).
    """
    return np.asarray(T_camera_connector, dtype=float) @ inv_T(T_valve_connector(panel, valve_angle_rad))
