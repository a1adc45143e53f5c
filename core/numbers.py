"""Plausible numbers: every number a user writes is finite and within a range its unit makes sensible.

Field models (pydantic, validated in strict mode: no ``true`` for a number, no ``'5'`` for a duration)
state each field's own bounds (``gt=0`` ...). What they cannot state one by one is the *magnitude* beyond
which a value is certainly a mistake or an attack and would overflow the arithmetic downstream (a force of
1e300 N, a range of [-1e308, 1e308] m). Since every quantity's name carries its unit (``timeout_s``,
``force_n``, ``max_surge_mps``, STYLE.md), the bound is taken from the unit suffix of the key that holds
the number, and applies to the number itself or to every number of a list under that key::

    >>> problems = list(out_of_range({"push": {"force_n": 1e9}, "x_range_m": [3.0, -3.0]}))
    >>> [(path, message) for path, message in problems]  # doctest: +NORMALIZE_WHITESPACE
    [(('push', 'force_n'), "'force_n' = 1e+09 is out of range: |value| <= 100000.0 for a value in n"),
     (('x_range_m',), "'x_range_m' must be [low, high] with low <= high, got [3.0, -3.0]")]

Any other number is held to ``|value| <= 1e12``; the YAML reader already refuses ``.inf``, ``.nan`` and
integers beyond int64 (:mod:`iauv.yamlsrc`). The bounds are generous: hundreds of times the largest value
of the bundled configuration for every unit (its largest force is 280 N, its longest time 3600 s).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from typing import Any

#: Largest magnitude of a number by the unit suffix of its key.
UNIT_BOUNDS: dict[str, float] = {
    "s": 1e7,        # about 116 days
    "m": 1e5,        # 100 km
    "m2": 1e4,
    "n": 1e5,
    "nm": 1e5,
    "mps": 100.0,
    "mps2": 1e3,
    "rad": 1e3,      # about 160 turns
    "radps": 1e3,
    "deg": 1e5,
    "hz": 1e3,       # the fastest sensor of the bundled configuration runs at 20 Hz
    "kg": 1e6,
    "kgm2": 1e6,
    "px": 1e6,
}
#: Largest magnitude of any other number.
DEFAULT_BOUND = 1e12
_SUFFIX = re.compile(r"_([a-z0-9]+)$")
_RANGE = re.compile(r"(^|_)(range|uniform)(_[a-z0-9]+)?$")


def bound_for(key: str) -> tuple[float, str | None]:
    """The largest magnitude allowed under ``key`` and the unit it was taken from (None: the default)."""
    match = _SUFFIX.search(key)
    if match and match.group(1) in UNIT_BOUNDS:
        return UNIT_BOUNDS[match.group(1)], match.group(1)
    return DEFAULT_BOUND, None


def is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def out_of_range(data: Any, path: tuple[str | int, ...] = (), key: str = "") -> Iterator[
        tuple[tuple[str | int, ...], str]]:
    """Every (path, message) of a number in ``data`` that is not finite, too large for its unit, or a
    ``[low, high]`` range (a key ending in ``range`` or named ``uniform``) with low > high."""
    if isinstance(data, dict):
        for k, v in data.items():
            yield from out_of_range(v, (*path, k), str(k))
        return
    if isinstance(data, list):
        if (_RANGE.search(key) and len(data) == 2 and all(is_number(v) for v in data)
                and data[0] > data[1]):
            yield path, f"'{key}' must be [low, high] with low <= high, got {data}"
        for i, v in enumerate(data):
            yield from out_of_range(v, (*path, i), key)
        return
    if not is_number(data):
        return
    limit, unit = bound_for(key)
    if isinstance(data, float) and not math.isfinite(data):
        yield path, f"'{key or 'value'}' = {data} is not a finite number"
    elif abs(data) > limit:
        what = f"for a value in {unit}" if unit else "for a number"
        yield path, f"'{key or 'value'}' = {data:.6g} is out of range: |value| <= {limit} {what}"


def first_out_of_range(data: Any, path: tuple[str | int, ...] = (), key: str = "") -> tuple[
        tuple[str | int, ...], str] | None:
    return next(out_of_range(data, path, key), None)
