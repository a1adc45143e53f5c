"""The navigation service's docked navigation mode (stack/navigation.py): while docked, each DVL reading is
followed by a position anchor at where the vehicle was held; one reading above ``still_speed_mps`` keeps
the anchor; two in a row are motion and drop it. The readings come from a list standing in for the
devices' queues (the service reads nothing else from them); the filter is the real EKF-SLAM."""

from __future__ import annotations

import numpy as np

from iauv.estimators.config import load_ekf_config
from iauv.stack.config import load_stack_config
from iauv.stack.navigation import NavigationService
from iauv.vehicles.hal import AhrsReading, DvlReading

CFG = load_stack_config().docked_navigation


class Readings:
    """The navigation readings of one batch, as the raw devices hand them over."""

    def __init__(self) -> None:
        self.ahrs: list[AhrsReading] = []
        self.dvl: list[DvlReading] = []
        self.taken = 0

    def add(self, t_s: float, velocity_mps) -> None:
        self.ahrs.append(AhrsReading(t_s, np.zeros(3), np.zeros(3), 0.001))
        self.dvl.append(DvlReading(t_s, np.asarray(velocity_mps, dtype=float), 0.003))
        self.taken += 2

    def readings_taken(self) -> int:
        return self.taken

    def read_ahrs(self):
        out, self.ahrs = self.ahrs, []
        return out

    def read_dvl(self):
        out, self.dvl = self.dvl, []
        return out

    def read_depth(self):
        return []

    def read_gps(self):
        return []


def _service(docked: bool) -> tuple[NavigationService, Readings]:
    nav = NavigationService(load_ekf_config(), np.eye(4), initial_position_m=[0.0, 0.0, 3.0],
                            initial_std_m=0.1, docked_navigation=CFG)
    nav.set_docked(docked)
    return nav, Readings()


def _feed(nav: NavigationService, devices: Readings, t_s: float, velocity_mps) -> None:
    devices.add(t_s, velocity_mps)
    nav.feed(devices)


def test_docked_a_still_vehicle_is_anchored_where_dead_reckoning_drifts():
    offset = [0.001, -0.001, 0.0005]                 # the DVL's per-run offset about a still vehicle
    nav, devices = _service(docked=True)
    for k in range(1, 301):                          # a minute at 5 Hz
        _feed(nav, devices, 0.2 * k, offset)
    assert nav.anchor_updates == 300
    assert np.linalg.norm(nav.state()[0:2]) < 0.005  # not the 8 cm the offset integrates to
    free, devices = _service(docked=False)
    for k in range(1, 301):
        _feed(free, devices, 0.2 * k, offset)
    assert free.anchor_updates == 0
    assert np.linalg.norm(free.state()[0:2]) > 0.05


def test_one_fast_reading_keeps_the_anchor_and_two_in_a_row_are_motion():
    nav, devices = _service(docked=True)
    for k in range(1, 11):
        _feed(nav, devices, 0.2 * k, [0.0, 0.0, 0.0])
    spike = CFG.still_speed_mps * 1.5
    _feed(nav, devices, 2.2, [spike, 0.0, 0.0])      # one reading: the DVL's noise, still anchored
    _feed(nav, devices, 2.4, [0.0, 0.0, 0.0])
    assert nav.anchor_updates == 12
    assert abs(nav.state()[0]) < 0.005                # pulled back towards the anchor
    for t_s in (2.6, 2.8, 3.0, 3.2):                 # pushed out: the DVL sees 0.2 m/s backwards
        _feed(nav, devices, t_s, [-0.2, 0.0, 0.0])
    assert nav.anchor_updates == 13                  # the first of them still anchored, then none
    assert nav.state()[3] < -0.15
    assert nav.state()[0] < -0.05                    # the estimate follows the motion
