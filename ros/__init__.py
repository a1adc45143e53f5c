"""ROS 1 adapters: iauv's vehicle interfaces over cola2's topics and over raw ROS sensor and actuator topics.

- :mod:`iauv.ros.messages` generates the ``cola2_msgs`` and ``iauv_msgs`` Python classes from the ``.msg``
  files kept in ``ros/msg/`` (genpy, no catkin workspace) and imports ROS, or says how to install it.
- :mod:`iauv.ros.topics` names every topic and its type in one place.
- :mod:`iauv.ros.convert` turns iauv's interface types into ROS messages and back.
- :mod:`iauv.ros.clock` is ROS time for the runner: the wall clock, or ``/clock`` under ``use_sim_time``.
- :mod:`iauv.ros.cola2_vehicle` is the behaviour-side :class:`iauv.vehicles.hal.Vehicle` over cola2's
  navigator and controller (``--ros-mode cola2``).
- :mod:`iauv.ros.devices` is the device-side :class:`iauv.vehicles.hal.RawDevices` over raw ROS sensor and
  actuator topics, and the cycle that runs iauv's vehicle stack on it in the executive
  (``--ros-mode devices``; the tooling composes the stack with it).

ROS is optional: it comes from the system's packages (``docs/ros.md``); nothing outside this package and
the ROS tools imports it, and only when a ROS command runs. The layer is the vehicle stack's (the cola2
vehicle stands where :mod:`iauv.stack` does): it imports :mod:`iauv.vehicles.hal` and the core, never
the stack or the stub, which only the served stub (``tools/ros_sim.py``, ``tools/ros_devices_server.py``)
wraps.
"""

if __name__ != "iauv.ros":  # a bare folder name: a second copy
    raise ImportError(f"import iauv.ros, not {__name__}")
