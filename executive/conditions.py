"""Conditions written as data: a key, a comparison and a value, never code to evaluate.

::

    condition: {key: nav.depth_m, op: "<", value: 20}
    condition: {all: [{key: vehicle.docked, op: "==", value: true},
                      {key: detection.valve.age_s, op: "<", value: 1.0}]}
    condition: {any: [...]}
    condition: {not: {key: blackboard.valve.turned, op: exists}}

Keys (checked when the mission is loaded):

=================================  =================================================================
``nav.x_m`` ``nav.y_m`` ``nav.z_m``  navigation estimate position (NED, m); ``nav.depth_m`` = ``nav.z_m``
``nav.roll_rad`` ... ``nav.yaw_rad``  attitude (rad)
``nav.u_mps`` ``nav.v_mps`` ``nav.w_mps``  body velocity (m/s)
``nav.age_s``                       mission time minus the estimate's time stamp (s)
``nav.landmark_known``              the panel has been mapped (bool)
``vehicle.docked``                  all probes seated (bool)
``detection.<kind>.age_s``          time since the last detection of that kind (``inf`` if never);
                                    kinds: panel, valve, connector, jaw_marker
``detection.<kind>.quality``        quality of the last detection (``0`` if never)
``arm.initialised`` ``arm.jaw_closed``  arm state (bool)
``mission.time_s``                  mission time (s)
``failure.last_reason``             reason code of the most recent failure ("" if none)
``failure.last_node``               node of the most recent failure ("" if none)
``failure.count``                   number of failures recorded so far
``blackboard.<key>``                a value on the run's blackboard (``set_blackboard``, ``retry``)
=================================  =================================================================

Operators: ``==``, ``!=``, ``<``, ``<=``, ``>``, ``>=`` (with ``value``), ``exists`` and ``missing`` (no
``value``; only for ``blackboard.`` keys). A blackboard key that is not set makes every comparison false.
Comparing values of incompatible types (a string with a number) is false as well.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from py_trees.common import Access, Status

from iauv.behaviours.base import MissionContext
from iauv.vehicles.hal import DetectionKind

OPS: dict[str, Callable[[Any, Any], bool]] = {
    "==": operator.eq, "!=": operator.ne, "<": operator.lt, "<=": operator.le, ">": operator.gt,
    ">=": operator.ge,
}
PRESENCE_OPS = ("exists", "missing")
ORDER_OPS = ("<", "<=", ">", ">=")

NAV_KEYS = {
    "x_m": ("position_m", 0), "y_m": ("position_m", 1), "z_m": ("position_m", 2),
    "depth_m": ("position_m", 2), "roll_rad": ("rpy_rad", 0), "pitch_rad": ("rpy_rad", 1),
    "yaw_rad": ("rpy_rad", 2), "u_mps": ("velocity_mps", 0), "v_mps": ("velocity_mps", 1),
    "w_mps": ("velocity_mps", 2),
}
DETECTION_KINDS = {k.value: k for k in DetectionKind}
# Value type of each fixed key: "number", "bool" or "str".
FIXED_KEYS: dict[str, str] = {
    **{f"nav.{k}": "number" for k in NAV_KEYS},
    "nav.age_s": "number", "nav.landmark_known": "bool", "vehicle.docked": "bool",
    "arm.initialised": "bool", "arm.jaw_closed": "bool", "mission.time_s": "number",
    "failure.last_reason": "str", "failure.last_node": "str", "failure.count": "number",
    **{f"detection.{k}.{f}": "number" for k in DETECTION_KINDS for f in ("age_s", "quality")},
}


@dataclass(frozen=True)
class Comparison:
    key: str
    op: str
    value: Any = None


@dataclass(frozen=True)
class AllOf:
    items: tuple[Condition, ...]


@dataclass(frozen=True)
class AnyOf:
    items: tuple[Condition, ...]


@dataclass(frozen=True)
class Not:
    item: Condition


Condition = Comparison | AllOf | AnyOf | Not


def check_comparison(key: str, op: str, value: Any, has_value: bool) -> str | None:
    """Why this comparison is not valid, or None. Used by the loader to reject bad conditions early."""
    if op not in OPS and op not in PRESENCE_OPS:
        return f"unknown op '{op}'; expected one of {', '.join([*OPS, *PRESENCE_OPS])}"
    if key.startswith("blackboard."):
        name = key[len("blackboard."):]
        if not name or any(not part.isidentifier() for part in name.split(".")):
            return f"'{key}': a blackboard key is dot-separated names"
        kind = None
    elif key in FIXED_KEYS:
        kind = FIXED_KEYS[key]
    else:
        close = sorted(k for k in FIXED_KEYS if k.split(".")[0] == key.split(".")[0])
        hint = f"; known {key.split('.')[0]}. keys: {', '.join(close)}" if close else \
            "; keys start with nav., vehicle., detection., arm., mission., failure. or blackboard."
        return f"unknown key '{key}'{hint}"
    if op in PRESENCE_OPS:
        if kind is not None:
            return f"op '{op}' applies only to blackboard. keys"
        if has_value:
            return f"op '{op}' takes no 'value'"
        return None
    if not has_value:
        return f"op '{op}' needs a 'value'"
    is_number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if op in ORDER_OPS and not is_number:
        return f"op '{op}' needs a number 'value', got {type(value).__name__}"
    if kind == "number" and not is_number:
        return f"'{key}' is a number; 'value' must be a number, got {type(value).__name__}"
    if kind == "bool" and not isinstance(value, bool):
        return f"'{key}' is true or false; 'value' must be a boolean"
    if kind == "str" and not isinstance(value, str):
        return f"'{key}' is text; 'value' must be a string"
    return None


class _Missing:
    pass


MISSING = _Missing()


class StateReader:
    """Reads condition keys from the vehicle, the run's report and the run's blackboard."""

    def __init__(self, context: MissionContext, client_name: str, condition: Condition) -> None:
        self.context = context
        self._client = None
        keys = sorted(_blackboard_keys(condition))
        if keys:
            self._client = context.blackboard_client(client_name)
            for key in keys:
                self._client.register_key(key=key, access=Access.READ)

    def read(self, key: str) -> Any:
        head, _, rest = key.partition(".")
        ctx = self.context
        if head == "blackboard":
            assert self._client is not None
            name = rest.replace(".", "/")
            return self._client.get(name) if self._client.exists(name) else MISSING
        if head == "failure":
            last = ctx.report.last_failure
            if rest == "count":
                return len(ctx.report.failures)
            if rest == "last_reason":
                return last.reason if last else ""
            return last.node if last else ""
        if head == "mission":
            return ctx.now_s()
        vehicle = ctx.vehicle
        if vehicle is None:
            raise RuntimeError(f"condition on '{key}' evaluated without a vehicle")
        if head == "nav":
            nav = vehicle.navigation.estimate()
            if rest in NAV_KEYS:
                attr, index = NAV_KEYS[rest]
                return float(getattr(nav, attr)[index])
            if rest == "age_s":
                return ctx.now_s() - nav.t_s
            return nav.landmark is not None
        if head == "vehicle":
            return bool(vehicle.docked())
        if head == "arm":
            state = vehicle.arm.state()
            return bool(state.initialised if rest == "initialised" else state.jaw_closed)
        if head == "detection":
            kind, _, field_name = rest.partition(".")
            detection = vehicle.perception.latest(DETECTION_KINDS[kind])
            if field_name == "age_s":
                return math.inf if detection is None else ctx.now_s() - detection.t_s
            return 0.0 if detection is None else float(detection.quality)
        raise KeyError(key)

    def evaluate(self, condition: Condition) -> bool:
        if isinstance(condition, Comparison):
            actual = self.read(condition.key)
            if condition.op == "exists":
                return actual is not MISSING
            if condition.op == "missing":
                return actual is MISSING
            if actual is MISSING:
                return False
            try:
                return bool(OPS[condition.op](actual, condition.value))
            except TypeError:
                return False
        if isinstance(condition, AllOf):
            return all(self.evaluate(c) for c in condition.items)
        if isinstance(condition, AnyOf):
            return any(self.evaluate(c) for c in condition.items)
        return not self.evaluate(condition.item)


def _blackboard_keys(condition: Condition) -> set[str]:
    if isinstance(condition, Comparison):
        if condition.key.startswith("blackboard."):
            return {condition.key[len("blackboard."):].replace(".", "/")}
        return set()
    if isinstance(condition, Not):
        return _blackboard_keys(condition.item)
    return set().union(*(_blackboard_keys(c) for c in condition.items)) if condition.items else set()


def describe(condition: Condition) -> str:
    """A short readable form: ``nav.depth_m < 20``."""
    if isinstance(condition, Comparison):
        if condition.op in PRESENCE_OPS:
            return f"{condition.key} {condition.op}"
        return f"{condition.key} {condition.op} {condition.value!r}"
    if isinstance(condition, Not):
        return f"not ({describe(condition.item)})"
    joiner = " and " if isinstance(condition, AllOf) else " or "
    return "(" + joiner.join(describe(c) for c in condition.items) + ")"


def status_of(result: bool) -> Status:
    return Status.SUCCESS if result else Status.FAILURE
