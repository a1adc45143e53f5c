"""The ``iauv`` command line.

::

    iauv run [MISSION] [--scenario FILE] [--seed N] [--perception images|model] [--json PATH|-]
             [--timeout-s S] [--quiet] [--log PATH]
    iauv replay LOG [--verify] [--timeline] [--mission FILE] [--json]
    iauv check FILE... [--scenario FILE]
    iauv show MISSION [--format ascii|unicode|dot|svg]
    iauv behaviours [--json]
    iauv schema [--scenario]

Exit status: 0 success, 1 the mission failed, 2 invalid input (a bad mission, scenario, file name, seed or
option), reported as one line on stderr without a traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from iauv.errors import CommandLineError, InputError, ScenarioError
from iauv.executive import registry
from iauv.executive.display import FORMATS, render
from iauv.executive.loader import load_mission
from iauv.executive.model import mission_json_schema
from iauv.numbers import UNIT_BOUNDS
from iauv.yamlsrc import load_yaml

VehicleFactory = Callable[..., Any]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise CommandLineError(f"{self.prog}: {message}")


def bundled_missions_dir() -> Path:
    from iauv import missions

    return Path(missions.__file__).resolve().parent


def default_mission() -> Path:
    """``missions/triton.yaml`` if it exists, else ``missions/dock.yaml`` (from the installed package)."""
    folder = bundled_missions_dir()
    triton = folder / "triton.yaml"
    return triton if triton.is_file() else folder / "dock.yaml"


def _seed(text: str) -> int:
    try:
        value = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid seed '{text}': expected a whole number >= 0") from None
    if value < 0 or value >= 2**63:
        raise argparse.ArgumentTypeError(f"invalid seed '{text}': expected a whole number in [0, 2^63)")
    return value


def _positive_s(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid duration '{text}': expected seconds > 0") from None
    if not (0 < value <= UNIT_BOUNDS["s"]):
        raise argparse.ArgumentTypeError(f"invalid duration '{text}': expected seconds in (0, "
                                         f"{UNIT_BOUNDS['s']:g}]")
    return value


def scenario_seed(path: str | None) -> int:
    """The ``seed:`` of the scenario file at ``path`` (0 without one); the scenario loader validates it."""
    if path is None:
        return 0
    seed = load_yaml(path, error=ScenarioError).data.get("seed")
    return seed if isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed < 2**63 else 0


def make_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="iauv", description="Behaviour-tree missions for intervention AUVs.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser("run", help="run a mission on the simulated Girona 500")
    run.add_argument("mission", nargs="?", help="mission file (default: the bundled TRITON or dock mission)")
    run.add_argument("--scenario", help="scenario file (start pose, currents, noise, faults)")
    run.add_argument("--seed", type=_seed, default=None,
                     help="seed of the run's random generator (default: the scenario's seed, else 0)")
    run.add_argument(
        "--perception",
        choices=("images", "model"),
        default="images",
        help="render camera images and run the detectors (default), or use the detection error model",
    )
    run.add_argument("--json", metavar="PATH|-", help="write the JSON summary to PATH, or to stdout with -")
    run.add_argument("--timeout-s", type=_positive_s, default=None, help="mission timeout (s, default 3600)")
    run.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    run.add_argument("--log", metavar="PATH",
                     help="record the run to an MCAP log (docs/recording.md); SIGINT/SIGTERM end it cleanly")
    from iauv.tools.replay import add_arguments as add_replay_arguments

    add_replay_arguments(sub.add_parser("replay", help="replay a recorded run without the simulator"))
    check = sub.add_parser("check", help="validate mission, library and scenario files")
    check.add_argument("missions", nargs="*", metavar="FILE", help="files, checked as what they hold")
    check.add_argument("--scenario", action="append", default=[], metavar="FILE",
                       help="a scenario file (also recognised by its content)")
    show = sub.add_parser("show", help="draw a mission tree")
    show.add_argument("mission")
    show.add_argument("--format", choices=FORMATS, default="unicode")
    behaviours = sub.add_parser("behaviours", help="list the registered behaviours and their parameters")
    behaviours.add_argument("--json", action="store_true", help="as JSON")
    schema = sub.add_parser("schema", help="print the JSON Schema of mission files")
    schema.add_argument("--scenario", action="store_true", help="of scenario files instead")
    from iauv.tools import campaign, plots  # campaign and plot sub-commands live in their own modules

    campaign.add_arguments(sub.add_parser("campaign", help="run a Monte Carlo campaign of seeded runs"))
    plots.add_arguments(sub.add_parser("plot", help="draw the figures of a recorded run"))
    return parser


def main(argv: Sequence[str] | None = None, *, vehicle_factory: VehicleFactory | None = None) -> int:
    try:
        args = make_parser().parse_args(argv)
        if args.command == "run":
            return _run(args, vehicle_factory)
        if args.command == "replay":
            from iauv.tools.replay import run_command

            return run_command(args)
        if args.command == "check":
            return _check(args.missions, args.scenario)
        if args.command == "show":
            print(render(load_mission(args.mission), args.format), end="")
            return 0
        if args.command == "behaviours":
            return _behaviours(args.json)
        if args.command in ("campaign", "plot"):
            from iauv.tools import campaign, plots

            return (campaign if args.command == "campaign" else plots).main(args)
        if getattr(args, "scenario", False):
            from iauv.tools.checking import scenario_json_schema

            print(json.dumps(scenario_json_schema(), indent=2))
            return 0
        print(json.dumps(mission_json_schema(), indent=2))
        return 0
    except InputError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # the runner has already stopped the vehicle on its way out
        print("iauv: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (iauv behaviours | head): not an error of ours
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())   # so the interpreter's final flush does not fail again
        return 0


def _check(paths: Sequence[str], scenarios: Sequence[str] = ()) -> int:
    from iauv.tools.checking import check_path, errors_of

    if not paths and not scenarios:
        raise CommandLineError("iauv check: give at least one file")
    bad = 0
    for path, is_scenario in [*((p, False) for p in paths), *((p, True) for p in scenarios)]:
        try:
            description = check_path(path, scenario=is_scenario)
        except InputError as exc:
            for error in errors_of(exc):
                print(str(error), file=sys.stderr)
            bad += 1
            continue
        print(f"{path}: {description}")
    return 2 if bad else 0


def _behaviours(as_json: bool) -> int:
    described = [registry.describe(name) for name in registry.behaviours()]
    if as_json:
        print(json.dumps(described, indent=2))
        return 0
    for entry in described:
        print(f"{entry['name']}: {entry['summary']}")
        for pname, p in entry["parameters"].items():
            default = "required" if p["required"] else f"default {p['default']!r}"
            print(f"    {pname} ({p['type']}, {default}): {p['description']}")
    return 0


def _stub_factory() -> VehicleFactory:
    try:
        from iauv.vehicles.stub.vehicle import make_stub_vehicle
    except ModuleNotFoundError as exc:
        if exc.name != "iauv.vehicles.stub.vehicle":
            raise
        raise CommandLineError("the stub vehicle (vehicles.stub.vehicle) is not installed") from None
    return make_stub_vehicle


def _run(args: argparse.Namespace, vehicle_factory: VehicleFactory | None) -> int:
    from iauv.executive.runner import MissionRunner

    mission_path = Path(args.mission) if args.mission else default_mission()
    mission = load_mission(mission_path)
    if args.scenario is not None and not Path(args.scenario).is_file():
        raise CommandLineError(f"--scenario: no such file '{args.scenario}'")
    json_out = None
    if args.json not in (None, "-"):
        json_out = Path(args.json)
        if not json_out.parent.is_dir():
            raise CommandLineError(f"--json: no such directory '{json_out.parent}'")
    if args.seed is None:    # the command line's explicit seed wins, else the scenario's, else 0
        args.seed = scenario_seed(args.scenario)
    factory = vehicle_factory or _stub_factory()
    vehicle = factory(args.seed, args.scenario, perception=args.perception)
    # The run's generator is derived from the seed but independent of the vehicle's own streams.
    rng = np.random.default_rng([args.seed, 1])
    progress = None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
    log = getattr(args, "log", None)
    if log is not None:
        # Recorded: the vehicle behind a recording proxy, the scenario's node-triggered faults fired,
        # SIGINT/SIGTERM stop the run at a tick boundary (executive/recorder.py).
        from iauv.tools.recorder import RecordedRun

        if not Path(log).parent.is_dir():
            raise CommandLineError(f"--log: no such directory '{Path(log).parent}'")
        recorded = RecordedRun(mission, vehicle, rng, seed=args.seed, log_path=log,
                               scenario_path=args.scenario, keep=False,
                               options={"perception": args.perception}, timeout_s=args.timeout_s,
                               progress=progress)
        result = recorded.run(handle_signals=True)
    else:
        from iauv.tools.faults import FaultInjector
        from iauv.tools.stopping import CleanStop

        runner = MissionRunner(mission, vehicle, rng, seed=args.seed, timeout_s=args.timeout_s,
                               progress=progress)
        scenario = getattr(vehicle, "scenario", None)
        runner.add_observer(FaultInjector(vehicle, getattr(scenario, "triggered_faults", ()), runner=runner))
        stop = CleanStop(runner)              # SIGINT/SIGTERM stop the run cleanly (tools/stopping.py)
        runner.add_observer(stop)
        with stop.signals():
            result = stop.run()
    text = json.dumps(result.summary, indent=2)
    if args.json == "-":
        print(text)
    elif json_out is not None:
        try:
            json_out.write_text(text + "\n", encoding="utf-8")
        except OSError as exc:
            raise CommandLineError(f"--json: cannot write '{json_out}': {exc.strerror}") from None
    if result.status == "INTERRUPTED":
        return 130
    return 0 if result.succeeded else 1
