"""The stereo valve detector on rendered stereo pairs of a docked vehicle (paper sec. V)."""

import math

import cv2
import hypothesis.strategies as st
import numpy as np
import pytest
from hypothesis import given, settings

from iauv.geometry import Array, inv_T, pose_to_T, transform_points, wrap_angle
from iauv.perception.stereo import StereoGeometryError, project, projection_matrices, triangulate
from iauv.perception.valve import Mark, T_panel_valve, ValveDetector, valve_mark_points
from iauv.vehicles.cameras import load_camera_config
from iauv.vehicles.hal import DetectionKind
from iauv.vehicles.layout import T_world_panel as panel_in_world
from iauv.vehicles.layout import docking_pose_in_panel, load_layout, load_panel
from iauv.vehicles.stub.stereo_camera import StereoCamera, StereoScene

PANEL = load_panel()
LAYOUT = load_layout()
# The detectors on their own: a pair that matches its nominal calibration exactly (the calibration errors
# of cameras.yaml are tested in tests/test_camera_calibration.py).
CAMERA = StereoCamera(load_camera_config().without_calibration_error(), PANEL, LAYOUT)
T_WORLD_PANEL = panel_in_world(PANEL)
QUARTER_TURNS = [0.0, math.pi / 2, math.pi, 3 * math.pi / 2]
PAINT_BGR = tuple(int(c) for c in cv2.cvtColor(np.array([[PANEL.valve.mark_hsv]], np.uint8),
                                               cv2.COLOR_HSV2BGR)[0, 0])


def docked_body(rng: np.random.Generator | None = None, pos_std_m: float = 0.002,
                rpy_std_rad: float = math.radians(0.2)) -> Array:
    """The docked body pose in the world, optionally perturbed by a few mm / tenths of a degree."""
    T_panel_body = docking_pose_in_panel(LAYOUT.docked_x_m)
    if rng is not None:
        perturbation = pose_to_T(rng.normal(0.0, pos_std_m, 3), rng.normal(0.0, rpy_std_rad, 3))
        T_panel_body = T_panel_body @ perturbation
    return T_WORLD_PANEL @ T_panel_body


def detector() -> ValveDetector:
    return ValveDetector(PANEL.valve, CAMERA.intrinsics, CAMERA.baseline_m)


def true_T_camera_valve(T_world_body: Array, angle_rad: float) -> Array:
    return inv_T(CAMERA.T_world_camera(T_world_body)) @ T_WORLD_PANEL @ T_panel_valve(PANEL, angle_rad)


def rotation_error_rad(R_a: Array, R_b: Array) -> float:
    return float(np.arccos(np.clip((np.trace(R_a.T @ R_b) - 1.0) / 2.0, -1.0, 1.0)))


# --- triangulation ----------------------------------------------------------------------------------------


def test_triangulate_recovers_points_seen_by_a_parallel_pair():
    K = CAMERA.K
    X = np.array([[-0.06, 0.0, 0.57], [0.05, 0.03, 0.6], [0.0, -0.04, 0.9]])
    uv_left = project(K, X)
    uv_right = project(K, X - [CAMERA.baseline_m, 0.0, 0.0])
    np.testing.assert_allclose(triangulate(K, CAMERA.baseline_m, uv_left, uv_right), X, atol=1e-9)
    P_left, P_right = projection_matrices(K, CAMERA.baseline_m)
    Xh = np.column_stack([X, np.ones(3)])
    np.testing.assert_allclose((Xh @ P_right.T)[:, :2] / (Xh @ P_right.T)[:, 2:], uv_right, atol=1e-9)


@pytest.mark.parametrize(("uv_right", "why"), [([[110.0, 240.0]], "negative disparity"),
                                                ([[90.0, 250.0]], "off the row")])
def test_triangulate_refuses_impossible_pairs(uv_right, why):
    with pytest.raises(StereoGeometryError):
        triangulate(CAMERA.K, CAMERA.baseline_m, [[100.0, 240.0]], uv_right, max_row_error_px=2.0)


# --- accuracy when docked ---------------------------------------------------------------------------------


@pytest.mark.parametrize("angle_rad", QUARTER_TURNS, ids=["0deg", "90deg", "180deg", "270deg"])
def test_docked_valve_pose_is_within_a_few_millimetres_and_angle_is_recovered(angle_rad):
    rng = np.random.default_rng(int(1000 + round(math.degrees(angle_rad))))
    det = detector()
    position_errors_mm, rotation_errors_deg = [], []
    for k in range(25):
        T_world_body = docked_body(rng)
        left, right = CAMERA.render(T_world_body, StereoScene(T_WORLD_PANEL, valve_angle_rad=angle_rad), rng)
        detection = det.detect(left, right, t_s=float(k))
        assert detection is not None, f"valve not detected in frame {k}"
        assert detection.kind is DetectionKind.VALVE
        assert detection.extras["valve_angle_rad"] == pytest.approx(angle_rad, abs=1e-12)
        assert abs(wrap_angle(detection.extras["valve_angle_raw_rad"] - angle_rad)) < math.radians(3)
        truth = true_T_camera_valve(T_world_body, angle_rad)
        position_errors_mm.append(1000 * np.linalg.norm(detection.T_camera_object[:3, 3] - truth[:3, 3]))
        rotation_errors_deg.append(math.degrees(rotation_error_rad(detection.T_camera_object[:3, :3],
                                                                   truth[:3, :3])))
    assert np.percentile(position_errors_mm, 95) < 2.0, position_errors_mm
    assert np.percentile(rotation_errors_deg, 95) < 2.0, rotation_errors_deg


def test_valve_angle_measured_between_quarter_turns_snaps_to_the_nearest():
    rng = np.random.default_rng(7)
    scene = StereoScene(T_WORLD_PANEL, valve_angle_rad=math.radians(80))
    left, right = CAMERA.render(docked_body(), scene, rng)
    detection = detector().detect(left, right, t_s=0.0)
    assert detection is not None
    assert detection.extras["valve_angle_rad"] == pytest.approx(math.pi / 2)
    assert math.degrees(detection.extras["valve_angle_raw_rad"]) == pytest.approx(80.0, abs=2.0)


def test_valve_half_way_between_quarter_turns_is_rejected():
    rng = np.random.default_rng(8)
    scene = StereoScene(T_WORLD_PANEL, valve_angle_rad=math.radians(45))
    left, right = CAMERA.render(docked_body(), scene, rng)
    assert detector().detect(left, right, t_s=0.0) is None


@pytest.mark.parametrize(("red_attenuation_per_m", "veiling_scale", "lamp_gain", "noise_std"),
                         [(0.6, 1.0, 1.1, 3.0), (1.0, 1.5, 1.1, 3.0), (0.25, 2.5, 0.8, 8.0),
                          (0.25, 1.0, 0.5, 3.0)],
                         ids=["redder-loss", "turbid", "backscatter-and-noise", "dim-lamps"])
def test_valve_is_still_found_in_murkier_water(red_attenuation_per_m, veiling_scale, lamp_gain, noise_std):
    """The histogram tolerates the colour shift of water that absorbs red faster, more backscatter, more
    sensor noise and weaker lamps than the default tank (cameras.yaml underwater)."""
    cameras = load_camera_config().without_calibration_error()
    uw = cameras.underwater
    water = uw.model_copy(update={
        "attenuation_per_m": [uw.attenuation_per_m[0], uw.attenuation_per_m[1], red_attenuation_per_m],
        "veiling_bgr": [veiling_scale * v for v in uw.veiling_bgr], "light_gain": lamp_gain,
        "noise_std": noise_std})
    camera = StereoCamera(cameras.model_copy(update={"underwater": water}), PANEL, LAYOUT)
    rng = np.random.default_rng(9)
    det = detector()
    for _ in range(3):
        T_world_body = docked_body(rng)
        left, right = camera.render(T_world_body, StereoScene(T_WORLD_PANEL), rng)
        detection = det.detect(left, right, t_s=0.0)
        assert detection is not None
        truth = true_T_camera_valve(T_world_body, 0.0)
        assert np.linalg.norm(detection.T_camera_object[:3, 3] - truth[:3, 3]) < 0.002


# --- rejections --------------------------------------------------------------------------------------------


def test_blank_and_noise_images_give_no_detection():
    rng = np.random.default_rng(3)
    det = detector()
    h, w = CAMERA.intrinsics.height, CAMERA.intrinsics.width
    blank = np.full((h, w, 3), 120, np.uint8)
    assert det.detect(blank, blank.copy(), t_s=0.0) is None
    for _ in range(5):
        noise_left = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        noise_right = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        assert det.detect(noise_left, noise_right, t_s=0.0) is None
    # Blobs of the paint colour scattered at random: never three that make the handle's triangle.
    for _ in range(10):
        left, right = blank.copy(), blank.copy()
        for image in (left, right):
            for u, v in rng.uniform([20, 20], [w - 20, h - 20], (3, 2)):
                image[int(v) - 5:int(v) + 5, int(u) - 5:int(u) + 5] = PAINT_BGR
        assert det.detect(left, right, t_s=0.0) is None


def _arm_across_line_of_sight(T_world_body: Array, target_panel: Array, fraction: float,
                              half_length_m: float, lateral_m: float = 0.0) -> tuple[Array, Array, float]:
    """A capsule across the line from the left camera to a point of the panel, ``fraction`` of the way."""
    cam = CAMERA.T_world_camera(T_world_body)[:3, 3]
    target = transform_points(T_WORLD_PANEL, target_panel)[0]
    centre = cam + fraction * (target - cam)
    across = T_WORLD_PANEL[:3, 1]               # along P y
    centre = centre + lateral_m * across
    return centre - half_length_m * across, centre + half_length_m * across, 0.045


def test_arm_hiding_the_valve_gives_no_detection():
    rng = np.random.default_rng(4)
    T_world_body = docked_body()
    segment = _arm_across_line_of_sight(T_world_body, np.array([PANEL.valve.position_m]), 0.6, 0.2)
    scene = StereoScene(T_WORLD_PANEL, valve_angle_rad=0.0, arm_segments=[segment])
    left, right = CAMERA.render(T_world_body, scene, rng)
    assert detector().detect(left, right, t_s=0.0) is None


def test_arm_sweeping_across_the_valve_never_gives_a_wrong_pose():
    """Sweep a forearm-sized occluder across the valve, 5 mm at a time: whenever the detector answers, the
    pose is right to a few millimetres (a sliver of a mark hidden shifts its centroid a little); with the
    arm across the valve it says None."""
    T_world_body = docked_body()
    truth = true_T_camera_valve(T_world_body, 0.0)
    det = detector()
    answered = []
    for lateral_m in np.linspace(-0.2, 0.2, 81):
        segment = _arm_across_line_of_sight(T_world_body, np.array([PANEL.valve.position_m]), 0.7, 0.04,
                                            lateral_m=float(lateral_m))
        scene = StereoScene(T_WORLD_PANEL, valve_angle_rad=0.0, arm_segments=[segment])
        left, right = CAMERA.render(T_world_body, scene, np.random.default_rng(5))
        detection = det.detect(left, right, t_s=0.0)
        if detection is not None:
            answered.append(float(lateral_m))
            assert np.linalg.norm(detection.T_camera_object[:3, 3] - truth[:3, 3]) < 0.004, lateral_m
            assert detection.extras["valve_angle_rad"] == 0.0
    assert min(answered) == pytest.approx(-0.2) and max(answered) == pytest.approx(0.2)   # clear of it
    assert not any(abs(x) < 0.1 for x in answered)                                       # across it


def test_handle_of_another_size_than_the_model_is_rejected():
    rng = np.random.default_rng(6)
    left, right = CAMERA.render(docked_body(), StereoScene(T_WORLD_PANEL), rng)
    bigger = PANEL.valve.model_copy(update={"handle_radius_m": 1.25 * PANEL.valve.handle_radius_m})
    assert ValveDetector(bigger, CAMERA.intrinsics, CAMERA.baseline_m).detect(left, right, t_s=0.0) is None
    assert detector().detect(left, right, t_s=0.0) is not None


def test_model_marks_form_a_t_at_the_handle_radius():
    marks = valve_mark_points(PANEL.valve, math.pi / 2)
    r = PANEL.valve.handle_radius_m
    np.testing.assert_allclose(np.linalg.norm(marks, axis=1), r)
    np.testing.assert_allclose(marks[0], [0.0, 0.0, r], atol=1e-12)     # the 0-deg end turned to +z
    np.testing.assert_allclose(marks[2], -marks[0], atol=1e-12)
    np.testing.assert_allclose(T_panel_valve(PANEL, 0.0)[:3, :3], np.eye(3))


# --- the geometry of steps 2-4 on exact marks ---------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(quarter=st.integers(0, 3), raw_offset_deg=st.floats(-10.0, 10.0),
       offset_m=st.tuples(*[st.floats(-0.03, 0.03)] * 3), rpy_deg=st.tuples(*[st.floats(-3.0, 3.0)] * 3))
def test_pose_and_angle_from_exact_marks_match_the_truth(quarter, raw_offset_deg, offset_m, rpy_deg):
    """Marks projected exactly (no rendering): the pose is recovered to numerical precision and the angle
    snaps to the quarter turn, for any small offset of the docked vehicle and any mark order."""
    angle = quarter * math.pi / 2 + math.radians(raw_offset_deg)
    T_world_body = docked_body() @ pose_to_T(offset_m, np.radians(rpy_deg))
    truth = true_T_camera_valve(T_world_body, angle)
    det = detector()
    X = transform_points(truth, valve_mark_points(PANEL.valve, 0.0))        # handle frame -> camera
    axis = truth[:3, 0]
    right_X = X - [CAMERA.baseline_m, 0.0, 0.0]
    def marks(points):
        areas = det.expected_mark_areas_px(points, axis)
        return [Mark((float(u), float(v)), int(round(a))) for (u, v), a in
                zip(project(CAMERA.K, points), areas, strict=True)]

    marks_left, marks_right = marks(X), marks(right_X)
    detection = det.estimate(marks_left[::-1], [marks_right[i] for i in (1, 2, 0)], t_s=0.0)
    assert detection is not None
    np.testing.assert_allclose(detection.T_camera_object, truth, atol=1e-9)
    assert detection.extras["valve_angle_rad"] == pytest.approx(quarter * math.pi / 2)
    # The panel is only nearly parallel to the camera's nominal docked orientation: the raw angle is off
    # by about the vehicle's roll.
    assert abs(wrap_angle(detection.extras["valve_angle_raw_rad"] - angle)) < math.radians(3.5)


def test_valve_covariance_is_consistent_with_the_errors():
    """Normalised position errors e^T P^-1 e over seeded docked frames average near (not above) their
    expected value 3: the covariance neither hides the errors nor is uselessly large."""
    rng = np.random.default_rng(31)
    det = detector()
    nees = []
    for k in range(24):
        angle = QUARTER_TURNS[k % 4]
        T_world_body = docked_body(rng)
        left, right = CAMERA.render(T_world_body, StereoScene(T_WORLD_PANEL, valve_angle_rad=angle), rng)
        detection = det.detect(left, right, t_s=0.0)
        assert detection is not None and detection.covariance is not None
        P = detection.covariance
        assert P.shape == (6, 6) and np.all(np.linalg.eigvalsh(P) > 0.0)
        e = detection.T_camera_object[:3, 3] - true_T_camera_valve(T_world_body, angle)[:3, 3]
        nees.append(float(e @ np.linalg.solve(P[:3, :3], e)))
    assert 0.5 < float(np.mean(nees)) < 4.5, nees
