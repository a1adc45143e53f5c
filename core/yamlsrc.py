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

import math
import os
import re
import stat
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, NoReturn, TypeVar

import pydantic
import yaml

from iauv import limits
from iauv.errors import ConfigError, InputError
from iauv.numbers import first_out_of_range, out_of_range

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
_MERGE_TAG = "tag:yaml.org,2002:merge"
_INT_TAG = "tag:yaml.org,2002:int"
#: Integers are limited to what an int64 holds (seeds go up to 2^63); more digits are a mistake or an
#: attack (a 400-digit integer given for a float overflows it).
_MAX_INT = 2**63
_MAX_INT_DIGITS = 25


class _LimitedLoader(yaml.SafeLoader):
    """PyYAML's safe loader held to the limits of :mod:`iauv.limits` while it reads.

    Flow nesting (``[[[[...``) is refused by the scanner, which otherwise looks ahead over every open
    bracket (quadratic time); block nesting, the alias count and the expanded size are checked as each
    node is composed. The size of a node counts an alias as the full size of what it stands for, so an
    alias bomb is refused as soon as one anchored node is too big, long before anything is expanded."""

    def __init__(self, text: str) -> None:
        super().__init__(text)
        self._depth = 0
        self._aliases = 0
        self._sizes: dict[int, int] = {}

    def _refuse(self, problem: str, mark: Any) -> NoReturn:
        raise yaml.composer.ComposerError(None, None, problem, mark)

    def fetch_flow_collection_start(self, TokenClass: Any) -> None:
        if self.flow_level >= limits.MAX_YAML_DEPTH:
            self._refuse(f"nesting deeper than {limits.MAX_YAML_DEPTH} levels", self.get_mark())
        super().fetch_flow_collection_start(TokenClass)

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > limits.MAX_YAML_ALIASES:
                self._refuse(f"more than {limits.MAX_YAML_ALIASES} aliases", self.peek_event().start_mark)
        self._depth += 1
        if self._depth > limits.MAX_YAML_DEPTH:
            self._refuse(f"nesting deeper than {limits.MAX_YAML_DEPTH} levels", self.peek_event().start_mark)
        try:
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
        if id(node) not in self._sizes:
            if isinstance(node, yaml.MappingNode):
                size = 1 + sum(self._sizes.get(id(k), 1) + self._sizes.get(id(v), 1) for k, v in node.value)
            elif isinstance(node, yaml.SequenceNode):
                size = 1 + sum(self._sizes.get(id(item), 1) for item in node.value)
            else:
                size = 1
            if size > limits.MAX_YAML_NODES:
                self._refuse(f"the document expands to more than {limits.MAX_YAML_NODES} nodes "
                             f"(aliases included)", node.start_mark)
            self._sizes[id(node)] = size
        return node


def _scalar(node: yaml.ScalarNode, loader: yaml.SafeLoader, doc: SourcedYaml,
            error: type[InputError]) -> Any:
    if node.tag == _INT_TAG and len(node.value) > _MAX_INT_DIGITS:
        line, col = _mark(node)
        raise error(f"integer with {len(node.value)} characters is too large", file=doc.file,
                    line=line, column=col)
    value = loader.construct_object(node, deep=True)
    problem = None
    if isinstance(value, float) and not math.isfinite(value):
        problem = f"non-finite number '{node.value}' (numbers must be finite)"
    elif isinstance(value, int) and not isinstance(value, bool) and not -_MAX_INT <= value < _MAX_INT:
        problem = f"integer {node.value} is out of range (|n| < 2^63)"
    elif isinstance(value, str) and _BAD_CHARS.search(value):
        problem = "text with a NUL, control, surrogate or bidirectional-override character"
    if problem:
        line, col = _mark(node)
        raise error(problem, file=doc.file, line=line, column=col)
    return value


#: The Unicode bidirectional embeddings, overrides and isolates (U+202A-U+202E, U+2066-U+2069), as a
#: regular-expression character range: they make a name or a reason print in another order than it is
#: stored (the "Trojan Source" class of CVE-2021-42574). Refused here and in logs (tools/logcheck.py).
BIDI_OVERRIDES = "\u202a-\u202e\u2066-\u2069"
# Control characters could drive the terminal that prints a name, and surrogates do not encode.
_BAD_CHARS = re.compile(f"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f-\x9f{BIDI_OVERRIDES}\ud800-\udfff]")


class _Converter:
    """Builds plain data from a composed node tree, recording every node's mark under its path."""

    def __init__(self, loader: yaml.SafeLoader, doc: SourcedYaml, error: type[InputError]) -> None:
        self.loader, self.doc, self.error = loader, doc, error
        self.explicit: dict[int, frozenset[int]] = {}   # mapping node -> ids of its own (unmerged) keys

    def convert(self, node: yaml.Node, path: Path_) -> Any:
        doc, error = self.doc, self.error
        doc.marks[path] = _mark(node)
        plain = _PLAIN_TAGS.get(type(node))
        if plain is not None and node.tag != plain:   # e.g. '!!python/object:os.system {}': never a dict
            line, col = _mark(node)
            raise error(f"invalid YAML: tag '{node.tag}' is not allowed", file=doc.file, line=line,
                        column=col)
        if isinstance(node, yaml.MappingNode):
            return self._mapping(node, path)
        if isinstance(node, yaml.SequenceNode):
            return [self.convert(item, path + (i,)) for i, item in enumerate(node.value)]
        return _scalar(node, self.loader, doc, error)

    def _mapping(self, node: yaml.MappingNode, path: Path_) -> dict[Any, Any]:
        doc, error = self.doc, self.error
        if id(node) not in self.explicit:     # an aliased mapping is visited again, already flattened
            self.explicit[id(node)] = frozenset(id(k) for k, _ in node.value if k.tag != _MERGE_TAG)
            self.loader.flatten_mapping(node)  # resolves YAML merge keys (<<): merged keys come first
        explicit = self.explicit[id(node)]
        out: dict[Any, Any] = {}
        own: set[Any] = set()
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                line, col = _mark(key_node)
                raise error("mapping keys must be plain scalars", file=doc.file, line=line, column=col)
            key = _scalar(key_node, self.loader, doc, error)
            if not isinstance(key, (str, int, float, bool)) or key is None:
                line, col = _mark(key_node)
                raise error("mapping keys must be plain scalars", file=doc.file, line=line, column=col)
            if id(key_node) in explicit:
                if key in own:
                    line, col = _mark(key_node)
                    raise error(f"duplicate key '{key}'", file=doc.file, line=line, column=col)
                own.add(key)
            # Merged keys come first, earlier merge sources last: the last one written wins, so an
            # explicit key overrides a merged one and the first mapping of '<<: [*a, *b]' wins (YAML merge).
            doc.key_marks[path + (key,)] = _mark(key_node)
            out[key] = self.convert(value_node, path + (key,))
        return out


def parse_yaml(text: str, file: str | Path, *, error: type[InputError] = InputError) -> SourcedYaml:
    """Parse one YAML document from ``text``; raise ``error`` with file:line:col on any problem.

    The limits of :mod:`iauv.limits` (size, nesting, aliases, expanded nodes) are checked first, on the
    event stream, so a hostile document is refused before it is built."""
    doc = SourcedYaml(data=None, file=str(file))
    if len(text) > limits.MAX_FILE_BYTES:
        raise error(f"the text is {len(text)} characters; files are limited to {limits.MAX_FILE_BYTES} "
                    f"bytes", file=doc.file, line=1, column=1)
    loader = None
    try:
        loader = _LimitedLoader(text)
        node = loader.get_single_node()
        if node is None:
            raise error("the file is empty; expected a mapping", file=doc.file, line=1, column=1)
        doc.data = _Converter(loader, doc, error).convert(node, ())
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        problem = exc.problem or exc.context or "invalid YAML"
        line, col = (mark.line + 1, mark.column + 1) if mark else (None, None)
        raise error(f"invalid YAML: {problem}", file=doc.file, line=line, column=col) from None
    except yaml.reader.ReaderError as exc:  # a character YAML does not allow (NUL, control, ...)
        line, col = _position(text, exc.position)
        raise error(f"invalid YAML: character #x{exc.character:04x} is not allowed", file=doc.file,
                    line=line, column=col) from None
    except yaml.YAMLError as exc:
        raise error(f"invalid YAML: {exc}".splitlines()[0], file=doc.file, line=1, column=1) from None
    except (ValueError, TypeError, OverflowError) as exc:  # e.g. a malformed timestamp scalar
        raise error(f"invalid YAML value: {exc}", file=doc.file, line=1, column=1) from None
    except RecursionError:  # unreachable within MAX_YAML_DEPTH; kept so it can never become a traceback
        raise error("YAML nested too deeply", file=doc.file, line=1, column=1) from None
    finally:
        if loader is not None:
            loader.dispose()
    if not isinstance(doc.data, dict):
        kind = type(doc.data).__name__ if doc.data is not None else "null"
        line, col = doc.mark(())
        raise error(f"expected a mapping at the top of the file, got {kind}", file=doc.file,
                    line=line, column=col)
    return doc


def _position(text: str, index: int) -> tuple[int, int]:
    before = text[:index]
    return before.count("\n") + 1, index - (before.rfind("\n") + 1) + 1


def read_text(path: str | Path, *, error: type[InputError] = InputError,
              max_bytes: int = limits.MAX_FILE_BYTES) -> str:
    """Read a UTF-8 text file given by a user: a regular file (a FIFO or a device is refused without
    blocking), at most ``max_bytes`` long (refused before it is read whole)."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise error("no such file", file=path) from None
    except IsADirectoryError:
        raise error("is a directory, not a file", file=path) from None
    except (OSError, ValueError) as exc:   # ValueError: a NUL in the name
        raise error(f"cannot open file: {getattr(exc, 'strerror', None) or exc}", file=path) from None
    info = os.fstat(fd)     # before fdopen, which refuses a directory with an OSError of its own
    if not stat.S_ISREG(info.st_mode):
        os.close(fd)
        if stat.S_ISDIR(info.st_mode):
            raise error("is a directory, not a file", file=path)
        raise error("is not a regular file (a FIFO, socket or device)", file=path)
    with os.fdopen(fd, "rb") as stream:
        if info.st_size > max_bytes:
            raise error(f"the file is {info.st_size} bytes; files are limited to {max_bytes} bytes",
                        file=path, line=1, column=1)
        try:
            data = stream.read(max_bytes + 1)
        except OSError as exc:
            raise error(f"cannot read file: {exc.strerror}", file=path) from None
    if len(data) > max_bytes:
        raise error(f"the file is larger than {max_bytes} bytes", file=path, line=1, column=1)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        column = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise error("the file is not valid UTF-8", file=path, line=line, column=column) from None


def load_yaml(path: str | Path, *, error: type[InputError] = InputError) -> SourcedYaml:
    """Read and parse a YAML file; a missing, unreadable, oversized or non-regular file is an ``error``."""
    return parse_yaml(read_text(path, error=error), path, error=error)


def pydantic_message(err: dict[str, Any]) -> str:
    """The sentence of one pydantic error: a validator's own words without pydantic's "Value error, ", and
    a hint where the value is text that reads as a number (YAML 1.1 takes a number with an exponent for a
    string unless it has a '.' in the mantissa and a sign in the exponent: ``1e-3`` and ``1.0e8`` are
    text, ``1.0e-3`` and ``1.0e+8`` numbers)."""
    if err["type"] == "value_error" and (err.get("ctx") or {}).get("error") is not None:
        msg = str(err["ctx"]["error"])
    else:
        msg = str(err["msg"])
    value = err.get("input")
    if isinstance(value, str) and len(value) < 40 and "e" in value.lower():
        try:
            number = float(value)
        except ValueError:
            return msg
        if math.isfinite(number):
            msg += (f" (YAML reads {value} as text: write a '.' in the number and a sign after the 'e', "
                    f"as in 1.0e-3 or 1.0e+8)")
    return msg


# The tags pydantic puts in an error's location for the member of a union that failed: not keys of the file.
_UNION_TAGS = frozenset(("int", "float", "str", "literal['forever']", "constrained-int"))
_BOUNDS = {"greater_than_equal": (">=", "ge"), "greater_than": (">", "gt"),
           "less_than_equal": ("<=", "le"), "less_than": ("<", "lt")}


def describe(err: dict[str, Any], *, name_parent: bool = True) -> str:
    """One readable phrase for one pydantic error: ``'attempts' must be >= 1``, ``unknown key 'x' in
    'current'`` (the mapping named only with ``name_parent``: where the caller says no more)."""
    loc = [str(p) for p in err["loc"] if not (isinstance(p, str) and p.startswith("function-"))]
    loc = [p for p in loc if p not in _UNION_TAGS]
    where = ".".join(loc)
    kind = err["type"]
    if kind == "extra_forbidden":
        parent = f" in '{'.'.join(loc[:-1])}'" if name_parent and len(loc) > 1 else ""
        return f"unknown key '{loc[-1]}'{parent}"
    if kind == "missing":
        return f"missing required key '{where}'"
    if kind in _BOUNDS:
        symbol, name = _BOUNDS[kind]
        return f"'{where}' must be {symbol} {(err.get('ctx') or {}).get(name)}"
    msg = pydantic_message(err)
    return f"'{where}': {msg}" if where else msg


def validation_error(exc: pydantic.ValidationError, doc: SourcedYaml, error: type[InputError],
                     prefix: Sequence[str | int] = ()) -> InputError:
    """Turn the first problem pydantic found into a located one-line ``error``."""
    return validation_errors(exc, doc, error, prefix)[0]


def validation_errors(exc: pydantic.ValidationError, doc: SourcedYaml, error: type[InputError],
                      prefix: Sequence[str | int] = ()) -> list[InputError]:
    """Every problem pydantic found, each as a located one-line ``error``, in pydantic's order."""
    out = []
    for problem in exc.errors(include_url=False):
        loc = tuple(prefix) + tuple(problem["loc"])
        line, col = doc.mark(loc, key=problem["type"] == "extra_forbidden")
        out.append(error(describe(problem), file=doc.file, line=line, column=col))
    return out


def problems(model: type[pydantic.BaseModel], doc: SourcedYaml, *, error: type[InputError] = InputError,
             data: Any = None, prefix: Sequence[str | int] = (), limit: int) -> list[InputError]:
    """What :func:`validate` would refuse, all of it (up to ``limit``): every number out of its range, then
    every problem pydantic finds at the places not already reported. Empty when ``data`` validates."""
    data = doc.data if data is None else data
    found: list[InputError] = []
    where_found = set()
    for where, message in out_of_range(data):
        if len(found) >= limit:
            return found
        found.append(doc.error(error, message, (*prefix, *where)))
        where_found.add(tuple(where))
    try:
        model.model_validate(data, strict=True)
    except pydantic.ValidationError as exc:
        for problem, located in zip(exc.errors(include_url=False),
                                    validation_errors(exc, doc, error, prefix), strict=True):
            loc = tuple(problem["loc"])
            if any(loc[:len(w)] == w or w[:len(loc)] == loc for w in where_found):
                continue          # the same place as a number already reported
            found.append(located)
    return found[:limit]


def validate(model: type[M], doc: SourcedYaml, *, error: type[InputError] = InputError,
             data: Any = None, prefix: Sequence[str | int] = ()) -> M:
    """Validate ``doc.data`` (or ``data``, found at ``prefix`` in the file) against a pydantic ``model``.

    Validation is strict (``true`` is not a number, ``'5'`` is not a duration) and every number must be
    within the magnitude its unit allows (:mod:`iauv.numbers`)."""
    data = doc.data if data is None else data
    problem = first_out_of_range(data)
    if problem is not None:
        where, message = problem
        raise doc.error(error, message, (*prefix, *where))
    try:
        return model.model_validate(data, strict=True)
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
