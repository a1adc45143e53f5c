"""Thruster allocation: a body wrench ``[X, Y, Z, K, M, N]`` -> one setpoint per thruster in [-1, 1].

The last stage of the cascade of Fig. 3. With the thruster allocation matrix ``B`` (6 x n, from
:meth:`iauv.vehicles.params.VehicleParams.thruster_allocation_matrix`, wrench = B @ f for thrusts f in N):

1. thrusts ``f = pinv(B) @ tau``, the least-squares (minimum-norm) solution; a wrench in the range of
   ``B`` is reproduced exactly;
2. saturation: if any ``|f_i|`` exceeds its thruster's maximum, the whole vector is scaled by the largest
   factor that brings every thruster within its limit, so the wrench keeps its direction and only its
   magnitude shrinks;
3. each thrust is turned into a setpoint by inverting the thruster model ``f = f_max * u * |u|``:
   ``u = sign(f) * sqrt(|f| / f_max)``.

Simplifications: the thruster model is the static quadratic map of ``docs/parameters.md``, "Vehicle dynamics
and thrusters" (no dependence on the vehicle's speed through the water, no dead band); the first-order lag of
the thrusters is left to the plant.
On the Girona 500 the sway thruster sits 2 cm below the centre, so a sway force comes with a small roll
moment (0.02 N m per N); a wrench asking for sway with exactly zero roll moment is not in the range of
``B`` and the least-squares solution gives up 0.04 % of the sway force for it.

>>> from iauv.vehicles.params import load_vehicle_params
>>> alloc = ThrusterAllocator(load_vehicle_params())
>>> u = alloc.allocate([70.0, 0.0, 0.0, 0.0, 0.0, 0.0])
>>> [round(float(v), 3) for v in u[:2]]    # two surge thrusters share 70 N: 35 N = 140 N * 0.5**2
[0.5, 0.5]
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from iauv.geometry import Array
from iauv.vehicles.params import VehicleParams


def thrust_to_setpoint(thrust_n: ArrayLike, max_thrust_n: ArrayLike) -> Array:
    """Invert ``f = f_max * u * |u|``; thrusts beyond ``f_max`` give |u| > 1 (not clipped here)."""
    f = np.asarray(thrust_n, dtype=float)
    return np.sign(f) * np.sqrt(np.abs(f) / np.asarray(max_thrust_n, dtype=float))


def setpoint_to_thrust(setpoints: ArrayLike, max_thrust_n: ArrayLike) -> Array:
    """The static thruster model ``f = f_max * u * |u|``."""
    u = np.asarray(setpoints, dtype=float)
    return np.asarray(max_thrust_n, dtype=float) * u * np.abs(u)


class ThrusterAllocator:
    """Wrench-to-setpoint allocation for one vehicle. ``last_scale`` is the factor (<= 1) the last
    saturation applied; 1 means no thruster saturated."""

    def __init__(self, params: VehicleParams) -> None:
        self.B = params.thruster_allocation_matrix()
        self.B_pinv = np.linalg.pinv(self.B)
        self.max_thrust_n = np.array([t.max_thrust_n for t in params.thrusters], dtype=float)
        self.n_thrusters = self.B.shape[1]
        self.last_scale = 1.0
        # The same on Python floats for the per-update path (a handful of products: cheaper than numpy
        # calls): the non-zero entries of each row of pinv(B), and the limits.
        self._pinv_rows = [tuple((j, float(c)) for j, c in enumerate(row) if c != 0.0) for row in self.B_pinv]
        self._max = self.max_thrust_n.tolist()

    def _thrusts(self, wrench_n: ArrayLike) -> list[float]:
        tau = wrench_n if type(wrench_n) is list else np.asarray(wrench_n, dtype=float).reshape(6).tolist()
        f = []
        ratio = 0.0
        for row, limit in zip(self._pinv_rows, self._max, strict=True):
            fi = 0.0
            for j, c in row:
                fi += c * tau[j]
            f.append(fi)
            ratio = max(ratio, abs(fi) / limit)
        # A thruster exactly at its limit (up to rounding) is feasible, not saturated.
        self.last_scale = 1.0 / ratio if ratio > 1.0 + 1e-9 else 1.0
        if self.last_scale != 1.0:
            f = [fi * self.last_scale for fi in f]
        return f

    def thrusts(self, wrench_n: ArrayLike) -> Array:
        """Thrust per thruster (N) after saturation by scaling."""
        return np.array(self._thrusts(wrench_n))

    def allocate(self, wrench_n: ArrayLike) -> Array:
        """Setpoints in [-1, 1] that produce ``wrench_n`` (or, if infeasible, the largest wrench in its
        direction that the thrusters can give)."""
        u = []
        for fi, limit in zip(self._thrusts(wrench_n), self._max, strict=True):
            ui = math.copysign(math.sqrt(abs(fi) / limit), fi)    # thrust_to_setpoint
            u.append(1.0 if ui > 1.0 else (-1.0 if ui < -1.0 else ui))   # only rounding passes |u| = 1
        return np.array(u)

    def wrench(self, setpoints: ArrayLike) -> Array:
        """The body wrench the setpoints produce in steady state (forward model, for checks)."""
        return self.B @ setpoint_to_thrust(setpoints, self.max_thrust_n)
