"""How the push seats the probes: does the vehicle end docked in truth, with roll and pitch free or held?

    python benchmarks/push_seating.py MISSION FIRST LAST [SCENARIO ...] [--held] [--paper-push]
                                      [--pitch-moment-nm M]

    python benchmarks/push_seating.py missions/dock.yaml 0 40 vehicles/stub/scenarios/tank_anywhere.yaml \\
        vehicles/stub/scenarios/tank_anywhere_current.yaml
    python benchmarks/push_seating.py missions/dock.yaml 0 40 ... --paper-push

Runs ``MISSION`` (modelled perception) on seeds ``FIRST`` .. ``LAST - 1``, the scenarios taken in turn
(none: the default scenario), with ``tank.yaml`` ``physics.roll_pitch`` on (roll and pitch free, the
default), or off with ``--held`` (roll and pitch held at zero, the 4-DoF model). The ``push`` and
``hold_docked`` behaviours run as the mission says, or, substituted without editing the mission, with
``--paper-push`` (``hold_level: false``: the paper's push, the pitch left to the vehicle) and
``--pitch-moment-nm`` (a constant pitch moment with the push). Prints one JSON line per run: the
mission's status and failure reasons, and from the truth at the end: whether the vehicle is docked (all
three probes seated), which probes are seated, its pitch (deg, positive bow up) and the contact's pitch
moment (N m) and vertical force (N, down positive) on the vehicle; then a summary line. docs/stub.md,
"Roll and pitch", gives the figures. A measurement, not a benchmark: it prints no rate.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from iauv.behaviours.docking import HoldDocked, Push
from iauv.tools.assembly import RunSpec, assemble
from iauv.tools.simulated import SimulatedOptions, SimulatedVehicle
from iauv.vehicles.stub.config import load_stub_config


def measure(mission: str, seed: int, scenario: str | None, *, free: bool,
            update: dict[str, Any]) -> dict[str, Any]:
    config = load_stub_config()
    config = config.with_roll_pitch(free)
    holder: dict[str, SimulatedVehicle] = {}

    def factory(seed: int, scenario: Any, perception: str = "model", **options: Any) -> SimulatedVehicle:
        options_ = SimulatedOptions(perception=perception, **options)
        holder["vehicle"] = SimulatedVehicle(seed, scenario, options_, config=config)
        return holder["vehicle"]

    def changed(cls: type) -> Any:
        return lambda name, params, ctx: cls(name, params.model_copy(update=update), ctx)

    substitutions = {"push": changed(Push), "hold_docked": changed(HoldDocked)} if update else None
    spec = RunSpec(mission, scenario=scenario, seed=seed, perception="model", substitutions=substitutions)
    result = assemble(spec, vehicle_factory=factory).run()
    truth = holder["vehicle"].truth()
    return {"seed": seed, "scenario": scenario, "status": result.status,
            "failures": [f.reason for f in result.report.failures], "docked_truth": bool(truth["docked"]),
            "seated": truth["seated"], "pitch_deg": round(math.degrees(truth["vehicle"]["rpy_rad"][1]), 2),
            "contact_pitch_nm": round(truth["contact_wrench"][4], 2),
            "contact_z_n": round(truth["contact_wrench"][2], 2)}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mission")
    parser.add_argument("first", type=int)
    parser.add_argument("last", type=int)
    parser.add_argument("scenarios", nargs="*")
    parser.add_argument("--held", action="store_true",
                        help="roll and pitch held at zero (tank.yaml physics.roll_pitch off)")
    parser.add_argument("--paper-push", action="store_true", help="the push without the level hold")
    parser.add_argument("--pitch-moment-nm", type=float, default=None, help="a pitch moment with the push")
    args = parser.parse_args(argv)
    update: dict[str, Any] = {}
    if args.paper_push:
        update["hold_level"] = False
    if args.pitch_moment_nm is not None:
        update["pitch_moment_nm"] = args.pitch_moment_nm
    rows = []
    for seed in range(args.first, args.last):
        scenario = args.scenarios[seed % len(args.scenarios)] if args.scenarios else None
        rows.append(measure(args.mission, seed, scenario, free=not args.held, update=update))
        print(json.dumps(rows[-1]), flush=True)
    pitches = [r["pitch_deg"] for r in rows]
    print(json.dumps({"runs": len(rows), "success": sum(r["status"] == "SUCCESS" for r in rows),
                      "docked_truth": sum(r["docked_truth"] for r in rows),
                      "pitch_deg_range": [min(pitches), max(pitches)] if pitches else None}))


if __name__ == "__main__":
    main()
