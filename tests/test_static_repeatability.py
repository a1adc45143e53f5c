"""The paper's static test (sec. VIII, Fig. 7): docked, nothing moving, 30 s of stereo frames, each with new
sensor noise. Repeatability = mean and standard deviation of the distance of each estimate to the mean
estimate. The paper measured 0.57 +- 0.53 mm for the valve and 0.9 +- 0.79 mm for the marker."""

import numpy as np
import pytest

from iauv.vehicles.cameras import load_camera_config
from iauv.vehicles.stub.stereo_camera import repeatability_mm, static_test

DURATION_S = 30.0
# Bounds asserted on our simulation; they sit at the paper's figures, which include effects the stub does
# not model (light changes, vibration of the docked vehicle), so the simulation should stay below them.
VALVE_BOUND_MM = (0.57, 0.53)
MARKER_BOUND_MM = (0.9, 0.79)


@pytest.fixture(scope="module")
def result():
    return static_test(np.random.default_rng(2014), duration_s=DURATION_S)


def test_static_test_detects_the_valve_and_the_marker_in_every_frame(result):
    assert len(result["valve"]) == result["frames"] == int(DURATION_S * load_camera_config().stereo.rate_hz)
    assert len(result["marker"]) == result["frames"]


def test_static_valve_repeatability_is_within_the_papers_figures(result):
    mean_mm, std_mm = repeatability_mm(result["valve"])
    print(f"\nvalve repeatability: {mean_mm:.3f} +- {std_mm:.3f} mm over {len(result['valve'])} estimates "
          f"(paper: 0.57 +- 0.53 mm)")
    assert mean_mm < VALVE_BOUND_MM[0]
    assert std_mm < VALVE_BOUND_MM[1]


def test_static_marker_repeatability_is_within_the_papers_figures(result):
    mean_mm, std_mm = repeatability_mm(result["marker"])
    print(f"\nmarker repeatability: {mean_mm:.3f} +- {std_mm:.3f} mm over {len(result['marker'])} estimates "
          f"(paper: 0.9 +- 0.79 mm)")
    assert mean_mm < MARKER_BOUND_MM[0]
    assert std_mm < MARKER_BOUND_MM[1]


def test_repeatability_of_identical_estimates_is_zero_and_of_a_spread_is_its_distance():
    assert repeatability_mm(np.zeros((5, 3))) == (0.0, 0.0)
    mean_mm, std_mm = repeatability_mm([[0.001, 0.0, 0.0], [-0.001, 0.0, 0.0]])
    assert mean_mm == pytest.approx(1.0) and std_mm == pytest.approx(0.0)


def test_still_scene_frames_differ_only_by_fresh_sensor_noise_and_a_seed_reproduces_them():
    from iauv.vehicles.layout import T_world_panel, docking_pose_in_panel, load_layout, load_panel
    from iauv.vehicles.stub.stereo_camera import StereoCamera, StereoScene

    panel, layout, cameras = load_panel(), load_layout(), load_camera_config()
    camera = StereoCamera(cameras, panel, layout)
    T_wp = T_world_panel(panel)
    T_world_body = T_wp @ docking_pose_in_panel(layout.docked_x_m)
    scene = StereoScene(T_wp)
    rng = np.random.default_rng(1)
    first, second = camera.render(T_world_body, scene, rng), camera.render(T_world_body, scene, rng)
    again = camera.render(T_world_body, scene, np.random.default_rng(1))
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a, b)
    diff = first[0].astype(float) - second[0].astype(float)
    noise_std = cameras.underwater.noise_std
    assert 0.5 * noise_std * np.sqrt(2) < diff.std() < 1.5 * noise_std * np.sqrt(2)
    assert abs(diff.mean()) < 0.2
