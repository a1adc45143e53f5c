"""The cameras' calibration errors (the front camera and the stereo pair): the stub renders with the units'
true intrinsics, baseline and mount, the detectors assume the nominal ones, and the modelled mode reports
what the image detectors report."""

import numpy as np
import pytest

from iauv.geometry import inv_T, pose_to_T
from iauv.perception.markers import MarkerDetector, T_panel_marker
from iauv.perception.modelled import ModelledPerception
from iauv.perception.panel import PanelDetector
from iauv.perception.valve import T_panel_valve, ValveDetector
from iauv.vehicles.cameras import CalibrationError, load_camera_config
from iauv.vehicles.hal import DetectionKind
from iauv.vehicles.layout import (
    T_body_front_camera,
    T_body_stereo,
    T_world_panel,
    docking_pose_in_panel,
    load_layout,
    load_panel,
)
from iauv.vehicles.stub.front_camera import FrontCamera
from iauv.vehicles.stub.stereo_camera import PairCalibration, StereoCamera, StereoScene

CFG = load_camera_config()
PANEL = load_panel()
LAYOUT = load_layout()
T_WP = T_world_panel(PANEL)


def noiseless(cfg):
    m = cfg.modelled
    panel = m.panel.model_copy(update={"dropout_probability": 0.0, "position_std_m": [0.0] * 3,
                                       "rotation_std_rad": [0.0] * 3})
    return m.model_copy(update={"panel": panel})


def vehicle(x_m, y_m=0.0, yaw_rad=0.0):
    return T_WP @ pose_to_T([x_m, y_m, -LAYOUT.front_camera.position_m[2]], [0.0, 0.0, yaw_rad])


def test_the_unit_renders_with_its_true_intrinsics_and_mount_and_the_detector_keeps_the_nominal_ones():
    camera = FrontCamera(CFG, PANEL, LAYOUT)
    e = CFG.front.calibration_error
    assert camera.intrinsics.fx == pytest.approx(CFG.front.intrinsics().fx * (1 + e.focal_rel))
    assert camera.intrinsics.cx == pytest.approx(CFG.front.intrinsics().cx + e.principal_point_px[0])
    nominal = T_body_front_camera(LAYOUT)
    assert np.linalg.norm(camera.T_body_camera[:3, 3] - nominal[:3, 3]) == pytest.approx(
        np.linalg.norm(e.mount_position_m))
    assert PanelDetector.from_config(PANEL, CFG.front.intrinsics()).intrinsics.fx == CFG.front.intrinsics().fx


@pytest.mark.parametrize("x_m, y_m, yaw_rad", [(-2.6, 0.0, 0.0), (-3.5, 0.3, 0.1), (-1.8, -0.2, -0.05)])
def test_the_modelled_mode_reports_the_calibration_error_the_image_detector_shows(x_m, y_m, yaw_rad):
    T_world_body = vehicle(x_m, y_m, yaw_rad)
    image = FrontCamera(CFG, PANEL, LAYOUT).render(T_world_body, T_WP, np.random.default_rng(0))
    det = PanelDetector.from_config(PANEL, CFG.front.intrinsics()).detect(image, 0.0)
    assert det is not None
    modelled = ModelledPerception(CFG, PANEL, LAYOUT, noiseless(CFG)).panel(T_world_body, T_WP, 0.0,
                                                                             np.random.default_rng(0))
    assert modelled is not None
    # What a perfectly calibrated camera would see: the error the calibration adds is several mm ...
    ideal = inv_T(T_world_body @ T_body_front_camera(LAYOUT)) @ T_WP
    bias = np.linalg.norm(det.T_camera_object[:3, 3] - ideal[:3, 3])
    assert bias > 0.005
    # ... and the modelled mode reproduces it to a fraction of it.
    assert np.linalg.norm(det.T_camera_object[:3, 3] - modelled.T_camera_object[:3, 3]) < 0.35 * bias


# -- the stereo pair --------------------------------------------------------------------------------

def docked_body():
    return T_WP @ docking_pose_in_panel(LAYOUT.docked_x_m)


def test_the_stereo_pair_renders_with_its_true_calibration_and_offers_the_nominal_one_to_detectors():
    camera = StereoCamera(CFG, PANEL, LAYOUT)
    e = CFG.stereo.calibration_error
    assert camera.intrinsics.fx == CFG.stereo.intrinsics().fx                  # what detectors are given
    assert camera.true_intrinsics.fx == pytest.approx(CFG.stereo.intrinsics().fx * (1 + e.focal_rel))
    assert camera.baseline_m == LAYOUT.stereo_camera.baseline_m
    assert camera.true_baseline_m == pytest.approx(LAYOUT.stereo_camera.baseline_m + e.baseline_m)
    right_in_left = inv_T(camera.T_body_camera["left"]) @ camera.T_body_camera["right"]
    np.testing.assert_allclose(right_in_left[:3, 3], [camera.true_baseline_m, 0.0, 0.0], atol=1e-12)
    nominal = T_body_stereo(LAYOUT, "left")
    assert np.linalg.norm(camera.T_body_camera["left"][:3, 3] - nominal[:3, 3]) == pytest.approx(
        np.linalg.norm(e.mount_position_m))


def _mean_detections(kind, cfg):
    """Mean position (left camera frame) of the image detector with the nominal calibration over five
    docked frames with fresh noise, and the true pose in the true left camera."""
    camera = StereoCamera(cfg, PANEL, LAYOUT)
    T_world_body = docked_body()
    scene = StereoScene(T_WP, valve_angle_rad=PANEL.valve.initial_angle_rad)
    rng = np.random.default_rng(5)
    if kind == "valve":
        detector = ValveDetector(PANEL.valve, camera.intrinsics, camera.baseline_m)
        T_world_object = T_WP @ T_panel_valve(PANEL, PANEL.valve.initial_angle_rad)
    else:
        detector = MarkerDetector(PANEL.marker.dictionary, camera.intrinsics)
        T_world_object = T_WP @ T_panel_marker(PANEL)
    positions = []
    for k in range(5):
        left, right = camera.render(T_world_body, scene, rng)
        if kind == "valve":
            det = detector.detect(left, right, float(k))
        else:
            det = detector.detect(left, float(k), PANEL.marker.id, PANEL.marker.size_m,
                                  DetectionKind.CONNECTOR)
        assert det is not None
        positions.append(det.T_camera_object[:3, 3])
    truth = inv_T(T_world_body @ camera.T_body_camera["left"]) @ T_world_object
    return np.mean(positions, axis=0), truth


@pytest.mark.parametrize("kind", ["valve", "marker"])
def test_the_stereo_calibration_error_shows_in_the_image_detections_as_the_modelled_mode_says(kind):
    """The intrinsic and baseline errors against a pair with the same (true) mount and exact intrinsics:
    the same view, so the detectors' own small biases cancel in the difference."""
    e = CFG.stereo.calibration_error
    mount = CalibrationError(mount_position_m=e.mount_position_m, mount_rpy_rad=e.mount_rpy_rad)
    mount_only = CFG.model_copy(update={"stereo": CFG.stereo.model_copy(update={"calibration_error": mount})})
    measured, truth = _mean_detections(kind, CFG)
    reference, truth_again = _mean_detections(kind, mount_only)
    np.testing.assert_allclose(truth, truth_again)
    pair = PairCalibration(CFG, LAYOUT)
    modelled = (pair.as_calibrated(truth, triangulated=True) if kind == "valve"
                else pair.as_calibrated(truth, triangulated=False, marker_size_m=PANEL.marker.size_m))
    # The calibration error moves the detection by a few mm at the docked range ...
    shift = measured - reference
    assert np.linalg.norm(shift) > 0.0015
    # ... and the first-order model of it (what the modelled mode reports) accounts for most of it.
    assert np.linalg.norm(shift - (modelled[:3, 3] - truth[:3, 3])) < 0.35 * np.linalg.norm(shift)
