"""The ``roll-predictor`` command line: thin subcommands that parse, call the core, print.

A subcommand is one :class:`Command` registration (name, help, ``add_arguments``, ``run``) in
:data:`COMMANDS`; ``run`` returns the exit status. Add ``simulate``, ``replay``, ``evaluate`` or
``identify`` by writing those two functions and appending one entry. Problems with the user's
input (unknown preset, unreadable or invalid YAML, out-of-range values) raise ``ValueError``,
``OSError`` or ``yaml.YAMLError``; :func:`main` turns them into one line on stderr and exit
status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import yaml

from . import __version__
from .model.vehicle import (
    DEFAULT_FIT,
    DEFAULT_PRESET,
    FITTABLE,
    PRESETS,
    VehicleParams,
    load_yaml,
    preset,
)

PROG = "roll-predictor"

#: Exit status for invalid user input (as argparse uses for usage errors).
EXIT_USAGE = 2

#: Exit status of ``identify`` when no parameter could be identified (without
#: ``--allow-unidentified``).
EXIT_NOT_IDENTIFIED = 1

#: Forward speed default [m/s]: 120 km/h, the paper's simulation speed.
DEFAULT_SPEED = 33.333

#: Exceptions that mean "the user's input is wrong", reported without a traceback.
INPUT_ERRORS = (ValueError, TypeError, OSError, yaml.YAMLError)


@dataclass(frozen=True)
class Command:
    """One subcommand: ``add_arguments(parser)`` declares options, ``run(args)`` returns status."""

    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


def add_vehicle_arguments(parser: argparse.ArgumentParser) -> None:
    """``--preset NAME`` or ``--vehicle FILE.yaml`` (shared by every subcommand on a vehicle)."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--preset", metavar="NAME",
                       help=f"vehicle preset, one of {sorted(PRESETS)} (default {DEFAULT_PRESET})")
    group.add_argument("--vehicle", metavar="FILE.yaml", type=Path,
                       help="ROS params YAML (/**: ros__parameters: vehicle_preset, "
                       "vehicle: {...})")


def vehicle_from_args(args: argparse.Namespace) -> tuple[VehicleParams, str]:
    """Return the vehicle chosen by :func:`add_vehicle_arguments` and where it came from."""
    if args.vehicle is not None:
        return load_yaml(args.vehicle), str(args.vehicle)
    name = args.preset or DEFAULT_PRESET
    return preset(name), f"preset {name}"


def _add_analyze_arguments(parser: argparse.ArgumentParser) -> None:
    add_vehicle_arguments(parser)
    parser.add_argument("--speed", type=float, default=DEFAULT_SPEED, metavar="M_PER_S",
                        help=f"forward speed [m/s] (default {DEFAULT_SPEED}, i.e. 120 km/h)")
    parser.add_argument("--json", action="store_true", help="print the analysis as JSON")
    parser.add_argument("--plot", type=Path, metavar="DIR",
                        help="write the paper's Figs. 4-8 as PNGs into DIR")


def _run_analyze(args: argparse.Namespace) -> int:
    from .model.analysis import analyze, format_report

    vehicle, source = vehicle_from_args(args)
    report = analyze(vehicle, args.speed, source)
    if args.plot is not None:
        from .plots import write_paper_figures

        report["plots"] = [str(p) for p in write_paper_figures(vehicle, args.speed, args.plot)]
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(format_report(report))
        for path in report.get("plots", []):
            print(f"wrote {path}")
    return 0


# --------------------------------------------------------------------------- bags
def _add_simulate_arguments(parser: argparse.ArgumentParser) -> None:
    from .bag.io import START_TIME, STORAGES

    parser.add_argument("scenario", nargs="?", metavar="SCENARIO",
                        help="scenario name (see --list)")
    parser.add_argument("--list", action="store_true", help="list the scenarios and exit")
    add_vehicle_arguments(parser)
    parser.add_argument("-o", "--output", type=Path, metavar="BAG",
                        help="rosbag2 directory to create")
    parser.add_argument("--storage", choices=sorted(STORAGES), default="mcap",
                        help="storage plugin (default mcap)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--start-time", type=float, default=START_TIME, metavar="S",
                        help=f"bag time [s] of the first sample (default {START_TIME})")
    parser.add_argument("--duration", type=float, metavar="S",
                        help="normal_driving only: length [s] of the random driving "
                        "(default 60)")
    parser.add_argument("--near-limit", type=int, default=0, metavar="N",
                        help="normal_driving only: N of its curves near the rollover limit "
                        "(80-100 %% of the linear lift a_y; default 0)")
    parser.add_argument("--plant", choices=("ours", "commonroad"), default="ours",
                        help="truth plant: the project's (default) or the CommonRoad medium "
                        "truck (commonroad-vehicle-models; the vehicle defaults to its linear "
                        "equivalent, config/commonroad_medium_truck.yaml)")


def _run_simulate(args: argparse.Namespace) -> int:
    from .plant import SCENARIOS, simulate, summarize

    if args.list:
        width = max(len(name) for name in SCENARIOS)
        for name, scenario in SCENARIOS.items():
            print(f"{name:<{width}}  {scenario.description}")
        return 0
    if args.scenario is None or args.output is None:
        raise ValueError("give SCENARIO and -o BAG (or --list)")
    from .bag.io import write_simulation
    from .plant.kinds import default_config

    vehicle, source = vehicle_from_args(args)
    if args.plant == "commonroad" and args.preset is None and args.vehicle is None:
        from .plant.commonroad import commonroad_vehicle

        vehicle, source = commonroad_vehicle(), "the CommonRoad truck's linear equivalent"
    result = simulate(_scenario_from_args(args), vehicle, seed=args.seed,
                      config=default_config(args.plant))
    path = write_simulation(result, args.output, args.storage, args.start_time)
    info = summarize(result)
    print(f"wrote {path} ({args.storage}): {args.scenario} on {source}, seed {args.seed}, "
          f"{info['duration']:.2f} s on the {args.plant} plant, peak |LTR| "
          f"{info['peak_ltr']:.2f}, wheel lift "
          f"{'yes' if info['wheel_lift'] else 'no'}, rolled over "
          f"{'yes' if info['rolled_over'] else 'no'}")
    return 0


def _scenario_from_args(args: argparse.Namespace) -> Any:
    """Return the scenario name, or normal driving of ``--duration`` and ``--near-limit``."""
    if args.duration is None and not args.near_limit:
        return args.scenario
    if args.scenario != "normal_driving":
        raise ValueError("--duration and --near-limit apply to normal_driving only")
    from .plant.scenarios import random_normal_driving

    return random_normal_driving(60.0 if args.duration is None else args.duration,
                                 near_limit=args.near_limit)


def _add_replay_input_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--params", action="append", default=[], type=Path,
                        metavar="FILE.yaml", help="ROS params YAML for the node, repeatable "
                        "(applied in order)")
    parser.add_argument("--remap", action="append", default=[], metavar="FROM:=TO",
                        help="play bag topic FROM as TO (repeatable)")
    parser.add_argument("--fast", action="store_true",
                        help="feed the core directly, without the node and DDS")


def _add_replay_arguments(parser: argparse.ArgumentParser) -> None:
    from .bag.io import STORAGES

    parser.add_argument("bag", type=Path, metavar="BAG", help="rosbag2 (mcap or sqlite3)")
    _add_replay_input_arguments(parser)
    parser.add_argument("--csv", type=Path, required=True, metavar="OUT.csv",
                        help="one row per filter step")
    parser.add_argument("--bag", dest="out_bag", type=Path, metavar="OUT_BAG",
                        help="record the node's outputs into this new bag")
    parser.add_argument("--storage", choices=sorted(STORAGES), default="mcap",
                        help="storage plugin of --bag (default mcap)")


def _run_replay(args: argparse.Namespace) -> int:
    from .bag import csvout
    from .bag.evaluate import replay_rows
    from .bag.plan import load_parameters, make_plan
    from .bag.progress import Progress

    plan = make_plan(args.bag, load_parameters(args.params), args.remap)
    progress = Progress()
    rows, wall = replay_rows(plan, args.fast, args.out_bag and str(args.out_bag),
                             args.storage, progress=lambda d, t: progress.update("replay", d, t))
    progress.close()
    csvout.write_rows(args.csv, rows)
    active = sum(row[csvout.COLUMNS.index("active")] == 1.0 for row in rows)
    print(f"replayed {plan.bag} ({'fast' if args.fast else 'node'} path): {len(rows)} steps, "
          f"{active} active, {plan.info.duration:.1f} s of bag in {wall:.1f} s "
          f"({plan.info.duration / wall:.1f}x real time); wrote {args.csv}"
          + (f" and {args.out_bag}" if args.out_bag else ""))
    if plan.ignored:
        print(f"ignored topics: {', '.join(plan.ignored)}")
    return 0


def _add_evaluate_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bags", nargs="+", type=Path, metavar="BAG", help="rosbag2 directories")
    _add_replay_input_arguments(parser)
    parser.add_argument("--out", type=Path, default=Path("out/evaluate"), metavar="DIR",
                        help="output directory (default out/evaluate)")
    parser.add_argument("--truth", type=Path, metavar="TRUTH.csv",
                        help="truth CSV (one bag) instead of the bag's /truth/state")
    parser.add_argument("--jobs", type=int, metavar="N",
                        help="parallel processes (default: the CPU count)")
    _add_dask_arguments(parser, "instead of --jobs processes")


def _add_dask_arguments(parser: argparse.ArgumentParser, note: str = "") -> None:
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--workers", type=int, metavar="N",
                       help=f"Dask LocalCluster of N single-threaded worker processes {note}"
                       .rstrip())
    group.add_argument("--scheduler", metavar="ADDRESS",
                       help="run on the existing Dask cluster of this scheduler "
                       "(tcp://HOST:8786; its workers need roll_predictor installed)")


def _run_evaluate(args: argparse.Namespace) -> int:
    from .bag.evaluate import evaluate_bags, format_table, jobs_for, write_summary
    from .bag.plan import load_parameters

    flat = load_parameters(args.params)
    jobs = jobs_for(args.bags, flat, args.remap, args.out, args.fast,
                    args.truth and str(args.truth))
    if args.workers is not None or args.scheduler is not None:
        if args.jobs is not None:
            raise ValueError("--jobs (processes) and --workers / --scheduler (Dask) exclude "
                             "each other")
        from .survey.distribute import evaluate_on_dask

        summaries = evaluate_on_dask(jobs, args.workers, args.scheduler)
    else:
        summaries = evaluate_bags(jobs, args.jobs)
    print(format_table(summaries))
    for path in write_summary(summaries, args.out):
        print(f"wrote {path}")
    for summary in summaries:
        print(f"wrote {summary['csv']} and {summary['plot']}")
    return 0


def _add_survey_arguments(parser: argparse.ArgumentParser) -> None:
    from .survey.summary import SurveyConfig

    defaults = SurveyConfig()
    parser.add_argument("inputs", nargs="+", type=Path, metavar="BAG_OR_DIR",
                        help="rosbag2 directories, or folders searched for them recursively")
    parser.add_argument("--params", action="append", default=[], type=Path,
                        metavar="FILE.yaml", help="ROS params YAML for the node, repeatable "
                        "(applied in order)")
    parser.add_argument("--remap", action="append", default=[], metavar="FROM:=TO",
                        help="read bag topic FROM as TO (repeatable)")
    _add_dask_arguments(parser, "(default: one per core)")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="output directory; a rerun into it skips the bags done")
    parser.add_argument("--top", type=int, default=defaults.top, metavar="N",
                        help=f"riskiest manoeuvres plotted (default {defaults.top})")
    parser.add_argument("--manoeuvre-ay", type=float, default=defaults.manoeuvre_ay,
                        metavar="M_PER_S2", help="a manoeuvre is where the estimated |a_y| is "
                        f"at least this (default {defaults.manoeuvre_ay})")


def _run_survey(args: argparse.Namespace) -> int:
    from .bag.plan import load_parameters
    from .survey.runner import survey
    from .survey.summary import SurveyConfig

    config = SurveyConfig(top=args.top, manoeuvre_ay=args.manoeuvre_ay)
    outcome = survey(args.inputs, load_parameters(args.params), args.out, args.remap, config,
                     args.workers, args.scheduler)
    total = outcome.fleet["totals"]
    print(f"surveyed {len(outcome.surveyed)} bags, skipped {len(outcome.skipped)} done "
          f"earlier; {total['bags_ok']} of {total['bags']} complete: "
          f"{total['driving_time'] / 3600:.2f} truck-hours, {total['distance'] / 1000:.1f} km "
          f"in {outcome.wall_time:.1f} s")
    for rate in outcome.fleet["rates"]:
        print(f"{rate['name']} warnings: {rate['events']} ({rate['per_1000km']:.2f} per "
              f"1000 km, {rate['per_hour']:.3f} per hour)")
    for failed in outcome.fleet["failed"]:
        print(f"failed {failed['bag']} ({failed['path']}): {failed['reason']}")
    print(f"wrote {args.out / 'index.html'} and the tables beside it")
    return 0


def _add_identify_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("inputs", nargs="+", metavar="BAG", type=Path,
                        help="rosbag2 directories (node topics) or plant CSV directories")
    add_vehicle_arguments(parser)
    parser.add_argument("--fix", action="append", default=[], metavar="NAME=VALUE",
                        help="give a vehicle parameter (SI units) instead of fitting or "
                        "taking it from the preset; repeatable")
    parser.add_argument("--fit", metavar="NAME,...", default=",".join(DEFAULT_FIT),
                        help=f"parameters to fit, among {list(FITTABLE)} (default: %(default)s)")
    parser.add_argument("--params", action="append", default=[], type=Path, metavar="FILE",
                        help="node params YAML for reading bags (steering.offset/ratio, "
                        "imu.rotation) and the IMU's mounting (imu.mounting, imu.lever_arm, "
                        "imu.cab_roll_gradient); repeatable")
    parser.add_argument("-o", "--output", type=Path, metavar="vehicle.yaml",
                        help="write the identified vehicle as a ROS params YAML")
    parser.add_argument("--plot", type=Path, metavar="FILE.png",
                        help="write measured against fitted yaw rate, a_y and roll rate")
    parser.add_argument("--allow-unidentified", action="store_true",
                        help="exit 0 and write -o even when no parameter could be identified "
                        "(the output is then the base vehicle)")


def _not_identified(result: Any) -> str:
    """One line: which fitted parameters could not be identified, why, and what to do."""
    reasons: dict[str, list[str]] = {}
    for p in result.parameters:
        reasons.setdefault(p.reason or "not identifiable", []).append(p.name)
    if not reasons:
        return ("nothing to fit: every --fit parameter is given with --fix; pass "
                "--allow-unidentified to write the base vehicle with them")
    why = "; ".join(f"{', '.join(names)}: {reason}" for reason, names in reasons.items())
    gradient = getattr(result, "roll_gradient", None)
    if gradient is not None and not gradient.identifiable:
        why += f"; roll gradient: {gradient.reason}"
    return (f"nothing identified ({why}); record turns or lane changes, or pass "
            "--allow-unidentified to write the base vehicle")


def _run_identify(args: argparse.Namespace) -> int:
    from .identify import IdentifyConfig, identify, load_recording, parse_assignments
    from .model.vehicle import save_yaml
    from .params import configs_from_parameters, flat_parameters_from_yaml

    base, source = vehicle_from_args(args)
    mounting = configs_from_parameters(flat_parameters_from_yaml(args.params)).estimator.mounting
    config = IdentifyConfig(fit=tuple(n.strip() for n in args.fit.split(",") if n.strip()),
                            mounting=mounting)
    fixed = parse_assignments(args.fix)
    recordings = [load_recording(path, args.params) for path in args.inputs]
    result = identify(recordings, base, config, fixed)
    print(f"base vehicle: {source}")
    print(result.format_table())
    if not any(p.identifiable for p in result.parameters) and not args.allow_unidentified:
        print(f"{PROG} identify: error: {_not_identified(result)}; nothing written",
              file=sys.stderr)
        return EXIT_NOT_IDENTIFIED
    if args.output is not None:
        save_yaml(result.vehicle, args.output)
        print(f"wrote {args.output}")
    if args.plot is not None:
        if result.trace is None:
            print("no plot: nothing was fitted")
        else:
            from .plots import identification_figure

            print(f"wrote {identification_figure(result.trace, args.plot)}")
    return 0


#: Registered subcommands, in help order.
COMMANDS: list[Command] = [
    Command("analyze", "matrices, coupling terms, steady-state gains, modes and paper figures "
            "of the linear 3-DOF model", _add_analyze_arguments, _run_analyze),
    Command("simulate", "simulate a scenario on the truth plant and write a rosbag2 with the "
            "node's inputs and the truth", _add_simulate_arguments, _run_simulate),
    Command("replay", "run the node (or, with --fast, its core) over a rosbag2 and write one "
            "CSV row per filter step", _add_replay_arguments, _run_replay),
    Command("evaluate", "replay rosbag2s and score estimates and warnings against the truth",
            _add_evaluate_arguments, _run_evaluate),
    Command("survey", "replay a fleet's rosbag2s through the core on Dask: per-bag results, "
            "warning rates, riskiest manoeuvres, tables and an HTML report",
            _add_survey_arguments, _run_survey),
    Command("identify", "fit cornering and roll stiffness (and what else the data identify) "
            "from recorded driving; write a vehicle params YAML", _add_identify_arguments,
            _run_identify),
]


def build_parser(commands: Sequence[Command] = tuple(COMMANDS)) -> argparse.ArgumentParser:
    """Argument parser with one subparser per registered command."""
    parser = argparse.ArgumentParser(prog=PROG, description="Heavy-truck rollover prediction "
                                     "with the 3-DOF yaw-roll model of Takano et al. (2003).")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in commands:
        child = sub.add_parser(command.name, help=command.help, description=command.help)
        command.add_arguments(child)
        child.set_defaults(run=command.run, command_name=command.name)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``roll-predictor`` with ``argv`` (default ``sys.argv[1:]``); return the exit status."""
    parser = build_parser(COMMANDS)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # usage error or --help: argparse already printed the message
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    try:
        return args.run(args)
    except INPUT_ERRORS as exc:
        message = " ".join(str(exc).split())  # exactly one line
        print(f"{PROG} {args.command_name}: error: {message}", file=sys.stderr)
        return EXIT_USAGE
