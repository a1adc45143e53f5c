"""The vehicle stack: the vehicle's own software over its devices.

:class:`iauv.stack.vehicle.VehicleStack` implements the behaviour-side :class:`iauv.vehicles.hal.Vehicle`
on top of any :class:`iauv.vehicles.hal.RawDevices` (the stub's simulated devices, or an adapter to a real
Girona 500): the EKF-SLAM navigation (:mod:`iauv.stack.navigation`), the cascade controller and thruster
allocation, the detectors on camera images (:mod:`iauv.stack.perception`), the arm's control and its
visual-servo joint estimate (:mod:`iauv.stack.arm`), the docked-state estimate and the vehicle events.
It never sees a simulator's truth, and nothing in it imports the stub.
"""

if __name__ != "iauv.stack":  # a bare folder name: a second copy
    raise ImportError(f"import iauv.stack, not {__name__}")
