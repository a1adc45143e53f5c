"""The behaviour registry: the one place where a behaviour gets its mission-file name.

A behaviour class derives from :class:`behaviours.base.IauvBehaviour`, carries a pydantic ``Params`` model
and is registered under the name mission files use::

    @register_behaviour("wait")
    class Wait(IauvBehaviour):
        class Params(BaseModel):
            duration_s: float = Field(gt=0, description="How long to wait (s).")

The built-in behaviour modules are listed in :data:`BUILTIN_MODULES` and imported on first use of the
registry. A listed module that does not exist yet is skipped; any other import error in it is raised.
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Callable
from typing import TypeVar

import pydantic

from iauv.behaviours.base import IauvBehaviour

#: Modules whose behaviours are registered by importing them.
BUILTIN_MODULES: tuple[str, ...] = (
    "iauv.behaviours.common", "iauv.behaviours.docking", "iauv.behaviours.manipulation",
    "iauv.behaviours.search",
)

#: Keys a behaviour may not be called because the mission language uses them.
RESERVED_NAMES = frozenset({
    "sequence", "reactive_sequence", "selector", "reactive_selector", "parallel",
    "retry", "timeout", "guard", "inverter", "force_success", "force_failure", "repeat", "once", "try",
    "condition", "call", "name", "phase", "on_failure",
})

_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
_REGISTRY: dict[str, type[IauvBehaviour]] = {}
_loaded = False

B = TypeVar("B", bound=type[IauvBehaviour])


def register_behaviour(name: str) -> Callable[[B], B]:
    """Class decorator: make ``cls`` available to mission files as ``name``."""

    def decorate(cls: B) -> B:
        if not (isinstance(cls, type) and issubclass(cls, IauvBehaviour)):
            raise TypeError(f"@register_behaviour('{name}'): {cls!r} does not derive from IauvBehaviour")
        if not _NAME.match(name):
            raise ValueError(f"behaviour name '{name}' must be lower_snake_case")
        if name in RESERVED_NAMES:
            raise ValueError(f"behaviour name '{name}' is a keyword of the mission language")
        params = getattr(cls, "Params", None)
        if not (isinstance(params, type) and issubclass(params, pydantic.BaseModel)):
            raise TypeError(f"behaviour '{name}' needs a pydantic 'Params' model")
        existing = _REGISTRY.get(name)
        if existing is not None and existing.__qualname__ != cls.__qualname__:
            raise ValueError(f"behaviour name '{name}' is already taken by {existing.__qualname__}")
        cls.registered_name = name
        _REGISTRY[name] = cls
        return cls

    return decorate


def load_builtin_modules() -> None:
    """Import every module of :data:`BUILTIN_MODULES` once (a module not yet written is skipped)."""
    global _loaded
    if _loaded:
        return
    for module in BUILTIN_MODULES:
        try:
            importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name != module:  # the module exists but something it imports does not: a real error
                raise
    _loaded = True


def behaviours() -> dict[str, type[IauvBehaviour]]:
    """Every registered behaviour, by mission-file name, sorted by name."""
    load_builtin_modules()
    return dict(sorted(_REGISTRY.items()))


def get(name: str) -> type[IauvBehaviour] | None:
    load_builtin_modules()
    return _REGISTRY.get(name)


def describe(name: str) -> dict:
    """Name, summary and parameters (type, default, description) of one behaviour, as JSON-able data."""
    cls = behaviours()[name]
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


def _type_name(annotation: object) -> str:
    if isinstance(annotation, type):
        return annotation.__name__
    return str(annotation).replace("typing.", "")
