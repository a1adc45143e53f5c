"""The stack's docked-state estimate (stack/docking.py) on its own: pushing, still, deep in the mapped
funnels and square to the panel in pitch, for ``hold_s``."""

from __future__ import annotations

import numpy as np
import pytest

from iauv.stack.config import load_stack_config
from iauv.stack.docking import DockedEstimator
from iauv.vehicles.layout import load_layout, load_panel

PANEL_M = np.array([6.0, 0.0, 3.0])


@pytest.fixture
def estimator() -> DockedEstimator:
    return DockedEstimator(load_stack_config().docked, load_layout(), load_panel())


def docked_state(panel_pitch_rad: float = 0.0) -> np.ndarray:
    """The filter's state (eq. 1) of a vehicle at the docked position of a panel mapped at PANEL_M, yaw 0."""
    state = np.zeros(12)
    state[0:3] = PANEL_M + [load_layout().docked_x_m, 0.0, 0.0]
    state[6:9] = PANEL_M
    state[10] = panel_pitch_rad
    return state


def run(estimator: DockedEstimator, state: np.ndarray, pitch_rad: float, seconds: float = 2.0) -> bool:
    docked = False
    for k in range(round(seconds / 0.1) + 1):
        docked = estimator.update(k * 0.1, state, True, push_force_n=35.0, pitch_rad=pitch_rad)
    return docked


def test_a_still_pushing_vehicle_deep_in_the_funnels_and_level_is_docked(estimator):
    assert run(estimator, docked_state(), pitch_rad=0.001)


def test_a_vehicle_pitched_about_its_lower_probes_is_not_docked(estimator):
    """Bow up 2 deg (a push above the thrust line with pitch free): the top probe, 0.25 m above the lower
    pair, is about 9 mm off its seat, whatever the position says."""
    limit = load_stack_config().docked.max_pitch_error_rad
    assert not run(estimator, docked_state(), pitch_rad=np.radians(2.0))
    assert not run(estimator, docked_state(), pitch_rad=-1.5 * limit)


def test_the_pitch_is_judged_against_the_mapped_panel_s(estimator):
    assert run(estimator, docked_state(panel_pitch_rad=0.03), pitch_rad=0.03)
    other = DockedEstimator(load_stack_config().docked, load_layout(), load_panel())
    assert not run(other, docked_state(panel_pitch_rad=0.03), pitch_rad=0.0)


def test_once_docked_a_pitch_alone_does_not_undock(estimator):
    assert run(estimator, docked_state(), pitch_rad=0.0)
    assert run(estimator, docked_state(), pitch_rad=0.05, seconds=1.0)
