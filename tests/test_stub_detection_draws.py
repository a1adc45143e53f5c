"""The stub's detection sensor and frames that are not part of the run (an executive's warm-up frames over
ROS): taken inside ``StubDevices.detection_draws_undone`` they leave the run's detection noise as it was."""

from __future__ import annotations

import numpy as np

from iauv.vehicles.hal import DetectionKind
from iauv.vehicles.stub.devices import StubDevices
from iauv.vehicles.stub.dynamics import RigidBodyState

STEREO = [DetectionKind.VALVE, DetectionKind.CONNECTOR, DetectionKind.JAW_MARKER]


def facing_panel(seed: int) -> StubDevices:
    """Devices with the vehicle 2.5 m in front of the panel, facing it (the front camera sees it)."""
    return StubDevices(seed, start=RigidBodyState.at([3.5, 0.0, 3.0], 0.0))


def poses(detections):
    return [None if d is None else d.T_camera_object.copy() for d in detections]


def test_frames_taken_with_their_draws_undone_leave_the_next_frames_as_they_would_have_been():
    plain, warmed = facing_panel(7), facing_panel(7)
    with warmed.detection_draws_undone():
        assert warmed.read_detections("front", [DetectionKind.PANEL])[0] is not None   # drew from the noise
        warmed.read_detections("stereo", STEREO)
    for _ in range(3):
        for devices in (plain, warmed):
            devices.step()
        a = poses(plain.read_detections("front", [DetectionKind.PANEL]))
        b = poses(warmed.read_detections("front", [DetectionKind.PANEL]))
        assert len(a) == len(b) == 1 and np.array_equal(a[0], b[0])


def test_without_undoing_a_frame_shifts_the_noise_of_the_next():
    plain, shifted = facing_panel(7), facing_panel(7)
    shifted.read_detections("front", [DetectionKind.PANEL])
    a = poses(plain.read_detections("front", [DetectionKind.PANEL]))
    b = poses(shifted.read_detections("front", [DetectionKind.PANEL]))
    assert not np.array_equal(a[0], b[0])
