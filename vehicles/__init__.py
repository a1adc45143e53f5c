"""Vehicles: the hardware abstraction interface (:mod:`vehicles.hal`) and the stub vehicle
(:mod:`vehicles.stub`), a seeded deterministic simulation of a Girona 500 I-AUV, its sensors, cameras,
arm and the subsea panel."""

if __name__ != "iauv.vehicles":  # a bare folder name: a second copy
    raise ImportError(f"import iauv.vehicles, not {__name__}")
