"""The docked-state estimate: whether the probes are seated in the panel's funnels, from what the vehicle
senses and commands, not from contact truth.

The panel has no latch and the Girona 500 no contact switch on its probes (paper sec. IV: the vehicle
pushes at 35 N to stay docked). A vehicle that keeps pushing forward at the commanded force and yet does
not move, with its estimated position relative to the mapped panel where the probes are deep inside the
funnels, can only be seated. :class:`DockedEstimator` says **docked** once all of these hold together for
``hold_s``:

- a forward wrench request of at least ``min_push_force_n`` is active (the stack knows what it commands);
- the filter's forward speed ``|u|`` is at most ``max_forward_speed_mps`` (the DVL sees the vehicle still);
- the vehicle's body origin, expressed in the mapped panel's frame P (the EKF-SLAM's landmark, eq. 1),
  is at most ``seat_depth_tolerance_m`` short of the docked position along P x (``docked_x_m`` of
  ``layout.yaml``: the probe tips on the seats) and within the funnels' mouth radius laterally
  (``funnels.mouth_radius_m`` of ``panel.yaml``, the capture of the cones);
- the vehicle's pitch (the AHRS's) is within ``max_pitch_error_rad`` of the mapped panel's: the probes
  are seated only when the vehicle meets the panel square, and a push above the thrust line pitches a
  vehicle that is free in pitch bow up about its lower probes, the top probe short of its seat.

Once docked, it says **undocked** as soon as the estimated position leaves that region (the vehicle backs
away or is pushed out); a pause in the push alone does not unseat the probes. While it says docked, the
navigation runs in its docked mode (:mod:`iauv.stack.navigation`): the position is anchored where the
vehicle is held, so the DVL's offset does not carry the estimate out of the region, while motion
the DVL sees (a push-out, backing away) moves the estimate as before.

Before the panel is mapped (a vehicle that starts in the dock: its front camera is too close to see the
panel) the position test is not possible: the push and the stillness alone decide, and once docked the
vehicle is undocked when its estimated position has moved more than ``seat_depth_tolerance_m`` from where
it docked. In a mission the panel is always mapped before a push (``home`` needs the map).
Parameters: ``docked`` in ``stack/stack.yaml``, each with its reasoning.

    estimator = DockedEstimator(config.docked, layout, panel)
    docked = estimator.update(t_s, ekf.x[:, 0], ekf.mapped, push_force_n=35.0, pitch_rad=0.0)
"""

from __future__ import annotations

import math

import numpy as np

from iauv.geometry import Array
from iauv.vehicles.layout import LayoutConfig, PanelConfig, Positive, Strict


class DockedConfig(Strict):
    """The ``docked`` section of ``stack/stack.yaml``."""

    min_push_force_n: Positive
    max_forward_speed_mps: Positive
    seat_depth_tolerance_m: Positive
    max_pitch_error_rad: Positive
    hold_s: Positive


class DockedEstimator:
    """Estimates the docked state (see the module docstring)."""

    def __init__(self, config: DockedConfig, layout: LayoutConfig, panel: PanelConfig) -> None:
        self.cfg = config
        self.docked_x_m = float(layout.docked_x_m)
        self.capture_radius_m = float(panel.funnels.mouth_radius_m)
        # Where the body origin sits laterally in P when the probes are on the funnels' axes (the mean
        # offset between the funnel centres and the probe tips; zero for the bundled layout).
        centres = np.asarray(panel.funnels.centres_yz_m, dtype=float)
        tips = np.asarray(layout.probes_tip_m, dtype=float)[:, 1:3]
        self.docked_yz_m = (centres - tips).mean(axis=0)
        self.docked = False
        self._since_s: float | None = None
        self._docked_at_m: np.ndarray | None = None      # the estimated position when it docked

    def in_capture(self, state: Array) -> bool:
        """Whether the filter's state (eq. 1: position, body velocity, the mapped panel's position and
        attitude) puts the probes deep in the funnels, relative to the mapped panel."""
        yaw = float(state[11])
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy, dz = float(state[0] - state[6]), float(state[1] - state[7]), float(state[2] - state[8])
        x_P, y_P, z_P = c * dx + s * dy, -s * dx + c * dy, dz
        lateral = math.hypot(y_P - self.docked_yz_m[0], z_P - self.docked_yz_m[1])
        return x_P >= self.docked_x_m - self.cfg.seat_depth_tolerance_m and lateral <= self.capture_radius_m

    def update(self, t_s: float, state: Array, mapped: bool, push_force_n: float, pitch_rad: float) -> bool:
        """The docked state at ``t_s`` from the filter's state vector ``state`` (12,), whether the panel is
        ``mapped``, the forward force commanded now and the vehicle's pitch ``pitch_rad`` (the AHRS's)."""
        pushing = push_force_n >= self.cfg.min_push_force_n
        if not self.docked and not pushing:           # the usual case: not docking at all
            self._since_s = None
            return False
        inside = self.in_capture(state) if mapped else True
        if self.docked:
            if mapped:
                left = not inside
            else:
                moved_m = float(np.linalg.norm(state[0:3] - self._docked_at_m)) \
                    if self._docked_at_m is not None else 0.0
                left = moved_m > self.cfg.seat_depth_tolerance_m
            if left:
                self.docked = False
                self._since_s = None
                self._docked_at_m = None
            return self.docked
        still = abs(float(state[3])) <= self.cfg.max_forward_speed_mps
        square = abs(pitch_rad - (float(state[10]) if mapped else 0.0)) <= self.cfg.max_pitch_error_rad
        if inside and still and square:
            if self._since_s is None:
                self._since_s = t_s
            if t_s - self._since_s >= self.cfg.hold_s - 1e-9:
                self.docked = True
                self._docked_at_m = np.array(state[0:3], dtype=float)
        else:
            self._since_s = None
        return self.docked
