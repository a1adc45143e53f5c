"""One family of errors for bad user input.

Everything a user hands to iauv (a mission file, a scenario, a configuration file, a command-line value)
is checked, and every problem found is raised as an :class:`InputError` that carries where it is: the file,
line and column where there is one. The command line prints ``str(error)``, one line, and exits 2; it never
shows a traceback for these.

>>> err = MissionError("retry: 'attempts' must be >= 1", file="dock.yaml", line=14, column=9)
>>> str(err)
"dock.yaml:14:9: retry: 'attempts' must be >= 1"
"""

from __future__ import annotations

from pathlib import Path


class InputError(Exception):
    """Bad input from a user, with its location. ``str()`` gives ``file:line:col: message``."""

    def __init__(
        self,
        message: str,
        *,
        file: str | Path | None = None,
        line: int | None = None,
        column: int | None = None,
    ) -> None:
        # Keep it to one line whatever the message: the command line prints exactly one line an error.
        self.message = " ".join(str(message).split())
        self.file = str(file) if file is not None else None
        self.line = line
        self.column = column
        super().__init__(str(self))

    def location(self) -> str:
        parts = [p for p in (self.file, self.line, self.column) if p is not None]
        return ":".join(str(p) for p in parts)

    def __str__(self) -> str:
        where = self.location()
        return f"{where}: {self.message}" if where else self.message


class SeveralErrors(InputError):
    """Mixin for an error that stands for several problems of one file (``iauv check`` reports them all):
    ``str()`` is the first one's, ``errors`` holds them all. Put it before the family's own class:
    ``class MissionErrors(SeveralErrors, MissionError)``."""

    def __init__(self, errors: list[InputError]) -> None:
        first = errors[0]
        super().__init__(first.message, file=first.file, line=first.line, column=first.column)
        self.errors = list(errors)


class ConfigError(InputError):
    """A vehicle, sensor, panel or controller configuration file is malformed."""


class ScenarioError(InputError):
    """A scenario file (start poses, currents, noise, faults) is malformed."""


class MissionError(InputError):
    """A mission file is malformed: YAML, structure, behaviours, parameters, includes."""


class CommandLineError(InputError):
    """A command-line value is out of range or names something that does not exist."""
