"""Physical parameters of the vehicle (``config/girona500.yaml``): rigid body, added mass, damping and
thrusters. They are facts about the vehicle, not about the simulator, so both the stub's dynamics and the
controllers' thruster allocation read them from here.

>>> params = load_vehicle_params()
>>> len(params.thrusters), params.mass_kg
(5, 98.0)
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import Field

from iauv.geometry import Array
from iauv.vehicles.layout import CONFIG_DIR, Positive, Strict, Vec3
from iauv.yamlsrc import config_loader

Vec6 = Annotated[list[float], Field(min_length=6, max_length=6)]
NonNegVec6 = Annotated[list[Annotated[float, Field(ge=0)]], Field(min_length=6, max_length=6)]


class ThrusterParams(Strict):
    name: str
    position_m: Vec3
    direction: Vec3                  # unit thrust direction in the body frame
    max_thrust_n: Positive
    time_constant_s: Annotated[float, Field(ge=0)] = 0.2


class VehicleParams(Strict):
    mass_kg: Positive
    inertia_kgm2: Annotated[list[Positive], Field(min_length=3, max_length=3)]
    added_mass: NonNegVec6
    linear_damping: NonNegVec6
    quadratic_damping: NonNegVec6
    # Centre of buoyancy relative to the centre of gravity (the body origin), body frame (m); the vehicle is
    # neutrally buoyant, so with it above the centre of gravity (z < 0) roll and pitch are passively stable.
    centre_of_buoyancy_m: Vec3 = [0.0, 0.0, 0.0]
    gravity_mps2: Positive = 9.81
    thrusters: Annotated[list[ThrusterParams], Field(min_length=1)]

    def thruster_allocation_matrix(self) -> Array:
        """TAM (6 x n): body wrench [X Y Z K M N] produced by unit thrust on each thruster."""
        cols = []
        for t in self.thrusters:
            d = np.asarray(t.direction, dtype=float)
            d = d / np.linalg.norm(d)
            cols.append(np.concatenate([d, np.cross(np.asarray(t.position_m, dtype=float), d)]))
        return np.array(cols).T


load_vehicle_params = config_loader(VehicleParams, CONFIG_DIR / "girona500.yaml")
