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
from typing import Callable, Sequence

import yaml

from . import __version__
from .vehicle import DEFAULT_PRESET, PRESETS, VehicleParams, load_yaml, preset

PROG = "roll-predictor"

#: Exit status for invalid user input (as argparse uses for usage errors).
EXIT_USAGE = 2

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
    from .analysis import analyze, format_report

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


#: Registered subcommands, in help order.
COMMANDS: list[Command] = [
    Command("analyze", "matrices, coupling terms, steady-state gains, modes and paper figures "
            "of the linear 3-DOF model", _add_analyze_arguments, _run_analyze),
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
