"""The behaviour registry: the mission-file names of behaviours and their classes.

A :class:`BehaviourRegistry` is an object filled by explicit calls (as BehaviorTree.CPP's factory is): the
built-in behaviours by :func:`iauv.behaviours.catalogue.register_builtin`, a user's own by
:meth:`BehaviourRegistry.register`. A behaviour class derives from
:class:`iauv.behaviours.base.IauvBehaviour` and carries a pydantic ``Params`` model::

    class Wait(IauvBehaviour):
        class Params(BaseModel):
            duration_s: float = Field(gt=0, description="How long to wait (s).")

    default_registry().register("wait", Wait)

Mission files are checked and built against :func:`default_registry` (the built-in behaviours, and what a
user registered there); the module functions :func:`behaviours`, :func:`get` and :func:`describe` read it.
"""

from __future__ import annotations

import re
from functools import lru_cache

import pydantic

from iauv.behaviours.base import IauvBehaviour
from iauv.behaviours.catalogue import register_builtin

#: Keys a behaviour may not be called because the mission language uses them.
RESERVED_NAMES = frozenset({
    "sequence", "reactive_sequence", "selector", "reactive_selector", "parallel",
    "retry", "timeout", "guard", "inverter", "force_success", "force_failure", "repeat", "once", "try",
    "condition", "call", "name", "phase", "on_failure",
})

_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


class BehaviourRegistry:
    """Mission-file names to behaviour classes."""

    def __init__(self) -> None:
        self._classes: dict[str, type[IauvBehaviour]] = {}

    def register(self, name: str, cls: type[IauvBehaviour]) -> type[IauvBehaviour]:
        """Make ``cls`` available to mission files as ``name``; returns ``cls``. Raises TypeError or
        ValueError for a class that is not a behaviour, a bad or reserved name, or a name already taken by
        another class."""
        if not (isinstance(cls, type) and issubclass(cls, IauvBehaviour)):
            raise TypeError(f"register('{name}'): {cls!r} does not derive from IauvBehaviour")
        if not _NAME.match(name):
            raise ValueError(f"behaviour name '{name}' must be lower_snake_case")
        if name in RESERVED_NAMES:
            raise ValueError(f"behaviour name '{name}' is a keyword of the mission language")
        params = getattr(cls, "Params", None)
        if not (isinstance(params, type) and issubclass(params, pydantic.BaseModel)):
            raise TypeError(f"behaviour '{name}' needs a pydantic 'Params' model")
        existing = self._classes.get(name)
        if existing is not None and existing is not cls:
            raise ValueError(f"behaviour name '{name}' is already taken by {existing.__qualname__}")
        cls.registered_name = name
        self._classes[name] = cls
        return cls

    def behaviours(self) -> dict[str, type[IauvBehaviour]]:
        """Every registered behaviour, by mission-file name, sorted by name."""
        return dict(sorted(self._classes.items()))

    def get(self, name: str) -> type[IauvBehaviour] | None:
        return self._classes.get(name)

    def describe(self, name: str) -> dict:
        """Name, summary and parameters (type, default, description) of one behaviour, as JSON-able data."""
        cls = self._classes[name]
        doc = " ".join((cls.__doc__ or "").strip().split("\n\n")[0].split())
        params = {}
        for field_name, info in cls.Params.model_fields.items():
            entry = {
                "type": _type_name(info.annotation),
                "required": info.is_required(),
                "description": info.description or "",
            }
            if not info.is_required():
                default = info.get_default(call_default_factory=True)
                entry["default"] = default if isinstance(default, (int, float, str, bool, list, type(None))) \
                    else repr(default)
            params[field_name] = entry
        return {"name": name, "summary": doc, "module": cls.__module__, "parameters": params}


@lru_cache(maxsize=1)
def default_registry() -> BehaviourRegistry:
    """The registry mission files are checked and built against: the built-in behaviours, and whatever a
    user registers in it."""
    registry = BehaviourRegistry()
    register_builtin(registry)
    return registry


def behaviours() -> dict[str, type[IauvBehaviour]]:
    """Every behaviour of the default registry, by mission-file name, sorted by name."""
    return default_registry().behaviours()


def get(name: str) -> type[IauvBehaviour] | None:
    return default_registry().get(name)


def describe(name: str) -> dict:
    """:meth:`BehaviourRegistry.describe` of the default registry."""
    return default_registry().describe(name)


def _type_name(annotation: object) -> str:
    if isinstance(annotation, type):
        return annotation.__name__
    return str(annotation).replace("typing.", "")
