"""YAML that remembers where each value came from.

Mission, scenario and configuration files are parsed with PyYAML's safe loader, and every mapping key,
mapping value and sequence item is tagged with its line and column. Validation errors (pydantic's, or our
own) can then point at the exact place in the file::

    doc = load_yaml("missions/dock.yaml", error=MissionError)
    line, column = doc.mark(("tree", "children", 0, "retry", "attempts"))
    model = validate(MissionModel, doc, error=MissionError)

Duplicate keys are an error (PyYAML silently keeps the last one). An empty file and a document that is not
a mapping are errors too, since every iauv file is a mapping at the top.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, TypeVar

import pydantic
import yaml

from iauv.errors import ConfigError, InputError

Path_ = tuple[str | int, ...]
M = TypeVar("M", bound=pydantic.BaseModel)


@dataclass
class SourcedYaml:
    """Plain Python data from a YAML file plus the (line, column) of every node, both 1-based."""

    data: Any
    file: str
    marks: dict[Path_, tuple[int, int]] = field(default_factory=dict)
    key_marks: dict[Path_, tuple[int, int]] = field(default_factory=dict)

    def mark(self, path: Sequence[str | int], *, key: bool = False) -> tuple[int, int]:
        """Line and column of the value at ``path``, or of the closest enclosing node that has one."""
        path = tuple(path)
        table = self.key_marks if key else self.marks
        for n in range(len(path), -1, -1):
            if key and path[:n] in self.key_marks:
                return self.key_marks[path[:n]]
            if path[:n] in self.marks:
                return self.marks[path[:n]]
        del table
        return (1, 1)

    def error(self, error: type[InputError], message: str, path: Sequence[str | int] = (), *,
              key: bool = False) -> InputError:
        line, column = self.mark(path, key=key)
        return error(message, file=self.file, line=line, column=column)


def _mark(node: yaml.Node) -> tuple[int, int]:
    return node.start_mark.line + 1, node.start_mark.column + 1


_PLAIN_TAGS = {yaml.MappingNode: "tag:yaml.org,2002:map", yaml.SequenceNode: "tag:yaml.org,2002:seq"}


def _convert(node: yaml.Node, loader: yaml.SafeLoader, path: Path_, doc: SourcedYaml,
             error: type[InputError]) -> Any:
    doc.marks[path] = _mark(node)
    plain = _PLAIN_TAGS.get(type(node))
    if plain is not None and node.tag != plain:   # e.g. '!!python/object:os.system {}': never a plain dict
        line, col = _mark(node)
        raise error(f"invalid YAML: tag '{node.tag}' is not allowed", file=doc.file, line=line, column=col)
    if isinstance(node, yaml.MappingNode):
        loader.flatten_mapping(node)  # resolves YAML merge keys (<<)
        out: dict[Any, Any] = {}
        for key_node, value_node in node.value:
            key = loader.construct_object(key_node, deep=True)
            if not isinstance(key, (str, int, float, bool)) or key is None:
                line, col = _mark(key_node)
                raise error("mapping keys must be plain scalars", file=doc.file, line=line, column=col)
            if key in out:
                line, col = _mark(key_node)
                raise error(f"duplicate key '{key}'", file=doc.file, line=line, column=col)
            doc.key_marks[path + (key,)] = _mark(key_node)
            out[key] = _convert(value_node, loader, path + (key,), doc, error)
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_convert(item, loader, path + (i,), doc, error) for i, item in enumerate(node.value)]
    return loader.construct_object(node, deep=True)


def parse_yaml(text: str, file: str | Path, *, error: type[InputError] = InputError) -> SourcedYaml:
    """Parse one YAML document from ``text``; raise ``error`` with file:line:col on any problem."""
    doc = SourcedYaml(data=None, file=str(file))
    loader = yaml.SafeLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            raise error("the file is empty; expected a mapping", file=doc.file, line=1, column=1)
        doc.data = _convert(node, loader, (), doc, error)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        problem = exc.problem or exc.context or "invalid YAML"
        line, col = (mark.line + 1, mark.column + 1) if mark else (None, None)
        raise error(f"invalid YAML: {problem}", file=doc.file, line=line, column=col) from None
    except yaml.YAMLError as exc:  # reader errors (bad characters) carry their own position
        line = getattr(exc, "position", None)
        raise error(f"invalid YAML: {exc}".splitlines()[0], file=doc.file,
                    line=1 if line is not None else None) from None
    except (ValueError, TypeError, OverflowError) as exc:  # e.g. a malformed timestamp scalar
        raise error(f"invalid YAML value: {exc}", file=doc.file) from None
    finally:
        loader.dispose()
    if not isinstance(doc.data, dict):
        kind = type(doc.data).__name__ if doc.data is not None else "null"
        line, col = doc.mark(())
        raise error(f"expected a mapping at the top of the file, got {kind}", file=doc.file,
                    line=line, column=col)
    return doc


def load_yaml(path: str | Path, *, error: type[InputError] = InputError) -> SourcedYaml:
    """Read and parse a YAML file; a missing or unreadable file is an ``error`` too."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error("no such file", file=path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"cannot read file: {exc.__class__.__name__}", file=path) from None
    return parse_yaml(text, path, error=error)


def _describe(err: dict[str, Any]) -> str:
    loc = [str(p) for p in err["loc"] if not (isinstance(p, str) and p.startswith("function-"))]
    where = ".".join(loc)
    kind = err["type"]
    if kind == "extra_forbidden":
        return f"unknown key '{loc[-1]}'" + (f" in '{'.'.join(loc[:-1])}'" if len(loc) > 1 else "")
    if kind == "missing":
        return f"missing required key '{where}'"
    msg = err["msg"]
    return f"'{where}': {msg}" if where else msg


def validation_error(exc: pydantic.ValidationError, doc: SourcedYaml, error: type[InputError],
                     prefix: Sequence[str | int] = ()) -> InputError:
    """Turn the first problem pydantic found into a located one-line ``error``."""
    first = exc.errors(include_url=False)[0]
    loc = tuple(prefix) + tuple(first["loc"])
    is_key = first["type"] == "extra_forbidden"
    line, col = doc.mark(loc, key=is_key)
    return error(_describe(first), file=doc.file, line=line, column=col)


def validate(model: type[M], doc: SourcedYaml, *, error: type[InputError] = InputError,
             data: Any = None, prefix: Sequence[str | int] = ()) -> M:
    """Validate ``doc.data`` (or ``data``, found at ``prefix`` in the file) against a pydantic ``model``."""
    try:
        return model.model_validate(doc.data if data is None else data)
    except pydantic.ValidationError as exc:
        raise validation_error(exc, doc, error, prefix) from None


def load_model(model: type[M], path: str | Path, *, error: type[InputError] = InputError) -> M:
    """Load a YAML file and validate it against ``model`` in one step."""
    return validate(model, load_yaml(path, error=error), error=error)


def config_loader(model: type[M], default_path: str | Path, *, section: str | None = None,
                  error: type[InputError] = ConfigError) -> Callable[..., M]:
    """A cached loader of one kind of configuration file: ``load(path=None) -> model``.

    ``path`` None loads ``default_path`` (the packaged file); each file is read and validated once per
    process (the models are frozen, so sharing them is safe). With ``section``, only that top-level key of
    the file is validated, and errors still point into the file::

        load_gains = config_loader(ControllerGains, CONFIG_DIR / "gains.yaml")
    """

    @lru_cache(maxsize=8)
    def cached(path: str) -> M:
        if section is None:
            return load_model(model, path, error=error)
        doc = load_yaml(path, error=error)
        if section not in doc.data:
            raise doc.error(error, f"missing section '{section}'")
        return validate(model, doc, error=error, data=doc.data[section], prefix=(section,))

    def load(path: str | Path | None = None) -> M:
        return cached(str(path or default_path))

    load.__doc__ = f"Load and validate a {model.__name__} file (default: {Path(default_path).name})."
    return load
