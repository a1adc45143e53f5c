"""The modelled panel detections agree with the image detector on rendered views the fit did not use
(tools/perception_calibration.py; fitted values in vehicles/config/cameras.yaml, modelled.panel)."""

import cv2
import numpy as np
import pytest

from iauv.geometry import pose_to_T
from iauv.perception.modelled import ModelledPerception
from iauv.tools.perception_calibration import HELD_OUT_VIEWS, compare, fit_from_config, measure
from iauv.vehicles.cameras import load_camera_config
from iauv.vehicles.layout import T_world_panel, load_layout, load_panel

CFG = load_camera_config()


@pytest.fixture(scope="module")
def held_out():
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        return measure(HELD_OUT_VIEWS, samples_per_view=6, seed=1)
    finally:
        cv2.setNumThreads(threads)


def test_modelled_spread_and_bias_match_the_image_detector_on_held_out_views(held_out):
    rms, mean = compare(held_out, fit_from_config(CFG.modelled.panel))
    x, y, z, rx, ry, rz = range(6)
    # Across, in depth and in the tilt about the camera's y axis: the spread within 25 %, the mean
    # error within 0.75 of the modelled std (the stated bias bound).
    for axis in (y, z, ry):
        assert 0.75 <= rms[axis] <= 1.25, (axis, rms)
        assert abs(mean[axis]) <= 0.75, (axis, mean)
    # On x, rx and rz the model's spread is larger than the detector's (it is conservative there: the
    # errors at frontal views, in the fit, are larger than at these incidences).
    for axis in (x, rx, rz):
        assert rms[axis] <= 1.25, (axis, rms)


def test_the_image_detector_finds_the_panel_on_held_out_views_about_as_often_as_modelled(held_out):
    missed = sum(s.error is None for s in held_out) / len(held_out)
    assert missed <= CFG.modelled.panel.dropout_probability + 0.05


def test_modelled_detections_report_the_covariance_the_image_detector_reports(held_out):
    p = CFG.modelled.panel
    law = fit_from_config(p)
    hit = [s for s in held_out if s.error is not None]
    d = np.array([s.distance_m for s in hit])
    image = np.array([s.reported_std for s in hit])
    modelled = law.reported_std_at_reference[None, :] * (d[:, None] / law.reference_distance_m) \
        ** law.reported_exponent
    ratio = np.exp(np.mean(np.log(image / modelled), axis=0))     # geometric mean per axis
    assert np.all((ratio > 0.6) & (ratio < 1.6)), ratio
    # A modelled detection carries that reported covariance, not its own (smaller) noise.
    panel, layout = load_panel(), load_layout()
    T_wp = T_world_panel(panel)
    cam = layout.front_camera.position_m
    T_world_body = T_wp @ pose_to_T([-2.0 - cam[0], 0.0, -cam[2]], [0.0, 0.0, 0.0])
    rng = np.random.default_rng(0)
    det = None
    while det is None:
        det = ModelledPerception(CFG, panel, layout).panel(T_world_body, T_wp, 0.0, rng)
    reported = np.sqrt(np.diag(det.covariance))
    assert reported[:3] == pytest.approx(p.reported_position_std_m, rel=0.05)
    assert reported[2] > 2.0 * p.position_std_m[2]
