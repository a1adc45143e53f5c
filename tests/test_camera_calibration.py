"""The front camera's calibration errors: the stub renders with the unit's true intrinsics and mount, the
detectors assume the nominal ones, and the modelled mode reports what the image detector reports."""

import numpy as np
import pytest

from iauv.geometry import inv_T, pose_to_T
from iauv.perception.modelled import ModelledPerception
from iauv.perception.panel import PanelDetector
from iauv.vehicles.cameras import load_camera_config
from iauv.vehicles.layout import T_body_front_camera, T_world_panel, load_layout, load_panel
from iauv.vehicles.stub.front_camera import FrontCamera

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
