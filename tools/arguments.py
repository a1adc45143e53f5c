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


def port(text: str) -> int:
    """A TCP port to listen on: 0 (a free one the system chooses) to 65535."""
    try:
        value = int(text, 10)
    except ValueError:
        value = -1
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"invalid port '{text}': expected a whole number in [0, 65535]")
    return value
