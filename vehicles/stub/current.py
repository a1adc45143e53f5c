"""Water currents in the stub's tank: a constant current and the paper's current-making thruster.

**Constant current.** A velocity of the water in NED (m/s), the same everywhere; the dynamics apply damping
to the vehicle's velocity relative to it (``vehicles/stub/dynamics.py``), so an idle vehicle drifts with it.

**The tank thruster.** In the paper's tank tests (Palomeras et al., IROS 2014, sec. VIII) "a Seaeye MCT1
thruster was used to generate currents in the water tank. The thruster was placed next to the intervention
panel and its setpoint was changed every 20 seconds to a random value between the 30% and 70% of its
maximum 14kg thrust". :class:`TankThruster` does that: every ``redraw_period_s`` a new thrust fraction is
drawn uniformly in ``setpoint_range`` from the run's Generator, and the thrust follows it through a
first-order lag.

**The jet.** The thruster makes a turbulent round jet, modelled by its self-similar form (Pope, *Turbulent
Flows*, 2000, sec. 5.1; Hussein, Capp & George, J. Fluid Mech. 258, 1994). The mean velocity at a distance
``s`` along the axis and ``rho`` off it is::

    U(s, rho) = U_c(s) exp(-ln 2 rho^2 / r_h(s)^2),    r_h(s) = S (s + s_0)

with the spreading rate ``S`` (the half-velocity radius grows by S per metre; Pope: 0.094) and the virtual
origin ``s_0 = r_0 / S`` that makes the half-width equal the nozzle radius ``r_0`` at the nozzle. The
centreline velocity follows from the conservation of the jet's momentum flux, which is the thrust ``T``::

    T = rho_w int U^2 dA = rho_w U_c^2 pi r_h^2 / (2 ln 2)  =>  U_c(s) = sqrt(2 ln 2 T / (pi rho_w)) / r_h(s)

so ``U_c`` decays as ``1 / s`` (Pope's ``U_c / U_j = B d / (s - s_0)`` with ``B = 1 / (S sqrt(pi / (2 ln 2)))
= 5.0`` for S = 0.094, against a measured 5.8: the Gaussian profile holds a little more momentum than the
measured one). Nothing decays otherwise: the water of the tank is entrained, not lost.

**Turbulence.** On top of the mean, each horizontal component carries a fluctuation of ``intensity`` times
the local mean velocity (Pope fig. 5.8, Hussein et al.: rms axial fluctuation about 0.25 of the centreline
velocity, lateral about 0.2), a first-order Gauss-Markov process of time constant ``r_h(s) / U_c(s)`` (the
turnover time of the jet's largest eddies), drawn from a stream spawned from the jet's Generator.

**The force.** The jet is a velocity of the water: the vehicle's dynamics apply their damping (``D(nu_r)
nu_r`` with ``nu_r = nu - nu_c``, ``vehicles/stub/dynamics.py``) to the velocity relative to it, so the drag
coefficients and areas are those of the vehicle's quadratic damping, 148 kg/m in surge, sway and heave
(``girona500.yaml``, from the UWSim model of the Girona 500; ``0.5 rho_w C_d A = 148 kg/m`` is C_d A =
0.30 m^2). The jet's velocity is averaged over three points of the hull (bow, centre and stern,
``hull_half_length_m`` apart along the body x axis), so the 1.5 m vehicle does not feel the jet's full
centreline peak when only its bow is in it.

Simplifications: the jet is free (no wall, floor or surface effects), it ends at ``max_range_m`` (the far
wall of the tank) and the tank does not recirculate; the self-similar form is used from the nozzle on
(the near field of a real jet, the first ~6 diameters, has a potential core instead); the hull sees a
three-point average, not an integral, and no yaw moment from the jet; the turbulence is one process per
component for the whole vehicle (no spatial structure).

Where the thruster stands (``vehicles/config/tank.yaml``) is given in the panel frame P at the start of the
run; it does not follow the panel if a ``panel_moved`` fault moves it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from iauv.geometry import Array
from iauv.vehicles.stub.config import TankThrusterConfig

WATER_DENSITY_KG_M3 = 1000.0          # fresh water of the tank


def jet_velocity_ned(cfg: TankThrusterConfig, origin_ned_m: ArrayLike, yaw_rad: float, thrust_n: float,
                     position_ned_m: ArrayLike) -> tuple[float, float, float]:
    """The jet's mean water velocity (NED, m/s) at ``position_ned_m`` for a thruster at ``origin_ned_m``
    blowing horizontally towards ``yaw_rad`` with thrust ``thrust_n``."""
    jet = _Jet(cfg, [float(v) for v in origin_ned_m], yaw_rad)
    p = [float(v) for v in position_ned_m]
    u, tau = jet.speed(thrust_n, p[0], p[1], p[2])
    return (u * jet.dx, u * jet.dy, 0.0)


class _Jet:
    """The jet's geometry and constants as plain floats (the world's hot path)."""

    __slots__ = ("ox", "oy", "oz", "dx", "dy", "spread", "s0", "range_m", "k_momentum")

    def __init__(self, cfg: TankThrusterConfig, origin: list[float], yaw_rad: float) -> None:
        self.ox, self.oy, self.oz = origin
        self.dx, self.dy = math.cos(yaw_rad), math.sin(yaw_rad)
        self.spread = float(cfg.spreading_rate)
        self.s0 = float(cfg.nozzle_radius_m) / self.spread
        self.range_m = float(cfg.max_range_m)
        # U_c r_h = sqrt(2 ln 2 T / (pi rho)) = k_momentum sqrt(T)
        self.k_momentum = math.sqrt(2.0 * math.log(2.0) / (math.pi * WATER_DENSITY_KG_M3))

    def speed(self, thrust_n: float, px: float, py: float, pz: float) -> tuple[float, float]:
        """Mean speed along the jet at a point (m/s) and the local eddy time scale (s; 0 outside)."""
        rx = px - self.ox
        ry = py - self.oy
        s = rx * self.dx + ry * self.dy
        if s <= 0.0 or s > self.range_m or thrust_n <= 0.0:
            return 0.0, 0.0
        ex = rx - s * self.dx
        ey = ry - s * self.dy
        rz = pz - self.oz
        rho2 = ex * ex + ey * ey + rz * rz
        rh = self.spread * (s + self.s0)
        q = rho2 / (rh * rh)
        if q > 25.0:               # beyond 5 half-widths the profile is below 3e-8 of its peak
            return 0.0, 0.0
        uc = self.k_momentum * math.sqrt(thrust_n) / rh
        return uc * math.exp(-_LN2 * q), rh / uc


_LN2 = math.log(2.0)


class TankThruster:
    """The current-making thruster beside the panel. ``update(t_s, dt_s)`` advances its setpoint;
    ``water_velocity_ned(eta, dt_s)`` is the water velocity its jet gives the hull at pose ``eta``."""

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
        # Turbulence: its own stream, spawned from the jet's (whose setpoint draws it leaves unchanged).
        self._rng_turbulence = rng.spawn(1)[0]
        self._intensity_axial = float(cfg.turbulence_intensity[0])
        self._intensity_lateral = float(cfg.turbulence_intensity[1])
        self._turbulence_on = self._intensity_axial > 0.0 or self._intensity_lateral > 0.0
        self._half_length = float(cfg.hull_half_length_m)
        self._xi_axial = float(self._rng_turbulence.standard_normal())
        self._xi_lateral = float(self._rng_turbulence.standard_normal())
        self._last_tau = 1.0
        self._normals: list[float] = []
        self._next = 0
        self.force_centre_x_m = 0.0    # where along the hull (body x) the jet's force acts, last step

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

    def mean_velocity_ned(self, position_ned_m: ArrayLike) -> tuple[float, float, float]:
        """The jet's mean water velocity (NED, m/s) at a point (no turbulence, no hull averaging)."""
        if not self.enabled:
            return (0.0, 0.0, 0.0)
        p = position_ned_m
        u, _ = self._jet.speed(self.thrust_n, float(p[0]), float(p[1]), float(p[2]))
        return (u * self._jet.dx, u * self._jet.dy, 0.0)

    def water_velocity_ned(self, eta: ArrayLike, dt_s: float) -> tuple[float, float, float]:
        """The water velocity (NED, m/s) the hull at pose ``eta`` feels over the next ``dt_s``: the mean jet
        averaged over bow, centre and stern, plus the turbulence (advanced by ``dt_s``)."""
        if not self.enabled:
            return (0.0, 0.0, 0.0)
        jet = self._jet
        thrust = self.setpoint * self._max_thrust_n
        x, y, z, psi = float(eta[0]), float(eta[1]), float(eta[2]), float(eta[5])
        h = self._half_length
        cx, cy = h * math.cos(psi), h * math.sin(psi)
        u0, tau = jet.speed(thrust, x, y, z)
        u_bow, _ = jet.speed(thrust, x + cx, y + cy, z)
        u_stern, _ = jet.speed(thrust, x - cx, y - cy, z)
        u = (u0 + u_bow + u_stern) / 3.0
        if u <= 0.0:
            self.force_centre_x_m = 0.0
            return (0.0, 0.0, 0.0)
        self.force_centre_x_m = h * (u_bow - u_stern) / (3.0 * u)
        # Gauss-Markov turbulence, unit variance per component, scaled by the local mean velocity.
        if self._turbulence_on:
            if tau <= 0.0:
                tau = self._last_tau
            self._last_tau = tau
            a = math.exp(-dt_s / tau)
            b = math.sqrt(1.0 - a * a)
            n0, n1 = self._turbulence_normals()
            self._xi_axial = a * self._xi_axial + b * n0
            self._xi_lateral = a * self._xi_lateral + b * n1
            ua = u * (1.0 + self._intensity_axial * self._xi_axial)
            ul = u * self._intensity_lateral * self._xi_lateral
        else:
            ua, ul = u, 0.0
        dx, dy = jet.dx, jet.dy
        return (ua * dx - ul * dy, ua * dy + ul * dx, 0.0)

    def _turbulence_normals(self) -> tuple[float, float]:
        i = self._next
        if i + 2 > len(self._normals):
            self._normals = self._rng_turbulence.standard_normal(512).tolist()
            i = 0
        self._next = i + 2
        return self._normals[i], self._normals[i + 1]
