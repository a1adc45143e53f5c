"""Stereo perception: detector throughput on one core and the paper's static test (sec. VIII, Fig. 7).

- ``valve_fps``: valve detections per second, one stereo pair (two 640 x 480 images) each;
- ``marker_fps``: marker detections (find + pose) per second, one 640 x 480 image each;
- ``valve_repeatability_mm``, ``marker_repeatability_mm``: mean distance of each estimate to the mean
  estimate over the 30 s static test (the paper: 0.57 mm and 0.9 mm).

Rendering is not timed in the fps figures: only the detectors' work on images rendered beforehand.
"""

from __future__ import annotations

import time

import cv2
import numpy as np

from iauv.perception.markers import MarkerDetector
from iauv.perception.valve import ValveDetector
from iauv.vehicles.cameras import load_camera_config
from iauv.vehicles.hal import DetectionKind
from iauv.vehicles.layout import T_world_panel, docking_pose_in_panel, load_layout, load_panel
from iauv.vehicles.stub.stereo_camera import StereoCamera, StereoScene, repeatability_mm, static_test

SEED = 2014
N_IMAGES = 8          # distinct noisy renders cycled through while timing
MIN_TIME_S = 1.0      # time each detector for at least this long


def _docked_frames() -> tuple[StereoCamera, list[tuple[np.ndarray, np.ndarray]]]:
    panel, layout = load_panel(), load_layout()
    camera = StereoCamera(load_camera_config(), panel, layout)
    rng = np.random.default_rng(SEED)
    T_wp = T_world_panel(panel)
    T_world_body = T_wp @ docking_pose_in_panel(layout.docked_x_m)
    frames = [camera.render(T_world_body, StereoScene(T_wp), rng) for _ in range(N_IMAGES)]
    return camera, frames


def _rate_per_s(fn, items) -> float:
    cv2.setNumThreads(1)
    n, start = 0, time.perf_counter()
    while True:
        for item in items:
            if fn(item) is None:
                raise RuntimeError("detector failed on a docked frame")
            n += 1
        elapsed = time.perf_counter() - start
        if elapsed >= MIN_TIME_S:
            return n / elapsed


def valve_fps() -> float:
    camera, frames = _docked_frames()
    detector = ValveDetector(camera.panel.valve, camera.intrinsics, camera.baseline_m)
    return _rate_per_s(lambda pair: detector.detect(pair[0], pair[1], 0.0), frames)


def marker_fps() -> float:
    camera, frames = _docked_frames()
    m = camera.panel.marker
    detector = MarkerDetector(m.dictionary, camera.intrinsics)
    return _rate_per_s(lambda pair: detector.detect(pair[0], 0.0, m.id, m.size_m, DetectionKind.CONNECTOR),
                       frames)


_STATIC: dict = {}


def _static() -> dict:
    if not _STATIC:
        _STATIC.update(static_test(np.random.default_rng(SEED), duration_s=30.0))
    return _STATIC


def valve_repeatability_mm() -> float:
    return repeatability_mm(_static()["valve"])[0]


def marker_repeatability_mm() -> float:
    return repeatability_mm(_static()["marker"])[0]


METRICS = {
    "valve_fps": valve_fps,
    "marker_fps": marker_fps,
    "valve_repeatability_mm": valve_repeatability_mm,
    "marker_repeatability_mm": marker_repeatability_mm,
}
