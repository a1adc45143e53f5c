"""The paper's static test (sec. VIII, Fig. 7): docked, nothing moving, 30 s of stereo frames, each with new
sensor noise. Repeatability = mean and standard deviation of the distance of each estimate to the mean
estimate. The paper measured 0.57 +- 0.53 mm for the valve and 0.9 +- 0.79 mm for the marker."""

import math

import numpy as np
import pytest

from iauv.geometry import Array, pose_to_T
from perception.markers import MarkerDetector
from perception.valve import ValveDetector
from vehicles.hal import DetectionKind
from vehicles.layout import T_world_panel as panel_in_world
from vehicles.layout import docking_pose_in_panel, load_layout, load_panel
from vehicles.stub.camera_config import load_camera_config
from vehicles.stub.stereo_camera import StereoCamera, StereoScene

DURATION_S = 30.0
# Bounds asserted on our simulation; they sit at the paper's figures, which include effects the stub does
# not model (light changes, vibration of the docked vehicle), so the simulation should stay below them.
VALVE_BOUND_MM = (0.57, 0.53)
MARKER_BOUND_MM = (0.9, 0.79)


def repeatability_mm(positions_m: Array) -> tuple[float, float]:
    """Mean and standard deviation (mm) of each estimate's distance to the mean estimate."""
    P = np.asarray(positions_m, dtype=float).reshape(-1, 3)
    d = np.linalg.norm(P - P.mean(axis=0), axis=1)
    return 1000.0 * float(d.mean()), 1000.0 * float(d.std())


def static_test(seed: int, duration_s: float = DURATION_S) -> dict[str, object]:
    panel, layout, cameras = load_panel(), load_layout(), load_camera_config()
    camera = StereoCamera(cameras, panel, layout)
    rng = np.random.default_rng(seed)
    T_world_panel = panel_in_world(panel)
    # Docked, seated a little off the nominal pose (one draw), then still for the whole test.
    T_world_body = T_world_panel @ docking_pose_in_panel(layout.docked_x_m) @ pose_to_T(
        rng.normal(0.0, 0.002, 3), rng.normal(0.0, math.radians(0.2), 3))
    scene = StereoScene(T_world_panel, valve_angle_rad=0.0)
    valve = ValveDetector(panel.valve, camera.intrinsics, camera.baseline_m)
    marker = MarkerDetector(panel.marker.dictionary, camera.intrinsics)
    n_frames = int(round(duration_s * cameras.stereo.rate_hz))
    valve_positions, marker_positions = [], []
    for k in range(n_frames):
        t_s = k / cameras.stereo.rate_hz
        left, right = camera.render(T_world_body, scene, rng)
        v = valve.detect(left, right, t_s)
        if v is not None:
            valve_positions.append(v.T_camera_object[:3, 3])
        m = marker.detect(left, t_s, panel.marker.id, panel.marker.size_m, DetectionKind.CONNECTOR)
        if m is not None:
            marker_positions.append(m.T_camera_object[:3, 3])
    return {"frames": n_frames, "valve": np.array(valve_positions), "marker": np.array(marker_positions)}


@pytest.fixture(scope="module")
def result():
    return static_test(seed=2014)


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
