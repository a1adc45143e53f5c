"""Front-camera benchmarks: ORB panel detection rate and front-camera rendering rate, on one core.

- ``panel_fps``: frames per second of :class:`perception.panel.PanelDetector` as the vehicle uses it
  (``PanelDetector.from_config()``, with the region hint predicted from a pose estimate a few centimetres
  and about a degree off the truth, as the navigation filter gives), on 640 x 480 rendered images with
  the camera about 2 m from the panel.
- ``panel_fps_no_hint``: the same without the region hint (the first detection, or after a loss).
- ``front_render_fps``: frames per second of :meth:`vehicles.stub.front_camera.FrontCamera.render` for the
  same views.

OpenCV is held to one thread while measuring, and rates are per second of this process's CPU time, so
that other work on the machine does not count against them.
"""

from __future__ import annotations

import time

import cv2
import numpy as np

from iauv.geometry import make_T, pose_to_T
from iauv.perception.panel import PanelDetector, panel_roi
from iauv.vehicles.cameras import load_camera_config
from iauv.vehicles.layout import T_world_panel, load_layout, load_panel
from iauv.vehicles.stub.front_camera import FrontCamera

_N_VIEWS = 20
_MIN_SECONDS = 1.5


def _views(rng: np.random.Generator) -> tuple[FrontCamera, np.ndarray, list[np.ndarray]]:
    panel, layout = load_panel(), load_layout()
    camera = FrontCamera(load_camera_config(), panel, layout)
    T_wp = T_world_panel(panel)
    x_cam = layout.front_camera.position_m[0]
    poses = []
    for _ in range(_N_VIEWS):
        y = rng.uniform(-0.3, 0.3)
        poses.append(T_wp @ pose_to_T([-2.0 - x_cam + rng.uniform(-0.1, 0.1), y, rng.uniform(-0.1, 0.1)],
                                      [0.0, 0.0, -0.5 * y / 2.0 + rng.uniform(-0.05, 0.05)]))
    return camera, T_wp, poses


def _rate(fn, items) -> float:
    """Calls per second of process CPU time (one thread: the rate on one core, whatever else runs)."""
    n, start = 0, time.process_time()
    while True:
        for item in items:
            fn(item)
        n += len(items)
        elapsed = time.process_time() - start
        if elapsed >= _MIN_SECONDS:
            return n / elapsed


def _one_thread(measure):
    def wrapped() -> float:
        threads = cv2.getNumThreads()
        cv2.setNumThreads(1)
        try:
            return measure()
        finally:
            cv2.setNumThreads(threads)
    return wrapped


def _panel_frames() -> tuple[PanelDetector, list[tuple[np.ndarray, tuple | None]]]:
    rng = np.random.default_rng(7)
    camera, T_wp, poses = _views(rng)
    detector = PanelDetector.from_config()
    frames = []
    for T_world_body in poses:
        image = camera.render(T_world_body, T_wp, rng)
        truth = camera.T_camera_panel(T_world_body, T_wp)
        # The filter's prediction: a few cm and about a degree off.
        err = pose_to_T(rng.normal(0.0, 0.03, 3), rng.normal(0.0, 0.015, 3))
        predicted = make_T(err[:3, :3] @ truth[:3, :3], truth[:3, 3] + err[:3, 3])
        frames.append((image, panel_roi(detector.intrinsics, predicted, detector.texture_size_m)))
    found = sum(detector.detect(image, 0.0, roi) is not None for image, roi in frames)
    if found < 0.9 * len(frames):
        raise RuntimeError(f"the detector found the panel in only {found} of {len(frames)} benchmark frames")
    return detector, frames


@_one_thread
def panel_fps() -> float:
    detector, frames = _panel_frames()
    return _rate(lambda frame: detector.detect(frame[0], 0.0, frame[1]), frames)


@_one_thread
def panel_fps_no_hint() -> float:
    detector, frames = _panel_frames()
    return _rate(lambda frame: detector.detect(frame[0], 0.0), frames)


@_one_thread
def front_render_fps() -> float:
    rng = np.random.default_rng(8)
    camera, T_wp, poses = _views(rng)
    return _rate(lambda T_world_body: camera.render(T_world_body, T_wp, rng), poses)


METRICS = {
    "panel_fps": panel_fps,
    "panel_fps_no_hint": panel_fps_no_hint,
    "front_render_fps": front_render_fps,
}
