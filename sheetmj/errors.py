"""Exceptions raised by sheetmj.

Every error meant for a user derives from :class:`SheetmjError`; the CLI prints its
message on one line and exits with :attr:`SheetmjError.exit_code`.

    try:
        scenario = load_scenario("report", ["sheet.width=-1"])
    except ScenarioError as err:
        print(err)  # sheet.width must be > 0, got -1
"""

from __future__ import annotations


class SheetmjError(Exception):
    """Base class of every error sheetmj reports to a user (exit status 2)."""

    exit_code: int = 2


class ScenarioError(SheetmjError):
    """A scenario file, preset or ``--set`` override is invalid."""


class UsageError(SheetmjError):
    """A command-line argument or API argument is invalid (unknown engine, bad size...)."""


class DivergenceError(SheetmjError):
    """The simulation state turned non-finite or MuJoCo warned (exit status 3).

    ``trajectory`` holds the rows up to the last finite state.
    """

    exit_code = 3

    def __init__(self, message: str, trajectory: object | None = None) -> None:
        super().__init__(message)
        self.trajectory = trajectory


class RenderError(SheetmjError):
    """No OpenGL context could be made, or a video could not be written."""
