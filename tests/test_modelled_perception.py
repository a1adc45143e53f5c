"""The modelled perception mode: visibility, range and dropout rules, noise statistics, conventions shared
with the image detectors."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from iauv.geometry import inv_T, make_T, pose_to_T, rot_x, transform_points
from iauv.perception.markers import T_panel_marker
from iauv.perception.modelled import ModelledPerception
from iauv.perception.modelled_kernels import perturbed_pose, relative_pose
from iauv.perception.panel import PanelDetector
from iauv.perception.valve import T_panel_valve, valve_mark_points
from iauv.vehicles.cameras import load_camera_config
from iauv.vehicles.hal import DetectionKind
from iauv.vehicles.layout import T_body_stereo, T_world_panel, docking_pose_in_panel, load_layout, load_panel
from iauv.vehicles.stub.front_camera import FrontCamera

CFG = load_camera_config().without_calibration_error()   # an exactly calibrated unit
PANEL = load_panel()
LAYOUT = load_layout()
T_WP = T_world_panel(PANEL)


def no_dropout(cfg=CFG.modelled):
    """The modelled configuration with every dropout probability set to zero."""
    return cfg.model_copy(update={k: getattr(cfg, k).model_copy(update={"dropout_probability": 0.0})
                                  for k in ("panel", "valve", "connector", "jaw_marker")})


@pytest.fixture(scope="module")
def perception() -> ModelledPerception:
    return ModelledPerception(CFG, PANEL, LAYOUT, no_dropout())


def vehicle(x_m: float, y_m: float = 0.0, yaw_rad: float = 0.0) -> np.ndarray:
    """Vehicle at body x, y in P, at the depth that puts the front camera level with the panel's centre."""
    return T_WP @ pose_to_T([x_m, y_m, -LAYOUT.front_camera.position_m[2]], [0.0, 0.0, yaw_rad])


def camera_distance(distance_m: float) -> float:
    """Body x in P for a front camera that far from the panel's face."""
    return -distance_m - LAYOUT.front_camera.position_m[0]


# -- panel: field of view and range ------------------------------------------------------------------------

def test_panel_is_seen_when_facing_it_in_range(perception):
    rng = np.random.default_rng(0)
    det = perception.panel(vehicle(camera_distance(2.0)), T_WP, 3.0, rng)
    assert det is not None
    assert det.kind is DetectionKind.PANEL and det.camera == "front" and det.t_s == 3.0
    assert det.extras["visible_fraction"] == 1.0 and det.extras["inliers"] > 100
    truth = FrontCamera(CFG, PANEL, LAYOUT).T_camera_panel(vehicle(camera_distance(2.0)), T_WP)
    assert np.linalg.norm(det.T_camera_object[:3, 3] - truth[:3, 3]) < 0.02


def test_panel_outside_the_field_of_view_is_not_seen(perception):
    rng = np.random.default_rng(1)
    for yaw in (0.9, -0.9, math.pi):
        assert perception.panel(vehicle(-2.0, yaw_rad=yaw), T_WP, 0.0, rng) is None


def test_panel_mostly_out_of_the_image_is_not_seen_but_half_of_it_is(perception):
    rng = np.random.default_rng(2)
    # 1.5 m from the face the half-width of the view is ~0.78 m; the texture's half-width is 0.4 m.
    x = camera_distance(1.5)
    assert perception.panel(vehicle(x, y_m=0.78), T_WP, 0.0, rng) is not None     # about half in view
    assert perception.panel(vehicle(x, y_m=1.05), T_WP, 0.0, rng) is None         # a sliver in view


@pytest.mark.parametrize("distance_m, seen", [(0.2, False), (0.5, True), (4.0, True), (6.0, True),
                                              (7.0, False)])
def test_panel_range_limits(perception, distance_m, seen):
    det = perception.panel(vehicle(camera_distance(distance_m)), T_WP, 0.0, np.random.default_rng(3))
    assert (det is not None) is seen


def test_panel_seen_edge_on_is_not_detected(perception):
    # Beside the panel, looking at it along its face: the incidence rule rejects it.
    T_world_body = T_WP @ pose_to_T([-0.3, -2.5, 0.0], [0.0, 0.0, math.radians(83)])
    assert perception.panel(T_world_body, T_WP, 0.0, np.random.default_rng(4)) is None


def test_modelled_and_image_modes_agree_on_clear_cases(perception):
    camera = FrontCamera(CFG, PANEL, LAYOUT)
    detector = PanelDetector.from_config()
    rng = np.random.default_rng(5)
    cases = [vehicle(-2.0), vehicle(-3.0, y_m=0.4, yaw_rad=-0.1), vehicle(-1.2, y_m=-0.2),
             vehicle(-2.0, yaw_rad=1.0), vehicle(-2.0, yaw_rad=math.pi), vehicle(-9.0)]
    for T_world_body in cases:
        image_mode = detector.detect(camera.render(T_world_body, T_WP, rng), 0.0)
        modelled = perception.panel(T_world_body, T_WP, 0.0, rng)
        assert (image_mode is None) == (modelled is None)


# -- noise and dropout -------------------------------------------------------------------------------------

def test_panel_noise_matches_the_configured_std_at_the_reference_distance(perception):
    p = CFG.modelled.panel
    T_world_body = vehicle(camera_distance(p.reference_distance_m))
    truth = FrontCamera(CFG, PANEL, LAYOUT).T_camera_panel(T_world_body, T_WP)
    d = np.linalg.norm(truth[:3, 3])
    ratio = d / p.reference_distance_m
    expected = np.asarray(p.position_std_m) * ratio ** np.asarray(p.distance_exponents[:3])
    bias = np.array([0.0, 0.0, p.depth_bias_m * ratio ** p.depth_bias_exponent])
    rng = np.random.default_rng(6)
    errors = np.array([perception.panel(T_world_body, T_WP, 0.0, rng).T_camera_object[:3, 3] - truth[:3, 3]
                       for _ in range(2000)])
    assert errors.std(axis=0) == pytest.approx(expected, rel=0.08)
    assert np.all(np.abs(errors.mean(axis=0) - bias) < 0.15 * expected)
    det = perception.panel(T_world_body, T_WP, 0.0, rng)
    reported = np.asarray(p.reported_position_std_m) * ratio ** p.reported_distance_exponent
    # The reported law is evaluated at the detection's own distance (mm from the true one at 2 m).
    assert np.sqrt(np.diag(det.covariance)[:3]) == pytest.approx(reported, rel=0.01)
    assert np.sqrt(np.diag(det.covariance)[:3]) != pytest.approx(reported, rel=1e-9)


def test_noise_grows_with_distance(perception):
    rng = np.random.default_rng(7)
    near = perception.panel(vehicle(camera_distance(1.0)), T_WP, 0.0, rng).covariance
    far = perception.panel(vehicle(camera_distance(4.0)), T_WP, 0.0, rng).covariance
    assert np.all(np.diag(far) > 10 * np.diag(near))


def test_dropout_rate_matches_the_configured_probability():
    cfg = CFG.modelled.model_copy(update={"panel": CFG.modelled.panel.model_copy(
        update={"dropout_probability": 0.25})})
    perception = ModelledPerception(CFG, PANEL, LAYOUT, cfg)
    rng = np.random.default_rng(8)
    n = 2000
    missed = sum(perception.panel(vehicle(-2.0), T_WP, 0.0, rng) is None for _ in range(n))
    assert abs(missed / n - 0.25) < 4 * math.sqrt(0.25 * 0.75 / n)


def test_same_seed_gives_the_same_detections():
    perception = ModelledPerception(CFG, PANEL, LAYOUT)
    runs = []
    for _ in range(2):
        rng = np.random.default_rng(9)
        runs.append([perception.panel(vehicle(-2.5, y_m=0.1 * k), T_WP, 0.0, rng) for k in range(20)])
    for a, b in zip(*runs, strict=True):
        assert (a is None) == (b is None)
        if a is not None:
            assert np.array_equal(a.T_camera_object, b.T_camera_object)


# -- valve, connector, jaw marker --------------------------------------------------------------------------

def docked_left_camera(dx_m: float = 0.0, dy_m: float = 0.0) -> np.ndarray:
    T_world_body = T_WP @ docking_pose_in_panel(LAYOUT.docked_x_m) @ make_T(np.eye(3), [dx_m, dy_m, 0.0])
    return T_world_body @ T_body_stereo(LAYOUT, "left")


@pytest.mark.parametrize("angle_rad", [0.0, math.pi / 2])
def test_docked_stereo_camera_sees_the_valve_and_reports_its_quarter_turn(perception, angle_rad):
    T_left = docked_left_camera()
    det = perception.valve(T_left, T_WP, angle_rad, 1.0, np.random.default_rng(10))
    assert det is not None and det.kind is DetectionKind.VALVE and det.camera == "stereo_left"
    assert det.extras["valve_angle_rad"] == pytest.approx(angle_rad)
    truth = inv_T(T_left) @ T_WP @ T_panel_valve(PANEL, angle_rad)
    assert np.linalg.norm(det.T_camera_object[:3, 3] - truth[:3, 3]) < 0.005


def test_valve_must_be_seen_by_both_stereo_cameras(perception):
    # Slide the vehicle sideways (to starboard: the scene moves left in the images) until the marks leave
    # the right camera's image first: from then on, while the left camera still sees them, no detection.
    rng = np.random.default_rng(11)
    handle = T_WP @ T_panel_valve(PANEL, 0.0)
    points = transform_points(handle, valve_mark_points(PANEL.valve))
    found_case = False
    for dy in np.linspace(0.0, 0.6, 61):
        T_left = docked_left_camera(dy_m=dy)
        T_right = T_left @ perception.T_left_right
        margin = CFG.modelled.valve.edge_margin_px
        left = perception.visible_fraction(perception.stereo, T_left, points, margin)
        right = perception.visible_fraction(perception.stereo, T_right, points, margin)
        det = perception.valve(T_left, T_WP, 0.0, 0.0, rng)
        if left == 1.0 and right < 1.0:
            found_case = True
            assert det is None
        if left == 1.0 and right == 1.0:
            assert det is not None
    assert found_case


def test_connector_detection_is_the_panel_marker_pose(perception):
    T_left = docked_left_camera()
    det = perception.connector(T_left, T_WP, 0.0, np.random.default_rng(12))
    assert det is not None and det.kind is DetectionKind.CONNECTOR and det.camera == "stereo_left"
    assert det.extras["marker_id"] == PANEL.marker.id
    truth = inv_T(T_left) @ T_WP @ T_panel_marker(PANEL)
    assert np.linalg.norm(det.T_camera_object[:3, 3] - truth[:3, 3]) < 0.005
    R_err = det.T_camera_object[:3, :3] @ truth[:3, :3].T
    assert math.degrees(math.acos(np.clip((np.trace(R_err) - 1) / 2, -1, 1))) < 3.0


def test_jaw_marker_facing_the_camera_is_seen_and_facing_away_is_not(perception):
    T_left = docked_left_camera()
    # A marker 0.45 m in front of the left camera, its printed face (z) towards the camera.
    T_left_marker = make_T(rot_x(math.pi), [0.02, 0.05, 0.45])
    rng = np.random.default_rng(13)
    det = perception.jaw_marker(T_left, T_left @ T_left_marker, 0.0, rng)
    assert det is not None and det.kind is DetectionKind.JAW_MARKER
    assert np.linalg.norm(det.T_camera_object[:3, 3] - T_left_marker[:3, 3]) < 0.005
    backwards = make_T(np.eye(3), [0.02, 0.05, 0.45])        # printed face away from the camera
    assert perception.jaw_marker(T_left, T_left @ backwards, 0.0, rng) is None
    outside = make_T(rot_x(math.pi), [0.6, 0.0, 0.45])        # off the side of the image
    assert perception.jaw_marker(T_left, T_left @ outside, 0.0, rng) is None


# ---------------------------------------------------------------------------------------------------------
# The compiled kernels against the plain numpy and OpenCV expressions they replace


def _random_T(rng: np.random.Generator) -> np.ndarray:
    R, _ = cv2.Rodrigues(rng.normal(0.0, 1.0, 3))
    return make_T(R, rng.normal(0.0, 2.0, 3))


def test_relative_pose_kernel_is_the_inverse_product():
    rng = np.random.default_rng(11)
    for _ in range(20):
        T_wa, T_ab, T_wc = (_random_T(rng) for _ in range(3))
        np.testing.assert_allclose(relative_pose(T_wa, T_ab, T_wc), inv_T(T_wa @ T_ab) @ T_wc, atol=1e-12)


def test_perturbed_pose_kernel_turns_by_the_rodrigues_rotation_about_the_camera_axes():
    rng = np.random.default_rng(12)
    for scale in (0.0, 1e-9, 0.01, 1.0):
        T = _random_T(rng)
        noise = np.concatenate([rng.normal(0.0, 0.01, 3), rng.normal(0.0, scale, 3)])
        dR, _ = cv2.Rodrigues(noise[3:])
        out = perturbed_pose(T, noise)
        np.testing.assert_allclose(out[:3, :3], dR @ T[:3, :3], atol=1e-12)
        np.testing.assert_allclose(out[:3, 3], T[:3, 3] + noise[:3], atol=1e-15)
        np.testing.assert_array_equal(out[3], [0.0, 0.0, 0.0, 1.0])


def test_visible_fraction_counts_the_points_that_project_inside_the_image(perception):
    rng = np.random.default_rng(13)
    K, width, height = perception.front.K, perception.front.width, perception.front.height
    points = rng.uniform(-1.0, 1.0, (200, 3)) + [0.0, 0.0, 2.0]
    fractions = []
    for margin in (0.0, 15.0):
        for _ in range(10):
            T_cam_frame = make_T(rot_x(rng.normal(0.0, 0.3)), rng.normal(0.0, 0.5, 3))
            q = (points @ T_cam_frame[:3, :3].T + T_cam_frame[:3, 3]) @ K.T
            with np.errstate(divide="ignore", invalid="ignore"):
                u, v = q[:, 0] / q[:, 2], q[:, 1] / q[:, 2]
            inside = (q[:, 2] > 1e-3) & (u >= -0.5 + margin) & (u <= width - 0.5 - margin) \
                & (v >= -0.5 + margin) & (v <= height - 0.5 - margin)
            got = perception.visible_fraction(perception.front, inv_T(T_cam_frame), points, margin)
            assert got == pytest.approx(inside.mean(), abs=1e-12)
            fractions.append(got)
    assert len(set(fractions)) > 10      # the poses cover many different partial views
