"""ArUco marker detection and pose (paper secs. V and VI), and the valve/connector fallback transforms."""

import math

import cv2
import numpy as np
import pytest

from iauv.geometry import Array, inv_T, make_T, pose_to_T, rot_x, rot_y
from iauv.perception.markers import (
    MarkerDetector,
    T_marker_connector,
    T_panel_connector,
    T_panel_marker,
    aruco_dictionary,
    connector_from_marker,
    connector_from_valve,
    valve_from_connector,
)
from iauv.perception.valve import T_panel_valve, ValveDetector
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
JAW_DICT, JAW_ID, JAW_SIZE_M = CAMERA.jaw_dictionary, CAMERA.jaw_marker_id, CAMERA.jaw_marker_size_m


def docked_body(rng: np.random.Generator | None = None) -> Array:
    T_panel_body = docking_pose_in_panel(LAYOUT.docked_x_m)
    if rng is not None:
        perturbation = pose_to_T(rng.normal(0.0, 0.002, 3), rng.normal(0.0, math.radians(0.2), 3))
        T_panel_body = T_panel_body @ perturbation
    return T_WORLD_PANEL @ T_panel_body


def detector() -> MarkerDetector:
    return MarkerDetector(PANEL.marker.dictionary, CAMERA.intrinsics)


def T_camera_world(T_world_body: Array) -> Array:
    return inv_T(CAMERA.T_world_camera(T_world_body))


def rotation_error_deg(R_a: Array, R_b: Array) -> float:
    return math.degrees(float(np.arccos(np.clip((np.trace(R_a.T @ R_b) - 1.0) / 2.0, -1.0, 1.0))))


def test_docked_panel_marker_and_connector_poses_are_within_a_few_millimetres():
    rng = np.random.default_rng(21)
    det = detector()
    marker_mm, connector_mm, rotation_deg = [], [], []
    for k in range(30):
        T_world_body = docked_body(rng)
        left, _ = CAMERA.render(T_world_body, StereoScene(T_WORLD_PANEL), rng)
        detection = det.detect(left, float(k), PANEL.marker.id, PANEL.marker.size_m, DetectionKind.CONNECTOR)
        assert detection is not None, f"marker not detected in frame {k}"
        assert detection.kind is DetectionKind.CONNECTOR
        true_marker = T_camera_world(T_world_body) @ T_WORLD_PANEL @ T_panel_marker(PANEL)
        true_connector = T_camera_world(T_world_body) @ T_WORLD_PANEL @ T_panel_connector(PANEL)
        connector = connector_from_marker(detection.T_camera_object, T_marker_connector(PANEL))
        marker_mm.append(1000 * np.linalg.norm(detection.T_camera_object[:3, 3] - true_marker[:3, 3]))
        connector_mm.append(1000 * np.linalg.norm(connector[:3, 3] - true_connector[:3, 3]))
        rotation_deg.append(rotation_error_deg(detection.T_camera_object[:3, :3], true_marker[:3, :3]))
    assert np.percentile(marker_mm, 95) < 2.0, marker_mm
    assert np.percentile(connector_mm, 95) < 3.0, connector_mm
    assert np.percentile(rotation_deg, 95) < 2.0, rotation_deg


@pytest.mark.parametrize(("distance_m", "tilt_deg"), [(0.30, 0.0), (0.40, 25.0), (0.50, -35.0)])
def test_jaw_marker_pose_is_recovered_in_front_of_the_camera(distance_m, tilt_deg):
    T_world_body = docked_body()
    # Facing the camera (marker z towards it), tilted about the marker's x, a little off the optical axis.
    T_camera_jaw = make_T(rot_x(math.pi + math.radians(tilt_deg)) @ rot_y(math.radians(10)),
                          [0.03, -0.02, distance_m])
    T_world_jaw = CAMERA.T_world_camera(T_world_body) @ T_camera_jaw
    up = T_world_jaw[:3, 1]                                    # the forearm leaves the jaw above the marker
    forearm = (T_world_jaw[:3, 3] + 0.05 * up, T_world_jaw[:3, 3] + 0.3 * up, 0.04)
    scene = StereoScene(T_WORLD_PANEL, T_world_jaw_marker=T_world_jaw, arm_segments=[forearm])
    left, _ = CAMERA.render(T_world_body, scene, np.random.default_rng(22))
    det = MarkerDetector(JAW_DICT, CAMERA.intrinsics)
    detection = det.detect(left, 0.0, JAW_ID, JAW_SIZE_M, DetectionKind.JAW_MARKER)
    assert detection is not None
    assert detection.kind is DetectionKind.JAW_MARKER
    assert np.linalg.norm(detection.T_camera_object[:3, 3] - T_camera_jaw[:3, 3]) < 0.002
    assert rotation_error_deg(detection.T_camera_object[:3, :3], T_camera_jaw[:3, :3]) < 2.0


def test_jaw_marker_turned_away_from_the_camera_is_not_detected():
    T_world_body = docked_body()
    T_camera_jaw = make_T(np.eye(3), [0.0, 0.0, 0.35])        # printed face looking away from the camera
    scene = StereoScene(T_WORLD_PANEL, T_world_jaw_marker=CAMERA.T_world_camera(T_world_body) @ T_camera_jaw)
    left, _ = CAMERA.render(T_world_body, scene, np.random.default_rng(23))
    assert detector().detect(left, 0.0, JAW_ID, JAW_SIZE_M, DetectionKind.JAW_MARKER) is None


def test_blank_and_noise_images_give_no_marker():
    rng = np.random.default_rng(24)
    det = detector()
    h, w = CAMERA.intrinsics.height, CAMERA.intrinsics.width
    assert det.detect(np.full((h, w, 3), 120, np.uint8), 0.0, PANEL.marker.id, PANEL.marker.size_m,
                      DetectionKind.CONNECTOR) is None
    for _ in range(10):
        noise = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        assert det.find(noise) == {}


def test_a_marker_id_not_in_view_gives_none():
    left, _ = CAMERA.render(docked_body(), StereoScene(T_WORLD_PANEL), np.random.default_rng(25))
    det = detector()
    assert det.detect(left, 0.0, PANEL.marker.id, PANEL.marker.size_m, DetectionKind.CONNECTOR) is not None
    assert det.detect(left, 0.0, JAW_ID, JAW_SIZE_M, DetectionKind.JAW_MARKER) is None


def test_arm_hiding_the_panel_marker_gives_none():
    T_world_body = docked_body()
    cam = CAMERA.T_world_camera(T_world_body)[:3, 3]
    marker = (T_WORLD_PANEL @ T_panel_marker(PANEL))[:3, 3]
    centre = cam + 0.6 * (marker - cam)
    across = T_WORLD_PANEL[:3, 1]
    scene = StereoScene(T_WORLD_PANEL, arm_segments=[(centre - 0.15 * across, centre + 0.15 * across, 0.045)])
    left, _ = CAMERA.render(T_world_body, scene, np.random.default_rng(26))
    assert detector().detect(left, 0.0, PANEL.marker.id, PANEL.marker.size_m, DetectionKind.CONNECTOR) is None


def test_unknown_dictionary_name_is_refused():
    with pytest.raises(ValueError, match="DICT_5X5_7"):
        aruco_dictionary("DICT_5X5_7")


# --- the paper's fallback: one detector gives both objects ----------------------------------------------


@pytest.mark.parametrize("angle_rad", [0.0, math.pi / 2, math.pi, 3 * math.pi / 2])
def test_valve_and_connector_follow_from_each_other_through_the_static_transform(angle_rad):
    T_c_panel = T_camera_world(docked_body()) @ T_WORLD_PANEL
    true_valve = T_c_panel @ T_panel_valve(PANEL, angle_rad)
    true_connector = T_c_panel @ T_panel_connector(PANEL)
    np.testing.assert_allclose(connector_from_valve(true_valve, PANEL, angle_rad), true_connector, atol=1e-12)
    np.testing.assert_allclose(valve_from_connector(true_connector, PANEL, angle_rad), true_valve, atol=1e-12)
    # The connector is 0.24 m from the valve along P y: a wrong sign or axis would move it by that much.
    assert np.linalg.norm(true_connector[:3, 3] - true_valve[:3, 3]) == pytest.approx(0.24)


def test_connector_from_the_valve_detection_and_valve_from_the_marker_are_within_millimetres():
    rng = np.random.default_rng(27)
    T_world_body = docked_body(rng)
    angle = math.pi / 2
    left, right = CAMERA.render(T_world_body, StereoScene(T_WORLD_PANEL, valve_angle_rad=angle), rng)
    T_c_panel = T_camera_world(T_world_body) @ T_WORLD_PANEL
    valve = ValveDetector(PANEL.valve, CAMERA.intrinsics, CAMERA.baseline_m).detect(left, right, 0.0)
    marker = detector().detect(left, 0.0, PANEL.marker.id, PANEL.marker.size_m, DetectionKind.CONNECTOR)
    assert valve is not None and marker is not None
    connector = connector_from_valve(valve.T_camera_object, PANEL, valve.extras["valve_angle_rad"])
    assert np.linalg.norm(connector[:3, 3] - (T_c_panel @ T_panel_connector(PANEL))[:3, 3]) < 0.005
    T_camera_connector = connector_from_marker(marker.T_camera_object, T_marker_connector(PANEL))
    valve_guess = valve_from_connector(T_camera_connector, PANEL, angle)
    assert np.linalg.norm(valve_guess[:3, 3] - (T_c_panel @ T_panel_valve(PANEL, angle))[:3, 3]) < 0.005


def test_marker_covariance_is_consistent_with_the_errors():
    """Normalised position errors e^T P^-1 e average near (not above) their expected value 3; depth along
    the optical axis is the least certain direction."""
    rng = np.random.default_rng(31)
    det = detector()
    nees = []
    for _ in range(24):
        T_world_body = docked_body(rng)
        left, _ = CAMERA.render(T_world_body, StereoScene(T_WORLD_PANEL), rng)
        detection = det.detect(left, 0.0, PANEL.marker.id, PANEL.marker.size_m, DetectionKind.CONNECTOR)
        assert detection is not None and detection.covariance is not None
        P = detection.covariance
        assert np.argmax(np.diag(P)[:3]) == 2
        e = detection.T_camera_object[:3, 3] - (T_camera_world(T_world_body) @ T_WORLD_PANEL
                                                @ T_panel_marker(PANEL))[:3, 3]
        nees.append(float(e @ np.linalg.solve(P[:3, :3], e)))
    assert 0.5 < float(np.mean(nees)) < 4.5, nees


def test_a_pulled_out_hot_stab_shows_more_of_itself_than_a_plugged_one():
    """The hot stab is drawn only where it is in front of the panel face: pulling it out along its axis
    uncovers the part that was inside the receptacle."""
    T_world_body = docked_body()
    T_plugged = T_WORLD_PANEL @ T_panel_connector(PANEL)
    pulled = T_plugged @ make_T(np.eye(3), [-PANEL.connector.unplug_distance_m, 0.0, 0.0])

    def yellow_px(connector_T_world):
        left, _ = CAMERA.render(T_world_body, StereoScene(T_WORLD_PANEL, connector_T_world=connector_T_world),
                                np.random.default_rng(28))
        hsv = cv2.cvtColor(left, cv2.COLOR_BGR2HSV)
        return int(np.count_nonzero((hsv[..., 0] > 20) & (hsv[..., 0] < 40) & (hsv[..., 1] > 100)))

    plugged_px, default_px, pulled_px = yellow_px(T_plugged), yellow_px(None), yellow_px(pulled)
    assert plugged_px == default_px > 200
    assert pulled_px > 1.3 * plugged_px


def test_arm_sweeping_across_the_panel_marker_never_gives_a_wrong_pose():
    """Sweep an arm segment across the marker, 2.5 mm at a time: whenever the detector answers, the pose
    is right (an edge whose quiet zone is hidden is not fitted); with the arm across it, None."""
    T_world_body = docked_body()
    cam = CAMERA.T_world_camera(T_world_body)[:3, 3]
    marker = (T_WORLD_PANEL @ T_panel_marker(PANEL))[:3, 3]
    truth = T_camera_world(T_world_body) @ T_WORLD_PANEL @ T_panel_marker(PANEL)
    det = detector()
    answered = []
    for lateral_m in np.linspace(-0.1, 0.1, 81):
        centre = cam + 0.7 * (marker - cam) + lateral_m * T_WORLD_PANEL[:3, 1]
        segment = (centre - 0.03 * T_WORLD_PANEL[:3, 2], centre + 0.3 * T_WORLD_PANEL[:3, 2], 0.03)
        left, _ = CAMERA.render(T_world_body, StereoScene(T_WORLD_PANEL, arm_segments=[segment]),
                                np.random.default_rng(29))
        detection = det.detect(left, 0.0, PANEL.marker.id, PANEL.marker.size_m, DetectionKind.CONNECTOR)
        if detection is not None:
            answered.append(float(lateral_m))
            assert np.linalg.norm(detection.T_camera_object[:3, 3] - truth[:3, 3]) < 0.002, lateral_m
    assert min(answered) == pytest.approx(-0.1) and max(answered) == pytest.approx(0.1)
    assert not any(abs(x) < 0.04 for x in answered)
