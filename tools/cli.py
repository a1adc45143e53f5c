"""The ``iauv`` command line.

::

    iauv --version
    iauv run [MISSION] [--scenario FILE] [--seed N] [--perception images|model] [--json PATH|-]
             [--timeout-s S] [--on-failure stop|surface] [--quiet] [--log PATH] [--images-hz HZ]
             [--live [PORT]] [--live-host HOST] [--rate R] [--monitor [PORT] [--paused] [--speed X]]
             [--vehicle stub|ros] [--ros-namespace NS] [--ros-mode cola2|devices]
    iauv sim --ros [--ros-mode cola2|devices] [--scenario F] [--seed N] [--perception images|model] [--rate X]
    iauv replay LOG [--verify] [--timeline] [--mission FILE] [--json]
    iauv monitor LOG [--port N] [--host H]
    iauv check FILE... [--scenario FILE]
    iauv show MISSION [--format ascii|unicode|dot|svg] [--log LOG --at T]
    iauv behaviours [--json]
    iauv schema [--scenario]
    iauv campaign MISSION --runs N --out DIR ...    (tools/campaign.py)
    iauv plot [LOG] --out DIR ...                   (tools/plots.py)

Shell completion (bash, zsh) comes from ``argcomplete``, the completion library made for argparse, so the
completions are read from this parser and cannot drift from it: ``eval "$(register-python-argcomplete
iauv)"`` in ``~/.bashrc`` or ``~/.zshrc``.

Exit status: 0 success, 1 the mission failed, 2 invalid input (a bad mission, scenario, file name, seed or
option), reported as one line on stderr without a traceback.
"""

# PYTHON_ARGCOMPLETE_OK
from __future__ import annotations

import argparse
import errno
import importlib.metadata
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path

import argcomplete
from argcomplete.completers import FilesCompleter

from iauv import missions
from iauv.errors import CommandLineError, InputError, ScenarioError
from iauv.executive import registry
from iauv.executive.display import FORMATS
from iauv.executive.loader import load_mission
from iauv.executive.schema import mission_json_schema
from iauv.tools import campaign, live, plots, ros_run, ros_sim
from iauv.tools.arguments import Parser, positive_seconds, seed
from iauv.tools.assembly import RunSpec, VehicleFactory, assemble
from iauv.tools.checking import check_path, errors_of, scenario_json_schema
from iauv.tools.console import run_header, run_output, scenario_entry
from iauv.tools.monitor import command as monitor
from iauv.tools.recorder import LogWriteError
from iauv.tools.replay import add_arguments as add_replay_arguments
from iauv.tools.replay import run_command as replay_command
from iauv.yamlsrc import load_yaml

YAML_FILES = FilesCompleter(allowednames=("yaml", "yml"))


def bundled_missions_dir() -> Path:
    return Path(missions.__file__).resolve().parent


def default_mission() -> Path:
    """``missions/triton.yaml`` if it exists, else ``missions/dock.yaml`` (from the installed package)."""
    folder = bundled_missions_dir()
    triton = folder / "triton.yaml"
    return triton if triton.is_file() else folder / "dock.yaml"


def scenario_seed(path: str | None) -> int:
    """The ``seed:`` of the scenario file at ``path`` (0 without one); the scenario loader validates it."""
    if path is None:
        return 0
    if not Path(path).is_file():
        raise CommandLineError(f"--scenario: no such file '{path}'")
    seed = load_yaml(path, error=ScenarioError).data.get("seed")
    return seed if isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed < 2**63 else 0


def make_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="iauv", description="Behaviour-tree missions for intervention AUVs.")
    parser.add_argument("--version", action="version", version=f"iauv {package_version()}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    run = sub.add_parser("run", help="run a mission on the simulated Girona 500")
    run.add_argument("mission", nargs="?", help="mission file (default: the bundled TRITON or dock mission)"
                     ).completer = YAML_FILES
    run.add_argument("--scenario", help="scenario file (start pose, currents, noise, faults)"
                     ).completer = YAML_FILES
    run.add_argument("--seed", type=seed, default=None,
                     help="seed of the run's random generator (default: the scenario's seed, else 0)")
    run.add_argument(
        "--perception",
        choices=("images", "model"),
        default="images",
        help="render camera images and run the detectors (default here), or use the detection error model "
             "(the default of iauv campaign)",
    )
    run.add_argument("--json", metavar="PATH|-", help="write the JSON summary to PATH, or to stdout with -")
    run.add_argument("--timeout-s", type=positive_seconds, default=None,
                     help="mission timeout (s, default 3600)")
    run.add_argument("--on-failure", choices=("stop", "surface"), default=None,
                     help="after a failed mission: stop in place, or ask for an ascent as cola2's "
                          "ABORT_AND_SURFACE (default: executive/config/runner.yaml, stop)")
    run.add_argument("--quiet", action="store_true",
                     help="no progress lines and no mission log lines on stderr")
    run.add_argument("--log", metavar="PATH",
                     help="record the run to an MCAP log (docs/recording.md); SIGINT/SIGTERM end it cleanly")
    live.add_arguments(run)
    monitor.add_run_arguments(run)
    ros_run.add_arguments(run)
    ros_sim.add_arguments(sub.add_parser("sim", help="serve the stub vehicle over ROS 1 (docs/ros.md)"), seed)
    add_replay_arguments(sub.add_parser("replay", help="replay a recorded run without the simulator"))
    monitor.add_arguments(sub.add_parser("monitor", help="replay a recorded run in the monitor page"))
    check = sub.add_parser("check", help="validate mission, library and scenario files")
    check.add_argument("missions", nargs="*", metavar="FILE",
                       help="mission, subtree library or scenario files (YAML), each checked as what it "
                            "holds and reported as 'FILE: description' or as 'file:line:col: message' lines"
                       ).completer = YAML_FILES
    check.add_argument("--scenario", action="append", default=[], metavar="FILE",
                       help="a scenario file (also recognised by its content)").completer = YAML_FILES
    show = sub.add_parser("show", help="draw a mission tree")
    show.add_argument("mission", help="mission file (YAML) whose tree to draw, subtrees expanded"
                      ).completer = YAML_FILES
    show.add_argument("--format", choices=FORMATS, default="unicode", help="drawing (default unicode)")
    monitor.add_show_arguments(show)
    behaviours = sub.add_parser("behaviours", help="list the registered behaviours and their parameters")
    behaviours.add_argument("--json", action="store_true", help="as JSON")
    schema = sub.add_parser("schema", help="print the JSON Schema of mission files",
                            description="Print the JSON Schema (2020-12) of mission and subtree library "
                                        "files (or, with --scenario, of scenario files) on stdout, for "
                                        "editor validation, completion and hover (docs/missions.md, 'Editor "
                                        "support').")
    schema.add_argument("--scenario", action="store_true", help="of scenario files instead")
    campaign.add_arguments(sub.add_parser("campaign", help="run a Monte Carlo campaign of seeded runs"))
    plots.add_arguments(sub.add_parser("plot", help="draw the figures of a recorded run"))
    return parser


def package_version() -> str:
    """The installed ``iauv`` distribution's version (pyproject.toml)."""
    return importlib.metadata.version("iauv")


def main(argv: Sequence[str] | None = None, *, vehicle_factory: VehicleFactory | None = None) -> int:
    try:
        parser = make_parser()
        argcomplete.autocomplete(parser)   # answers a shell's completion request and exits; else nothing
        args = parser.parse_args(argv)
        if args.command == "run":
            return _run(args, vehicle_factory)
        if args.command == "sim":
            return ros_sim.main(args)
        if args.command == "replay":
            return replay_command(args)
        if args.command == "check":
            return _check(args.missions, args.scenario)
        if args.command == "show":
            return monitor.show(args)
        if args.command == "monitor":
            return monitor.main(args)
        if args.command == "behaviours":
            return _behaviours(args.json)
        if args.command in ("campaign", "plot"):
            return (campaign if args.command == "campaign" else plots).main(args)
        if getattr(args, "scenario", False):
            print(json.dumps(scenario_json_schema(), indent=2))
            return 0
        print(json.dumps(mission_json_schema(), indent=2))
        return 0
    except InputError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    except LogWriteError as exc:  # a full disk: the log holds the run up to there, the vehicle is stopped
        print(f"iauv: {exc.strerror}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # the runner has already stopped the vehicle on its way out
        print("iauv: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (iauv behaviours | head): not an error of ours
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())   # so the interpreter's final flush does not fail again
        return 0
    except OSError as exc:
        if exc.errno not in _PATH_ERRNOS:
            raise
        # A path given on the command line that the system refuses (too long, a loop of links, a folder
        # where a file is expected...), wherever it is first used: an input error, named.
        name = str(exc.filename if exc.filename is not None else "")
        shown = name if len(name) <= 120 else name[:60] + "..." + name[-40:]
        print(f"iauv: '{shown}': {exc.strerror}", file=sys.stderr)
        return 2


#: The errors of a path itself (the name, or what it names), not of the machine (a full disk, I/O).
_PATH_ERRNOS = frozenset({errno.ENAMETOOLONG, errno.ENOENT, errno.ENOTDIR, errno.EISDIR, errno.EACCES,
                          errno.EPERM, errno.ELOOP, errno.EROFS, errno.EEXIST})


def _check(paths: Sequence[str], scenarios: Sequence[str] = ()) -> int:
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
    if not bad and paths and scenarios:
        bad += _check_pairs(paths, scenarios)
    return 2 if bad else 0


def _check_pairs(paths: Sequence[str], scenarios: Sequence[str]) -> int:
    """Each mission with each scenario, assembled as ``iauv run`` assembles them (a fault's
    ``when.node_started`` must name a node or phase of the mission); libraries are skipped."""
    bad = 0
    for path in paths:
        try:
            mission = load_mission(path)
        except InputError:
            continue                 # a subtree library (checked above): no run to assemble
        for scenario in scenarios:
            try:
                assemble(RunSpec(mission, scenario=scenario, seed=0, perception="model"))
            except InputError as exc:
                for error in errors_of(exc):
                    print(f"{error} (with {path})", file=sys.stderr)
                bad += 1
    return bad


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


def _stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def _writable(option: str, text: str) -> Path:
    """The file ``option`` names, checked before the run that writes it, so that a summary is not lost to a
    path that cannot be written after the mission ran (nothing is left behind by the check)."""
    path = Path(text)
    if not text or path.is_dir():
        raise CommandLineError(f"{option}: '{text}' is not a file name" if not text else
                               f"{option}: '{text}' is a directory")
    if not path.parent.is_dir():
        raise CommandLineError(f"{option}: no such directory '{path.parent}'")
    existed = path.exists()
    try:
        with open(path, "a", encoding="utf-8"):
            pass
    except OSError as exc:
        raise CommandLineError(f"{option}: cannot write '{text}': {exc.strerror}") from None
    if not existed:
        path.unlink(missing_ok=True)
    return path


def _run(args: argparse.Namespace, vehicle_factory: VehicleFactory | None) -> int:
    json_out = None
    if args.json not in (None, "-"):
        json_out = _writable("--json", args.json)
    if args.seed is None:    # the command line's explicit seed wins, else the scenario's, else 0
        args.seed = scenario_seed(args.scenario)
    watch = monitor.RunWatch(monitor_port=args.monitor, paused=args.paused, speed=args.speed,
                             quiet=args.quiet)
    # Progress lines and the mission's log lines: one format, one switch; none while the live tree draws.
    progress = run_output(args.quiet or watch.draws_tree)
    with live.serving(args.live, args.live_host, report=_stderr) as sinks:
        spec = RunSpec(Path(args.mission) if args.mission else default_mission(), scenario=args.scenario,
                       seed=args.seed, perception=args.perception, log_path=args.log,
                       timeout_s=args.timeout_s, on_failure=args.on_failure, progress=progress,
                       foxglove=live.foxglove_options(args),
                       live=tuple(sinks))
        ros = ros_run.vehicle_factory(args)   # --vehicle ros (docs/ros.md), else None: the stub
        run = assemble(spec, vehicle_factory=vehicle_factory or ros,
                       simulation_for=ros_run.simulation_for if ros is not None else None,
                       report_truth=ros is None)
        scenario = scenario_entry(run.scenario or getattr(run.vehicle, "scenario", None), args.scenario)
        if sinks:   # served live (tools/live.py): paced for a person to watch
            run.runner.add_observer(live.Pacer(args.rate))
            live.announce(sinks)
        header = run_header(run.mission.name, scenario, args.seed, args.perception)
        # the input is checked and signals are handled: the run starts
        # SIGINT/SIGTERM stop the run cleanly at a tick boundary, recorded or not (tools/stopping.py).
        result = watch.run(run.runner, run.vehicle, lambda: run.run(
            handle_signals=True, on_start=None if progress is None else lambda: progress(header)))
    result.summary["scenario"] = scenario
    result.summary["perception"] = args.perception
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
