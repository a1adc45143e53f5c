"""ORB panel detection on rendered front-camera images: accuracy in the working envelope, no false
positives, occlusion, the shipped texture."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from iauv.geometry import pose_to_T
from iauv.perception.panel import PanelDetector, panel_roi
from iauv.perception.texture import generate_panel_texture, load_panel_texture
from iauv.vehicles.cameras import load_camera_config
from iauv.vehicles.hal import DetectionKind
from iauv.vehicles.layout import T_world_panel, load_layout, load_panel
from iauv.vehicles.stub.front_camera import FrontCamera
from iauv.vehicles.stub.render import draw_polygon, underwater

CFG = load_camera_config().without_calibration_error()   # an exactly calibrated unit
PANEL = load_panel()
T_WP = T_world_panel(PANEL)


@pytest.fixture(scope="module")
def camera() -> FrontCamera:
    return FrontCamera(CFG, PANEL, load_layout())


@pytest.fixture(scope="module")
def detector() -> PanelDetector:
    return PanelDetector.from_config()


def pose_errors(detection, T_camera_panel) -> tuple[float, float]:
    """(position error in m, rotation error in deg)."""
    e = float(np.linalg.norm(detection.T_camera_object[:3, 3] - T_camera_panel[:3, 3]))
    dR = detection.T_camera_object[:3, :3] @ T_camera_panel[:3, :3].T
    angle = math.degrees(math.acos(float(np.clip((np.trace(dR) - 1) / 2, -1, 1))))
    return e, angle


def envelope_pose(rng: np.random.Generator, camera: FrontCamera) -> tuple[np.ndarray, float]:
    """A vehicle pose facing the panel with the camera 1-4 m from it, laterally and vertically offset,
    yawed so that the panel's centre stays within the central part of the field of view."""
    distance = rng.uniform(1.0, 4.0)
    x_cam = camera.T_body_camera[0, 3]
    y = rng.uniform(-0.25, 0.25) * distance
    z = rng.uniform(-0.2, 0.2)
    yaw = math.atan2(-y, distance) + rng.uniform(-0.12, 0.12)
    return T_WP @ pose_to_T([-distance - x_cam, y, z], [0.0, 0.0, yaw]), distance


@pytest.fixture(scope="module")
def frames(camera, detector):
    """24 renders at seeded random poses of the envelope: (distance, truth, image, ROI hint)."""
    rng = np.random.default_rng(20140914)
    out = []
    for _ in range(24):
        T_world_body, distance = envelope_pose(rng, camera)
        image = camera.render(T_world_body, T_WP, rng)
        truth = camera.T_camera_panel(T_world_body, T_WP)
        out.append((distance, truth, image, panel_roi(detector.intrinsics, truth, detector.texture_size_m)))
    return out


@pytest.fixture(scope="module")
def envelope(frames, detector):
    """(distance, truth, detection without hint, detection with the ROI hint) per frame."""
    return [(d, truth, detector.detect(image, 1.0), detector.detect(image, 1.0, roi))
            for d, truth, image, roi in frames]


def accuracy(results) -> dict:
    """Percentiles of the pose errors of (distance, truth, detection) triples; misses must be far."""
    near_pos, near_rot, all_pos, all_rot, misses = [], [], [], [], 0
    for distance, truth, det in results:
        if det is None:
            misses += 1
            assert distance > 3.0, f"missed the panel at {distance:.2f} m"
            continue
        e, a = pose_errors(det, truth)
        all_pos.append(e)
        all_rot.append(a)
        if distance < 2.5:
            near_pos.append(e)
            near_rot.append(a)
    assert len(near_pos) >= 6
    out = {"misses": misses, "near_pos_p95": np.percentile(near_pos, 95),
           "near_rot_p95": np.percentile(near_rot, 95), "pos_p50": np.percentile(all_pos, 50),
           "pos_p95": np.percentile(all_pos, 95),
           "rot_p95": np.percentile(all_rot, 95)}
    print("\npanel pose error 1-4 m: " + ", ".join(
        f"{k} {v * 1e3:.1f} mm" if "pos" in k else f"{k} {v:.2f}" for k, v in out.items()))
    return out


# -- accuracy ----------------------------------------------------------------------------------------------

@pytest.mark.parametrize("use_hint", [False, True], ids=["full_image", "roi_hint"])
def test_panel_pose_accuracy_in_the_working_envelope(envelope, use_hint):
    """Bounds (the detector as the vehicle uses it, with the ECC refinement): within 2.5 m, position error
    95th percentile < 5 mm and rotation < 1 deg; over 1-4 m, median position error < 5 mm, 95th percentile
    < 15 mm, rotation 95th percentile < 2 deg; at most one miss in 24, beyond 3 m."""
    acc = accuracy([(d, truth, dets[1] if use_hint else dets[0]) for d, truth, *dets in envelope])
    assert acc["misses"] <= 1
    assert acc["near_pos_p95"] < 0.005 and acc["near_rot_p95"] < 1.0
    assert acc["pos_p50"] < 0.005 and acc["pos_p95"] < 0.015
    assert acc["rot_p95"] < 2.0


def test_dense_refinement_is_used_and_without_it_the_feature_pose_is_coarser_but_bounded(frames, envelope):
    """The ECC step refines most frames; the feature-only pose (its fallback) keeps about a centimetre at
    2 m: within 2.5 m, 95th percentile < 1 cm and < 3 deg; over 1-4 m, 95th percentile < 3 cm, < 6 deg."""
    assert sum("ecc_correlation" in det.extras for _, _, det, _ in envelope if det is not None) >= 20
    features_only = PanelDetector.from_config()
    features_only.config = CFG.panel_detector.model_copy(update={"ecc_refinement": False})
    acc = accuracy([(d, truth, features_only.detect(image, 1.0, roi)) for d, truth, image, roi in frames])
    assert acc["misses"] <= 1
    assert acc["near_pos_p95"] < 0.010 and acc["near_rot_p95"] < 3.0
    assert acc["pos_p95"] < 0.030 and acc["rot_p95"] < 6.0


def test_detection_carries_kind_camera_inliers_and_a_covariance_that_covers_the_error(envelope):
    within, total = 0, 0
    for _, truth, det, _ in envelope:
        if det is None:
            continue
        assert det.kind is DetectionKind.PANEL and det.camera == "front" and det.t_s == 1.0
        assert det.extras["inliers"] >= CFG.panel_detector.min_inliers
        assert 0.0 < det.quality <= 1.0
        cov = det.covariance
        assert cov.shape == (6, 6) and np.allclose(cov, cov.T) and np.all(np.linalg.eigvalsh(cov) > 0)
        std = np.sqrt(np.diag(cov)[:3])
        err = np.abs(det.T_camera_object[:3, 3] - truth[:3, 3])
        within += int(np.all(err < 3 * std))
        total += 1
    assert within >= 0.8 * total      # a 3-sigma box holds most errors: the covariance is not overconfident


def test_detection_depends_on_the_image_only(frames, detector):
    _, _, image, roi = frames[0]
    first = detector.detect(image, 0.0, roi)
    cv2.randu(np.zeros(100), 0.0, 1.0)             # advance OpenCV's global generator (RANSAC uses it)
    second = detector.detect(image, 0.0, roi)
    assert np.array_equal(first.T_camera_object, second.T_camera_object)


def test_depth_is_the_least_certain_axis(envelope):
    for _, _, det, _ in envelope:
        if det is not None:
            std = np.sqrt(np.diag(det.covariance)[:3])
            assert std[2] > std[0] and std[2] > std[1]


# -- no false positives ------------------------------------------------------------------------------------

def test_blank_image_gives_no_detection(detector):
    assert detector.detect(np.full((480, 640, 3), 90, np.uint8), 0.0) is None


def test_noise_only_image_gives_no_detection(detector):
    rng = np.random.default_rng(3)
    noise = rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)
    assert detector.detect(noise, 0.0) is None
    water = underwater(np.zeros((480, 640, 3), np.uint8), np.inf, rng, CFG.underwater)
    assert detector.detect(water, 0.0) is None


def test_structure_without_texture_gives_no_detection(detector):
    plain = np.full((600, 800, 3), 128, np.uint8)
    camera = FrontCamera(CFG, PANEL, load_layout(), texture=plain)
    image = camera.render(T_WP @ pose_to_T([-2.0, 0.0, 0.0], [0, 0, 0]), T_WP, np.random.default_rng(4))
    assert detector.detect(image, 0.0) is None


def test_a_different_texture_gives_no_detection(detector):
    other = generate_panel_texture(seed=12345)
    camera = FrontCamera(CFG, PANEL, load_layout(), texture=other)
    image = camera.render(T_WP @ pose_to_T([-2.0, 0.1, 0.0], [0, 0, 0]), T_WP, np.random.default_rng(5))
    assert detector.detect(image, 0.0) is None


def test_panel_outside_the_field_of_view_gives_no_detection(camera, detector):
    for yaw in (0.9, -1.1, math.pi):
        image = camera.render(T_WP @ pose_to_T([-2.0, 0.0, 0.0], [0, 0, yaw]), T_WP, np.random.default_rng(6))
        assert detector.detect(image, 0.0) is None


def test_a_hint_away_from_the_panel_gives_no_detection(camera, detector):
    T_world_body = T_WP @ pose_to_T([-2.0, 0.5, 0.0], [0, 0, 0.0])      # panel in the left of the image
    image = camera.render(T_world_body, T_WP, np.random.default_rng(7))
    roi = panel_roi(detector.intrinsics, camera.T_camera_panel(T_world_body, T_WP), detector.texture_size_m)
    assert roi is not None and roi[2] < 400
    assert detector.detect(image, 0.0, roi_hint=(480, 100, 640, 380)) is None
    assert detector.detect(image, 0.0, roi_hint=roi) is not None


# -- occlusion ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("half", ["left", "top", "diagonal"])
def test_half_occluded_panel_gives_a_correct_pose_or_none(camera, detector, half):
    T_world_body = T_WP @ pose_to_T([-2.2, 0.05, 0.0], [0, 0, 0.0])
    truth = camera.T_camera_panel(T_world_body, T_WP)
    clean, distance = camera.render_clean(truth)
    roi = panel_roi(detector.intrinsics, truth, detector.texture_size_m)
    x0, y0, x1, y1 = roi
    xm, ym = (x0 + x1) / 2, (y0 + y1) / 2
    occluder = {"left": [[0, 0], [xm, 0], [xm, 480], [0, 480]],
                "top": [[0, 0], [640, 0], [640, ym], [0, ym]],
                "diagonal": [[x0 - 10, y0 - 10], [x1 + 10, y0 - 10], [x0 - 10, y1 + 10]]}[half]
    draw_polygon(clean, occluder, (30, 35, 35))                 # a dark object in front (the arm, a diver)
    image = underwater(clean, distance, np.random.default_rng(8), CFG.underwater)
    det = detector.detect(image, 0.0)
    if det is not None:
        e, a = pose_errors(det, truth)
        assert e < 0.02 and a < 3.0


def test_half_occluded_panel_is_still_found_from_the_visible_half(camera, detector):
    T_world_body = T_WP @ pose_to_T([-2.2, 0.05, 0.0], [0, 0, 0.0])
    truth = camera.T_camera_panel(T_world_body, T_WP)
    clean, distance = camera.render_clean(truth)
    x0, _, x1, _ = panel_roi(detector.intrinsics, truth, detector.texture_size_m)
    draw_polygon(clean, [[0, 0], [(x0 + x1) / 2, 0], [(x0 + x1) / 2, 480], [0, 480]], (30, 35, 35))
    det = detector.detect(underwater(clean, distance, np.random.default_rng(9), CFG.underwater), 0.0)
    assert det is not None
    e, _ = pose_errors(det, truth)
    assert e < 0.02


def test_random_occluders_never_give_a_wrong_position(camera, detector):
    """Random opaque pentagons over 30-60 % of the panel's width, 12 seeded views in the envelope: each
    detection is within 2 cm and 6 deg of the truth (mostly hidden panels have weakly determined tilts:
    their covariance says so), or there is none."""
    rng = np.random.default_rng(77)
    found = 0
    for _ in range(12):
        T_world_body, _ = envelope_pose(rng, camera)
        truth = camera.T_camera_panel(T_world_body, T_WP)
        clean, distance = camera.render_clean(truth)
        x0, y0, x1, y1 = panel_roi(detector.intrinsics, truth, detector.texture_size_m)
        centre = rng.uniform([x0, y0], [x1, y1])
        radius = rng.uniform(0.3, 0.6) * (x1 - x0)
        angles = np.sort(rng.uniform(0, 2 * np.pi, 5))
        draw_polygon(clean, centre + radius * np.column_stack([np.cos(angles), np.sin(angles)]),
                     tuple(int(v) for v in rng.integers(0, 256, 3)))
        det = detector.detect(underwater(clean, distance, rng, CFG.underwater), 0.0)
        if det is not None:
            found += 1
            e, a = pose_errors(det, truth)
            assert e < 0.02 and a < 6.0
    assert found >= 8


# -- the template ------------------------------------------------------------------------------------------

def test_regenerating_the_texture_reproduces_the_shipped_png():
    shipped = load_panel_texture()
    assert shipped.shape == (600, 800, 3)
    assert np.array_equal(generate_panel_texture(), shipped)


def test_texture_is_feature_rich_at_every_template_scale():
    gray = cv2.cvtColor(load_panel_texture(), cv2.COLOR_BGR2GRAY)
    orb = cv2.ORB_create(nfeatures=2000)
    for width in (800, 400, 200):
        small = cv2.resize(gray, (width, width * 3 // 4), interpolation=cv2.INTER_AREA)
        assert len(orb.detect(small)) > width * 1.5


def test_texture_has_no_saturated_red_that_the_valve_detector_could_take_for_paint():
    hsv = cv2.cvtColor(load_panel_texture(), cv2.COLOR_BGR2HSV)
    red = ((hsv[..., 0] < 15) | (hsv[..., 0] > 165)) & (hsv[..., 1] > 120)
    assert red.mean() < 1e-4


def test_close_up_views_with_the_texture_cut_by_the_border_report_a_tilt_uncertainty_that_covers_the_error():
    """At the docking waypoint the panel overflows the front image; the planar pose's tilt is then
    poorly determined and the covariance must say so, or the filter's map of the panel's yaw degrades."""
    import cv2

    from iauv.geometry import pose_to_T
    from iauv.vehicles.cameras import load_camera_config
    from iauv.vehicles.layout import T_world_panel, load_layout, load_panel
    from iauv.vehicles.stub.front_camera import FrontCamera

    cameras, panel = load_camera_config().without_calibration_error(), load_panel()
    camera = FrontCamera(cameras, panel, load_layout())
    detector = PanelDetector.from_config(panel, cameras.front.intrinsics())
    T_wp = T_world_panel(panel)
    floor_rad = np.radians(cameras.panel_detector.partial_view_rotation_std_floor_deg)
    seen = 0
    for k in range(8):
        rng = np.random.default_rng(100 + k)
        T_wb = T_wp @ pose_to_T([-1.05, rng.uniform(-0.1, 0.1), rng.uniform(-0.05, 0.05)],
                                [0.0, 0.0, rng.uniform(-0.03, 0.03)])
        det = detector.detect(camera.render(T_wb, T_wp, rng), 0.0)
        if det is None:
            continue
        seen += 1
        T_true = camera.T_camera_panel(T_wb, T_wp)
        error = cv2.Rodrigues(det.T_camera_object[:3, :3] @ T_true[:3, :3].T)[0].ravel()
        std = np.sqrt(np.diag(det.covariance)[3:5])
        assert np.all(std >= floor_rad - 1e-12)
        assert np.all(np.abs(error[:2]) < 3.0 * std)
    assert seen >= 6
