"""What roll and pitch do in dock runs (a measurement quoted in docs/stub.md, "Roll and pitch"; not a speed
benchmark, so benchmarks/run.py does not pick it up).

Runs ``missions/dock.yaml`` (modelled perception) for seeds ``first..last-1``, alternating the given
scenarios, with ``tank.yaml`` ``physics.roll_pitch`` on or off, and prints one JSON line per run: the mission
status, whether the vehicle is docked in truth at the end (all probes seated) and the rms and maximum of the
true roll and pitch (deg) over the whole run, while pushing on the panel (a contact force) and in the tank jet
while not pushing (the jet's water speed at the hull above 5 cm/s), sampled every physics step::

    python benchmarks/roll_pitch_amplitude.py on 0 40 \\
        vehicles/stub/scenarios/tank_anywhere.yaml vehicles/stub/scenarios/tank_anywhere_current.yaml
"""

from __future__ import annotations

import json
import math
import sys
from typing import Any

import numpy as np

from iauv.tools.assembly import RunSpec, assemble
from iauv.tools.simulated import SimulatedOptions, SimulatedVehicle
from iauv.vehicles.stub.config import load_stub_config


def _stats(angles_rad: np.ndarray, mask: np.ndarray) -> dict[str, list[float]] | None:
    if not mask.any():
        return None
    deg = np.degrees(angles_rad[mask])
    return {"rms": np.sqrt((deg ** 2).mean(axis=0)).round(3).tolist(),
            "max": np.abs(deg).max(axis=0).round(3).tolist()}


def measure(seed: int, scenario: str, roll_pitch: bool) -> dict[str, Any]:
    samples: list[tuple[float, float, bool, float]] = []
    config = load_stub_config().with_roll_pitch(roll_pitch)
    holder: dict[str, SimulatedVehicle] = {}

    def factory(seed: int, scenario: Any, perception: str = "model", **options: Any) -> SimulatedVehicle:
        vehicle = SimulatedVehicle(seed, scenario, SimulatedOptions(perception=perception, **options),
                                   config=config)
        world = vehicle.world
        step = world.step

        def sampled_step(setpoints: Any) -> None:      # the truth after every physics step
            step(setpoints)
            water, current = world.water_velocity_ned_mps, world.current_ned_mps
            jet_mps = math.hypot(water[0] - current[0], water[1] - current[1])
            eta = world.state.eta
            samples.append((float(eta[3]), float(eta[4]), abs(float(world.contact_wrench[0])) > 1.0, jet_mps))

        world.step = sampled_step                      # type: ignore[method-assign]
        holder["vehicle"] = vehicle
        return vehicle

    run = assemble(RunSpec("missions/dock.yaml", scenario=scenario, seed=seed, perception="model"),
                   vehicle_factory=factory)
    result = run.run()
    truth = holder["vehicle"].truth()
    angles = np.array([(s[0], s[1]) for s in samples])
    pushing = np.array([s[2] for s in samples])
    in_jet = np.array([s[3] > 0.05 for s in samples])
    return {"seed": seed, "scenario": scenario.rsplit("/", 1)[-1], "roll_pitch": roll_pitch,
            "status": str(result.status), "docked_truth": bool(truth["docked"]), "seated": truth["seated"],
            "all": _stats(angles, np.ones(len(samples), bool)), "push": _stats(angles, pushing),
            "jet_not_pushing": _stats(angles, in_jet & ~pushing)}


def main(argv: list[str]) -> None:
    mode, first, last, *scenarios = argv
    for seed in range(int(first), int(last)):
        print(json.dumps(measure(seed, scenarios[seed % len(scenarios)], mode == "on")), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
