"""The push with a pitch moment, with roll and pitch free: does the vehicle seat, and does TRITON work?

    python benchmarks/push_pitch_moment.py MISSION PITCH_MOMENT_NM FIRST LAST [SCENARIO ...]

    python benchmarks/push_pitch_moment.py missions/dock.yaml -20 0 4
    python benchmarks/push_pitch_moment.py missions/triton.yaml 0 0 6

Runs ``MISSION`` (modelled perception) on seeds ``FIRST`` .. ``LAST - 1`` with ``tank.yaml``
``physics.roll_pitch`` on, the ``push`` and ``hold_docked`` behaviours asking for ``PITCH_MOMENT_NM``
(their ``pitch_moment_nm`` parameter, substituted without editing the mission; 0 is the paper's push),
the scenarios taken in turn (none: the default scenario). Prints one JSON line per run: the mission's
status and failure reasons, and from the truth at the end: whether the vehicle is docked (all three
probes seated), which probes are seated, its pitch (deg, positive bow up), and the contact's pitch moment
(N m) and vertical force (N, down positive) on the vehicle. docs/stub.md, "Roll and
pitch", gives the figures. A measurement, not a benchmark: it prints no rate.
"""

from __future__ import annotations

import json
import math
import sys
from typing import Any

from iauv.behaviours.docking import HoldDocked, Push
from iauv.tools.assembly import RunSpec, assemble
from iauv.tools.simulated import SimulatedOptions, SimulatedVehicle
from iauv.vehicles.stub.config import load_stub_config


def measure(mission: str, pitch_moment_nm: float, seed: int, scenario: str | None) -> dict[str, Any]:
    config = load_stub_config().with_roll_pitch(True)
    holder: dict[str, SimulatedVehicle] = {}

    def factory(seed: int, scenario: Any, perception: str = "model", **options: Any) -> SimulatedVehicle:
        options_ = SimulatedOptions(perception=perception, **options)
        holder["vehicle"] = SimulatedVehicle(seed, scenario, options_, config=config)
        return holder["vehicle"]

    def with_moment(cls: type) -> Any:
        update = {"pitch_moment_nm": pitch_moment_nm}
        return lambda name, params, ctx: cls(name, params.model_copy(update=update), ctx)

    spec = RunSpec(mission, scenario=scenario, seed=seed, perception="model",
                   substitutions={"push": with_moment(Push), "hold_docked": with_moment(HoldDocked)})
    result = assemble(spec, vehicle_factory=factory).run()
    truth = holder["vehicle"].truth()
    return {"seed": seed, "scenario": scenario, "pitch_moment_nm": pitch_moment_nm, "status": result.status,
            "failures": [f.reason for f in result.report.failures], "docked_truth": bool(truth["docked"]),
            "seated": truth["seated"], "pitch_deg": round(math.degrees(truth["vehicle"]["rpy_rad"][1]), 2),
            "contact_pitch_nm": round(truth["contact_wrench"][4], 2),
            "contact_z_n": round(truth["contact_wrench"][2], 2)}


def main(argv: list[str]) -> None:
    mission, moment, first, last, *scenarios = argv
    for seed in range(int(first), int(last)):
        scenario = scenarios[seed % len(scenarios)] if scenarios else None
        print(json.dumps(measure(mission, float(moment), seed, scenario)), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
