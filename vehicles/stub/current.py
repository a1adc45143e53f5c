"""Water currents in the stub's tank: a constant current and the paper's current-making thruster.

**Constant current.** A velocity of the water in NED (m/s), the same everywhere; the dynamics apply damping
to the vehicle's velocity relative to it (``vehicles/stub/dynamics.py``), so an idle vehicle drifts with it.

**The tank thruster.** In the paper's tank tests (Palomeras et al., IROS 2014, sec. VIII) "a Seaeye MCT1
thruster was used to generate currents in the water tank. The thruster was placed next to the intervention
panel and its setpoint was changed every 20 seconds to a random value between the 30% and 70% of its
maximum 14kg thrust". :class:`TankThruster` does that: every ``redraw_period_s`` a new thrust fraction is
drawn uniformly in ``setpoint_range`` from the run's Generator, and the thrust follows it through a
first-order lag.

The jet acts on the vehicle as a body force, not as a velocity field. Simplified model (this project's,
not a CFD result): the jet is a cone from a nozzle of radius ``nozzle_radius_m`` spreading at
``half_angle_rad``, so at a distance ``s`` along its axis its radius is ``R(s) = r0 + s tan(half_angle)``.
Its momentum flux (the thrust ``T``) is spread over that section with a Gaussian profile, so the momentum
flux density at an off-axis distance ``rho`` is ``T 2 / (pi R^2) exp(-2 rho^2 / R^2)``; it further decays
as ``exp(-s / decay_length_m)`` (entrainment, losses and the confined tank), and vanishes behind the nozzle
or beyond ``max_range_m``. A vehicle at the centre of mass position ``p`` intercepts that density over its
projected area (``vehicle_projected_area_m2`` along body x, y, z, weighted by the jet direction in the
body), times a drag coefficient, capped at ``T``::

    F = min(T, Cd A(d_body) T 2 / (pi R(s)^2) exp(-2 rho^2 / R(s)^2) exp(-s / L)) d

along the jet direction ``d``. The force is applied at the centre of mass (no yaw moment) and is evaluated
at that one point, so a vehicle partly in the jet feels it all or nothing of its gradient. The water
itself does not move with the jet (no velocity field, no recirculation).

Where the thruster stands (``vehicles/config/tank.yaml``) is given in the panel frame P at the start of the
run; it does not follow the panel if a ``panel_moved`` fault moves it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from iauv.geometry import Array
from iauv.vehicles.stub.config import TankThrusterConfig


def jet_force_ned(cfg: TankThrusterConfig, origin_ned_m: ArrayLike, yaw_rad: float, thrust_n: float,
                  position_ned_m: ArrayLike, vehicle_yaw_rad: float) -> tuple[float, float, float]:
    """The jet's force (NED, N) on a vehicle at ``position_ned_m`` heading ``vehicle_yaw_rad``, for a
    thruster at ``origin_ned_m`` blowing horizontally towards ``yaw_rad`` with thrust ``thrust_n``."""
    jet = _Jet(cfg, [float(v) for v in origin_ned_m], yaw_rad)
    p = [float(v) for v in position_ned_m]
    return jet.force(thrust_n, p[0], p[1], p[2], vehicle_yaw_rad)


class _Jet:
    """The jet's geometry and constants as plain floats (the world's hot path)."""

    __slots__ = ("ox", "oy", "oz", "dx", "dy", "r0", "tan_half", "range_m", "decay_m", "cd2_pi", "ax", "ay")

    def __init__(self, cfg: TankThrusterConfig, origin: list[float], yaw_rad: float) -> None:
        self.ox, self.oy, self.oz = origin
        self.dx, self.dy = math.cos(yaw_rad), math.sin(yaw_rad)
        self.r0 = float(cfg.nozzle_radius_m)
        self.tan_half = math.tan(cfg.half_angle_rad)
        self.range_m = float(cfg.max_range_m)
        self.decay_m = float(cfg.decay_length_m)
        self.cd2_pi = 2.0 * float(cfg.drag_coefficient) / math.pi
        self.ax = float(cfg.vehicle_projected_area_m2[0])
        self.ay = float(cfg.vehicle_projected_area_m2[1])

    def force(self, thrust_n: float, px: float, py: float, pz: float,
              vehicle_yaw_rad: float) -> tuple[float, float, float]:
        dx, dy = self.dx, self.dy
        rx = px - self.ox
        ry = py - self.oy
        rz = pz - self.oz
        s = rx * dx + ry * dy
        if s <= 0.0 or s > self.range_m or thrust_n <= 0.0:
            return (0.0, 0.0, 0.0)
        ex = rx - s * dx
        ey = ry - s * dy
        rho2 = ex * ex + ey * ey + rz * rz
        R = self.r0 + s * self.tan_half
        R2 = R * R
        if rho2 > 9.0 * R2:   # beyond three jet radii the Gaussian is below 1e-7 of its peak
            return (0.0, 0.0, 0.0)
        # Projected area the jet sees: the jet direction in the body frame weights the per-axis areas.
        c = math.cos(vehicle_yaw_rad)
        sn = math.sin(vehicle_yaw_rad)
        area = self.ax * abs(c * dx + sn * dy) + self.ay * abs(-sn * dx + c * dy)
        f = area * thrust_n * self.cd2_pi / R2 * math.exp(-2.0 * rho2 / R2 - s / self.decay_m)
        if f > thrust_n:
            f = thrust_n
        return (f * dx, f * dy, 0.0)


class TankThruster:
    """The current-making thruster beside the panel. ``update(t_s, dt_s)`` advances its setpoint;
    ``force_body(eta)`` is its force on the vehicle in the body frame ``[X, Y, Z]``."""

    def __init__(self, cfg: TankThrusterConfig, T_world_panel: ArrayLike, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self._rng = rng
        T = np.asarray(T_world_panel, dtype=float)
        origin = T[:3, :3] @ np.asarray(cfg.position_in_panel_m, dtype=float) + T[:3, 3]
        self.origin_ned_m: Array = origin
        panel_yaw = math.atan2(T[1, 0], T[0, 0])
        self.yaw_rad = panel_yaw + cfg.yaw_in_panel_rad
        self._jet = _Jet(cfg, [float(v) for v in origin], self.yaw_rad)
        self._max_thrust_n = float(cfg.max_thrust_n)
        self.enabled = cfg.enabled
        self._alpha_dt = -1.0
        self._alpha = 1.0
        self._next_draw_s = 0.0
        self.target_setpoint = 0.0
        self.setpoint = 0.0
        self._draw(0.0)
        self.setpoint = self.target_setpoint   # already running at the start of the run

    def _draw(self, t_s: float) -> None:
        lo, hi = self.cfg.setpoint_range
        self.target_setpoint = float(self._rng.uniform(lo, hi))
        self._next_draw_s = t_s + self.cfg.redraw_period_s

    def update(self, t_s: float, dt_s: float) -> None:
        """Redraw the setpoint when its period is up and let the thrust follow it."""
        if t_s >= self._next_draw_s - 1e-9:
            self._draw(self._next_draw_s)
        if dt_s != self._alpha_dt:
            tc = self.cfg.time_constant_s
            self._alpha = 1.0 if tc <= 0.0 else 1.0 - math.exp(-dt_s / tc)
            self._alpha_dt = dt_s
        self.setpoint += (self.target_setpoint - self.setpoint) * self._alpha

    @property
    def thrust_n(self) -> float:
        return self.setpoint * self._max_thrust_n if self.enabled else 0.0

    def force_ned(self, position_ned_m: ArrayLike, vehicle_yaw_rad: float) -> tuple[float, float, float]:
        """The jet's force (NED) on a vehicle at ``position_ned_m`` heading ``vehicle_yaw_rad``."""
        if not self.enabled:
            return (0.0, 0.0, 0.0)
        p = position_ned_m
        return self._jet.force(self.setpoint * self._max_thrust_n, float(p[0]), float(p[1]), float(p[2]),
                               float(vehicle_yaw_rad))

    def force_body(self, eta: ArrayLike) -> tuple[float, float, float]:
        """The jet's force on a vehicle with pose ``eta`` (roll = pitch = 0), in the body frame."""
        fn, fe, fd = self.force_ned(eta, float(eta[5]))
        c = math.cos(float(eta[5]))
        s = math.sin(float(eta[5]))
        return (c * fn + s * fe, -s * fn + c * fe, fd)
