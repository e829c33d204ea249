"""Arguments and output helpers shared by the subcommands.

    add_scenario_args(parser)          # SCENARIO positional and --set
    sc = scenario_from_args(args)
"""

from __future__ import annotations

import argparse
import sys

from ..scenario import Scenario, load_scenario, preset_names

SCENARIO_HELP = (
    "a scenario .toml file or a preset name ({presets}); default: report. Keys a file "
    "leaves out take the report preset's values."
)


def add_scenario_args(p: argparse.ArgumentParser) -> None:
    """The SCENARIO positional and the repeatable --set section.key=value."""
    p.add_argument("scenario", nargs="?", default="report", metavar="SCENARIO",
                   help=SCENARIO_HELP.format(presets=", ".join(preset_names())))
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="SECTION.KEY=VALUE",
                   help="override a scenario key with a TOML literal, e.g. --set "
                   "initial.omega=[0,3,0] or --set sim.euler_convention=\"zyx\"; repeatable")


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """Load and validate the scenario named on the command line."""
    return load_scenario(args.scenario, args.overrides)


def add_engine_args(p: argparse.ArgumentParser, default: str = "mujoco") -> None:
    """--engine and --integrator (checked against sheetmj.engines.INTEGRATORS)."""
    from ..engines import INTEGRATORS

    lines = ", ".join(f"{e} ({'/'.join(i)})" for e, i in INTEGRATORS.items())
    p.add_argument("--engine", default=default, metavar="ENGINE",
                   help=f"engine and its integrators: {lines}; default: {default}")
    p.add_argument("--integrator", default=None, metavar="NAME",
                   help="integrator of the engine; default: the engine's first (euler)")


def info(msg: str, quiet: bool = False) -> None:
    """A line of progress on stderr, unless quiet."""
    if not quiet:
        print(msg, file=sys.stderr)
