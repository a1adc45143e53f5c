"""Benchmarks of the vehicle controllers.

- ``controller_updates_per_s``: calls of :meth:`controllers.cascade.CascadeController.update` per second
  (merging, pose and velocity loops, allocation), with the requests of the paper's approach (pose on z and
  yaw, twist on u) renewed every period as a behaviour would (the renewals are not timed), on a slowly
  moving navigation state.
"""

from __future__ import annotations

import time

import numpy as np

from iauv.controllers.cascade import CascadeController
from iauv.controllers.config import load_gains
from iauv.vehicles.hal import MotionRequest, RequestKind, axes_mask
from iauv.vehicles.params import load_vehicle_params

N_UPDATES = 3000


def controller_updates_per_s() -> float:
    ctl = CascadeController(load_gains(), load_vehicle_params())
    depth_yaw = axes_mask("z", "yaw")
    surge = axes_mask("x")
    dt = ctl.gains.control_period_s
    position = np.array([0.0, 0.0, 3.0])
    rpy = np.zeros(3)
    velocity = np.array([0.2, 0.0, 0.05])
    rates = np.array([0.0, 0.0, 0.02])
    elapsed = 0.0
    for k in range(N_UPDATES):
        t = k * dt
        ctl.request(MotionRequest(RequestKind.POSE, (0.0, 0.0, 4.0, 0.0, 0.0, 0.5), depth_yaw, "approach",
                                  stamp_s=t))
        ctl.request(MotionRequest(RequestKind.TWIST, (0.4, 0.0, 0.0, 0.0, 0.0, 0.0), surge, "approach",
                                  stamp_s=t))
        position = position + dt * velocity
        rpy[2] += dt * rates[2]
        start = time.perf_counter()
        ctl.update(t, position, rpy, velocity, rates)
        elapsed += time.perf_counter() - start
    return N_UPDATES / elapsed


METRICS = {"controller_updates_per_s": controller_updates_per_s}
