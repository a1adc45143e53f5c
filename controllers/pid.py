"""A small PID for one degree of freedom.

    u = ff + kp * e + I - kd * dy/dt,      I = ki * integral(e dt),      u clamped to [-limit, limit]

- **Derivative on measurement**: the derivative term uses the rate of the measurement ``y`` rather than of
  the error, so a step in the setpoint does not kick the output. The caller may hand in a measured rate
  (a velocity for a position loop), which is better than differencing a noisy signal; otherwise the PID
  differences successive measurements.
- **Anti-windup** by conditional integration: while the output is clamped, the integral only moves in the
  direction that brings the output back inside the limit. The integral term is also bounded on its own by
  ``integral_limit`` when one is given.
  When a later stage limits the output further (the cascade scales the velocity setpoints of several
  axes together), :meth:`PID.limit_output` tells the PID, which then undoes the last integration step if
  it pushed further into that limit.
- ``reset()`` forgets the integral and the previous measurement (used when a DoF changes mode or goes idle).

>>> pid = PID(kp=2.0, ki=1.0, output_limit=10.0)
>>> pid.update(error=1.0, measurement=0.0, dt_s=0.5)
2.5
"""

from __future__ import annotations

import math


class PID:
    """One PID loop; gains in output units per unit of error (``ki`` per second, ``kd`` times seconds)."""

    def __init__(self, kp: float, ki: float = 0.0, kd: float = 0.0, *, output_limit: float = math.inf,
                 integral_limit: float | None = None) -> None:
        if output_limit <= 0:
            raise ValueError(f"output_limit must be > 0, got {output_limit}")
        self.kp = float(kp)
        self.ki = float(ki)
        self.kd = float(kd)
        self.output_limit = float(output_limit)
        self.integral_limit = math.inf if integral_limit is None else float(integral_limit)
        self.integral = 0.0        # the integral term I, in output units
        self._integral_before = 0.0
        self._last_measurement: float | None = None
        self.last_output = 0.0
        self.saturated = False

    def reset(self) -> None:
        self.integral = 0.0
        self._integral_before = 0.0
        self._last_measurement = None
        self.last_output = 0.0
        self.saturated = False

    def update(self, error: float, measurement: float, dt_s: float, *, measurement_rate: float | None = None,
               feed_forward: float = 0.0) -> float:
        """One step. ``error`` = setpoint - measurement (already wrapped for angles); ``dt_s`` >= 0.

        With ``dt_s`` == 0 the integral is not advanced and, without ``measurement_rate``, the derivative
        term is left out.
        """
        if dt_s < 0:
            raise ValueError(f"dt_s must be >= 0, got {dt_s}")
        if measurement_rate is not None:
            rate = float(measurement_rate)
        elif self._last_measurement is not None and dt_s > 0:
            rate = (measurement - self._last_measurement) / dt_s
        else:
            rate = 0.0
        self._last_measurement = float(measurement)

        unclamped_wo_i = feed_forward + self.kp * error - self.kd * rate
        candidate = self.integral + self.ki * error * dt_s
        i_limit = self.integral_limit
        if candidate > i_limit:
            candidate = i_limit
        elif candidate < -i_limit:
            candidate = -i_limit
        total = unclamped_wo_i + candidate
        limit = self.output_limit
        if abs(total) > limit and abs(total) > abs(unclamped_wo_i + self.integral):
            # Clamped and the new integral would push further into saturation: hold it (anti-windup).
            candidate = self.integral
            total = unclamped_wo_i + candidate
        self._integral_before = self.integral
        self.integral = candidate
        out = limit if total > limit else (-limit if total < -limit else total)
        self.saturated = out != total
        self.last_output = out
        return out

    def limit_output(self, applied: float) -> None:
        """Report that only ``applied`` of the last output was used; if that is a cut towards zero and the
        last integration step grew the output, the step is undone (anti-windup across stages)."""
        cut = abs(applied) < abs(self.last_output) - 1e-12 and applied * self.last_output >= 0
        if cut and (self.integral - self._integral_before) * self.last_output > 0:
            self.integral = self._integral_before
            self.saturated = True
