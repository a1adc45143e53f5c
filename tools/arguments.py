"""Command-line argument parsing shared by the ``iauv`` sub-commands: a parser whose errors are the
project's one-line input errors (exit 2, no traceback), and the value types of seeds and durations."""

from __future__ import annotations

import argparse
from typing import NoReturn

from iauv.errors import CommandLineError
from iauv.numbers import UNIT_BOUNDS


class Parser(argparse.ArgumentParser):
    """An ``argparse`` parser that raises :class:`iauv.errors.CommandLineError` instead of exiting."""

    def error(self, message: str) -> NoReturn:
        raise CommandLineError(f"{self.prog}: {message}")


def seed(text: str) -> int:
    """A run seed: a whole number in [0, 2^63)."""
    try:
        value = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid seed '{text}': expected a whole number >= 0") from None
    if value < 0 or value >= 2**63:
        raise argparse.ArgumentTypeError(f"invalid seed '{text}': expected a whole number in [0, 2^63)")
    return value


def positive_seconds(text: str) -> float:
    """A duration in seconds: > 0 and within the bound of durations (:data:`iauv.numbers.UNIT_BOUNDS`)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid duration '{text}': expected seconds > 0") from None
    if not (0 < value <= UNIT_BOUNDS["s"]):
        raise argparse.ArgumentTypeError(f"invalid duration '{text}': expected seconds in (0, "
                                         f"{UNIT_BOUNDS['s']:g}]")
    return value


def mission_time_s(text: str) -> float:
    """A mission time in seconds: >= 0 and within the bound of durations."""
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not (0 <= value <= UNIT_BOUNDS["s"]):
        raise argparse.ArgumentTypeError(f"invalid mission time '{text}': expected seconds in [0, "
                                         f"{UNIT_BOUNDS['s']:g}]")
    return value


#: The range of a pace (mission time per wall-clock time): from a thousandth of real time (a 0.1 s tick
#: every 100 s) to a million times it; beyond, a run would sleep for ages or the pacing's arithmetic
#: leaves the clock's range.
MIN_TIME_FACTOR, MAX_TIME_FACTOR = 1e-3, 1e6


def time_factor(text: str, *, what: str = "rate", zero: str | None = None) -> float:
    """A pace (``--rate``, ``--speed``): mission seconds per wall-clock second in [1e-3, 1e6]; 0 too when
    ``zero`` says what it means."""
    expected = (f"expected mission seconds per wall-clock second in [{MIN_TIME_FACTOR:g}, "
                f"{MAX_TIME_FACTOR:g}] (1 = real time{', 0 = ' + zero if zero else ''})")
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid {what} '{text}': {expected}") from None
    if (value == 0 and zero) or MIN_TIME_FACTOR <= value <= MAX_TIME_FACTOR:
        return value
    raise argparse.ArgumentTypeError(f"invalid {what} '{text}': {expected}")


def port(text: str) -> int:
    """A TCP port to listen on: 0 (a free one the system chooses) to 65535."""
    try:
        value = int(text, 10)
    except ValueError:
        value = -1
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"invalid port '{text}': expected a whole number in [0, 65535]")
    return value
