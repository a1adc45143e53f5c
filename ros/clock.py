"""ROS time for the runner: the wall clock on a vehicle, ``/clock`` when the ROS parameter ``use_sim_time``
is set (a simulator publishes it, and may run faster than real time).

The runner ticks the tree, then calls ``vehicle.advance(dt_s)``; on ROS that waits until ROS time has
reached the next tick (:meth:`RosClock.wait_until`), so the tree is ticked at its rate in ROS time however
fast the simulator runs.

When ``/clock`` stops (the simulator stopped or died), simulated time would stand still and no watchdog
could fire. So after ``stall_s`` of wall time without a ``/clock`` message the clock goes on at the wall
clock's rate from where ``/clock`` left off: the navigation estimate then ages, and the runner's
navigation watchdog fails the mission (``NAV_STALE``) and stops the vehicle, as on a real vehicle whose
navigator went silent.

    clock = RosClock(ros)          # after rospy.init_node
    t = clock.now_s()
    clock.wait_until(t + 0.1)
"""

from __future__ import annotations

import threading
import time
from typing import Any

DEFAULT_STALL_S = 1.0    # this project's choice: /clock silent for 1 s of wall time counts as stopped


class RosClock:
    def __init__(self, ros: Any, *, stall_s: float = DEFAULT_STALL_S) -> None:
        self.ros = ros
        self.stall_s = float(stall_s)
        self.sim = bool(ros.rospy.get_param("/use_sim_time", False))
        self._cond = threading.Condition()
        self._clock_s = 0.0
        self._clock_wall = time.monotonic()
        self._received = False
        if self.sim:
            self._sub = ros.rospy.Subscriber("/clock", ros.rosgraph_msgs.Clock, self._on_clock, queue_size=10)

    def _on_clock(self, msg: Any) -> None:
        with self._cond:
            self._clock_s = float(msg.clock.to_sec())
            self._clock_wall = time.monotonic()
            self._received = True
            self._cond.notify_all()

    def now_s(self) -> float:
        if not self.sim:
            return time.time()
        with self._cond:
            silent_s = time.monotonic() - self._clock_wall
            return self._clock_s + max(0.0, silent_s - self.stall_s)

    def stalled(self) -> bool:
        return self.sim and time.monotonic() - self._clock_wall > self.stall_s

    def wait_until(self, t_s: float) -> None:
        """Block until ROS time has reached ``t_s``."""
        if not self.sim:
            delay = t_s - time.time()
            if delay > 0:
                time.sleep(delay)
            return
        with self._cond:
            while self.now_s() < t_s:
                self._cond.wait(timeout=0.05)
