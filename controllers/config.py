"""Configuration of the vehicle controllers (``controllers/gains.yaml``).

Every gain, limit and approach-law parameter the controllers use is read from that file through the
pydantic models below; a malformed file raises :class:`iauv.errors.ConfigError` with file, line and column.

>>> gains = load_gains()
>>> float(gains.max_velocity.as_body_vector()[0]), gains.approach.angle_error_rad
(0.5, 0.3)

Units: pose-loop gains map an error in metres (or radians) to a velocity setpoint in m/s (or rad/s),
so ``kp`` is in 1/s, ``ki`` in 1/s^2 and ``kd`` is dimensionless. Velocity-loop gains map a velocity error
to a force in newtons (or a moment in N m): ``kp`` in N s/m, ``ki`` in N/m, ``kd`` in N s^2/m.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
from pydantic import Field

from iauv.geometry import Array
from iauv.vehicles.layout import Positive, Strict
from iauv.yamlsrc import config_loader

DEFAULT_GAINS_PATH = Path(__file__).parent / "gains.yaml"

NonNeg = Annotated[float, Field(ge=0)]


class PidGains(Strict):
    """Gains of one PID loop. ``integral_limit`` bounds the integral term's contribution to the output
    (in output units); None means it is bounded only by the output limit."""

    kp: NonNeg
    ki: NonNeg = 0.0
    kd: NonNeg = 0.0
    integral_limit: Positive | None = None


class PoseGains(Strict):
    """Pose loop, world axes: x, y, z (NED, m) and yaw (rad) -> velocity setpoints."""

    x: PidGains
    y: PidGains
    z: PidGains
    yaw: PidGains

    def by_dof(self) -> dict[int, PidGains]:
        return {0: self.x, 1: self.y, 2: self.z, 5: self.yaw}


class VelocityGains(Strict):
    """Velocity loop, body axes: u, v, w (m/s) and r (rad/s) -> force / moment."""

    u: PidGains
    v: PidGains
    w: PidGains
    r: PidGains

    def by_dof(self) -> dict[int, PidGains]:
        return {0: self.u, 1: self.v, 2: self.w, 5: self.r}


class PitchHold(Strict):
    """The pitch hold, body pitch (rad) -> pitch moment (N m) on the heave pair: ``kp`` in N m/rad, ``ki`` in
    N m/(rad s), ``kd`` in N m s/rad (on the measured pitch rate)."""

    pitch: PidGains


class VelocityLimits(Strict):
    """Largest twist setpoint the cascade commands on each controlled body axis."""

    u_mps: Positive
    v_mps: Positive
    w_mps: Positive
    r_radps: Positive

    def as_body_vector(self) -> Array:
        """[u, v, w, p, q, r] limits; roll and pitch are passive, their limits are 0."""
        return np.array([self.u_mps, self.v_mps, self.w_mps, 0.0, 0.0, self.r_radps])


class WrenchLimits(Strict):
    """Largest force / moment the cascade commands on each controlled body axis."""

    x_n: Positive
    y_n: Positive
    z_n: Positive
    m_nm: Positive      # pitch: a requested moment or the pitch hold's (roll is not controlled)
    n_nm: Positive

    def as_body_vector(self) -> Array:
        """[X, Y, Z, K, M, N] limits; roll is passive, its limit is 0."""
        return np.array([self.x_n, self.y_n, self.z_n, 0.0, self.m_nm, self.n_nm])


class ApproachParams(Strict):
    """Parameters of the approach laws, eqs. (5)-(6), and the approach-waypoint tolerance."""

    angle_error_rad: Positive
    approach_factor: Positive
    max_surge_mps: Positive
    waypoint_tolerance_m: Positive


class ControllerGains(Strict):
    control_period_s: Positive
    max_update_interval_s: Positive
    request_expiry_s: Positive
    max_request_age_s: Positive
    pose_conflict_tolerance: NonNeg
    twist_reference_time_constant_s: Positive
    pose: PoseGains
    velocity: VelocityGains
    pitch_hold: PitchHold
    max_velocity: VelocityLimits
    max_wrench: WrenchLimits
    approach: ApproachParams


load_gains = config_loader(ControllerGains, DEFAULT_GAINS_PATH)
