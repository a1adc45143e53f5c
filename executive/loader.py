"""Load a mission file into a resolved, validated :class:`executive.model.Mission`.

Everything is checked before anything runs, and every problem is a one-line
:class:`iauv.errors.MissionError` naming file, line and column::

    dock.yaml:14:9: retry: 'attempts' must be >= 1
    dock.yaml:22:11: unknown behaviour or construct 'go_to_approach_waypont'; did you mean
        'go_to_approach_waypoint'?
    dock.yaml:30:24: wait: 'duration_s' (from $settle_s): Input should be a valid number
    dock.yaml:3:5: include '../other/lib.yaml' leaves the mission's folder

What loading does, in order: parse the YAML (safe loader, with marks); validate the file's top level;
read the ``include`` files (relative to the including file, never outside the top mission file's folder
tree, no cycles); resolve the mission parameters (defaults, then overrides); walk the tree, substituting
``$name`` references, expanding ``call`` nodes with their arguments (type-checked against the subtree's
declared parameters), and validating every construct's fields and every behaviour's parameters against the
behaviour's pydantic ``Params`` model.
"""

from __future__ import annotations

import difflib
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import pydantic

from iauv import limits
from iauv.errors import MissionError, SeveralErrors
from iauv.executive import registry
from iauv.executive.conditions import AllOf, AnyOf, Comparison, Condition, Not, check_comparison
from iauv.executive.model import (
    BODY_MODELS,
    COMMON_KEYS,
    CONSTRUCTS,
    REASON_PATTERN,
    LibraryFile,
    Mission,
    MissionFile,
    NodeSpec,
    ParameterDecl,
    SubtreeDef,
    first_error,
)
from iauv.numbers import first_out_of_range
from iauv.yamlsrc import SourcedYaml, describe, load_yaml, parse_yaml

#: ``include: [iauv:lib/docking.yaml]`` names a file of the bundled missions (package ``iauv.missions``).
PACKAGE_PREFIX = "iauv:"
BUNDLED_DIR = Path(str(resources.files("iauv.missions"))).resolve()
_REF = re.compile(r"^\$([A-Za-z_][A-Za-z0-9_]*)$")
_REASON = re.compile(REASON_PATTERN)
Path_ = tuple[str | int, ...]


@dataclass
class _Subtree:
    name: str
    definition: SubtreeDef
    doc: SourcedYaml
    path: Path_  # where its definition sits in doc


@dataclass
class _Scope:
    """Parameter values visible to a part of the tree (the mission's, or a subtree call's arguments)."""

    values: dict[str, Any]
    owner: str  # "mission 'x'" or "subtree 'y'", for messages
    broken: frozenset[str] = frozenset()   # declared but in error (already reported); "*": all of them


class MissionErrors(SeveralErrors, MissionError):
    """Several problems of one file (``iauv check`` reports up to :data:`iauv.limits.MAX_REPORTED_ERRORS`
    of them), in file order of discovery."""


class _Skipped(MissionError):
    """Raised (while collecting only) by a part of the tree that uses something already reported as wrong:
    a parameter whose declaration is in error, a subtree whose definition is, or one that may be defined in
    an include that could not be read. The part is skipped instead of reported a second time."""

    def __init__(self) -> None:
        super().__init__("skipped: depends on an error reported already")


def load_mission(path: str | Path, overrides: Mapping[str, Any] | None = None, *,
                 all_errors: bool = False, doc: SourcedYaml | None = None) -> Mission:
    """Read, check and resolve the mission file at ``path``; ``overrides`` replace parameter defaults.
    With ``all_errors``, every problem of the file is collected (up to a limit) and raised together as
    :class:`MissionErrors`. ``doc``: the file already parsed (a large file is parsed once)."""
    if doc is None:
        doc = load_yaml(path, error=MissionError)
    loader = _Loader(Path(path), overrides)
    loader.collect = all_errors
    return loader.finish(loader.load(doc))


def parse_mission(
    text: str, file: str | Path = "<mission>", overrides: Mapping[str, Any] | None = None, *,
    all_errors: bool = False,
) -> Mission:
    """Like :func:`load_mission` for text in memory; includes resolve relative to ``file``'s folder."""
    doc = parse_yaml(text, file, error=MissionError)
    loader = _Loader(Path(file), overrides)
    loader.collect = all_errors
    return loader.finish(loader.load(doc))


def load_library(path: str | Path, *, doc: SourcedYaml | None = None) -> list[str]:
    """Check a library file (``subtrees:`` only): its structure, its includes, and every subtree whose
    parameters all have defaults, expanded with them. Returns the names of the subtrees it defines.
    ``doc``: the file already parsed."""
    if doc is None:
        doc = load_yaml(path, error=MissionError)
    loader = _Loader(Path(path), None)
    loader.collect = True
    library = loader._validate_file(LibraryFile, doc, "library file")
    loader.files.append(doc.file)
    loader._add_subtrees(library, doc)
    loader._includes(library, doc, stack=[Path(path).resolve()])
    if loader.collecting(lambda: _Measure(loader.subtrees).every_subtree() or True) is None:
        return loader.finish([])          # a limit was broken: expanding would be the attack it bounds
    for name, definition in library.subtrees.items():
        if not any(decl.required for decl in definition.parameters.values()):
            call = {"call": {"subtree": name}}
            loader.collecting(lambda call=call, name=name: loader._node(
                doc, call, ("subtrees", name), _Scope({}, f"library '{doc.file}'"), (), None))
    loader.finish(None)
    return list(library.subtrees)


def check_file(path: str | Path, *, doc: SourcedYaml | None = None) -> str:
    """Check a mission file, or a library file (one without ``mission:``); return a one-line description.
    The file is parsed once (``doc``: already parsed): parsing is most of the time a large file takes."""
    if doc is None:
        doc = load_yaml(path, error=MissionError)
    if "mission" not in doc.data and "tree" not in doc.data and "subtrees" in doc.data:
        names = load_library(path, doc=doc)
        return f"ok (library, subtrees: {', '.join(names) or 'none'})"
    mission = load_mission(path, all_errors=True, doc=doc)
    return f"ok (mission '{mission.name}', {sum(1 for _ in mission.tree.walk())} nodes)"


def check_missions(paths: Sequence[str | Path]) -> list[MissionError]:
    """Check each mission or library file; return the errors (one per invalid file)."""
    errors = []
    for path in paths:
        try:
            check_file(path)
        except MissionError as exc:
            errors.append(exc)
    return errors


class _Loader:
    def __init__(self, path: Path, overrides: Mapping[str, Any] | None) -> None:
        self.path = path
        self.root_dir = path.resolve().parent
        self.overrides = dict(overrides or {})
        self.subtrees: dict[str, _Subtree] = {}
        self.files: list[str] = []
        self.collect = False                  # collect errors of separate branches (iauv check)
        self.errors: list[MissionError] = []
        # While collecting: what is in error and was left out, so that what uses it is not reported again.
        self._broken_subtrees: set[str] = set()      # "*": an include could not be read
        self._broken_parameters: set[str] = set()    # "*": the whole 'parameters' section
        self._no_tree = False                         # the mission's 'tree' is missing or not a mapping
        top = path.resolve()
        self._read: set[Path] = {top}               # resolved paths of every file read
        # The folder each file's relative includes must stay in: the bundled missions' own folder for the
        # files of the package (wherever the mission including them lives), else the mission's folder.
        in_package = top.is_relative_to(BUNDLED_DIR)
        self._roots: dict[Path, Path] = {top: BUNDLED_DIR if in_package else self.root_dir}

    # -- errors --------------------------------------------------------------------------------------
    def collecting(self, build: Any) -> Any:
        """``build()``; when collecting, a MissionError is kept (once) and None returned instead."""
        try:
            return build()
        except _Skipped:
            return None
        except MissionError as exc:
            if not self.collect or isinstance(exc, MissionErrors):
                raise
            self._record(exc)
            return None

    def _record(self, exc: MissionError) -> None:
        """Keep one error (once); at :data:`iauv.limits.MAX_REPORTED_ERRORS` of them, stop looking."""
        if str(exc) not in {str(e) for e in self.errors}:
            self.errors.append(exc)
        if len(self.errors) >= limits.MAX_REPORTED_ERRORS:
            raise MissionErrors(self._in_file_order()) from None

    def _in_file_order(self) -> list[MissionError]:
        """The errors by file (in the order the files were read), then line and column."""
        files = list(dict.fromkeys(e.file for e in self.errors))
        return sorted(self.errors, key=lambda e: (files.index(e.file), e.line or 0, e.column or 0))

    def finish(self, result: Any) -> Any:
        if self.errors:
            raise MissionErrors(self._in_file_order())
        return result

    # -- files ---------------------------------------------------------------------------------------
    def load(self, doc: SourcedYaml) -> Mission:
        top = self._validate_file(MissionFile, doc, "mission file")
        self.files.append(doc.file)
        self._add_subtrees(top, doc)
        self._includes(top, doc, stack=[self.path.resolve()])
        measure = _Measure(self.subtrees)
        measured = self.collecting(lambda: measure.every_subtree() or measure.node(doc, top.tree, ("tree",),
                                                                                   depth=1))
        values = self._mission_parameters(top, doc)
        tree = None
        if measured is not None and not self._no_tree:   # else a limit was broken, or there is no tree
            scope = _Scope(values, f"mission '{top.mission}'", frozenset(self._broken_parameters))
            tree = self.collecting(lambda: self._node(doc, top.tree, ("tree",), scope, calls=(),
                                                      parent_kind=None))
        if self.collect and measured is not None:
            # iauv check: the file's own subtrees that the tree does not call are checked as a library's
            # are (expanded with their defaults), so that a broken one is found before a mission calls it.
            for name, definition in top.subtrees.items():
                if not any(decl.required for decl in definition.parameters.values()):
                    call = {"call": {"subtree": name}}
                    self.collecting(lambda call=call, name=name: self._node(
                        doc, call, ("subtrees", name), _Scope({}, f"mission '{top.mission}'"), (), None))
        self.finish(None)
        assert tree is not None   # every reason for no tree is an error, raised by finish()
        return Mission(
            name=top.mission,
            description=top.description,
            file=doc.file,
            parameters=values,
            tree=tree,
            files=list(self.files),
        )

    def _includes(self, model: LibraryFile, doc: SourcedYaml, stack: list[Path]) -> None:
        # The entries as written, so that an entry's place stays its index when a bad one (not a string,
        # reported by _validate_file) is left out of the model.
        written = doc.data.get("include") if isinstance(doc.data, dict) else None
        entries = [(i, e) for i, e in enumerate(written) if isinstance(e, str)] \
            if isinstance(written, list) else []
        assert [e for _, e in entries] == list(model.include)
        for index, include in entries:
            if self.collecting(lambda index=index, include=include:
                               self._include(include, doc, ("include", index), stack) or True) is None:
                self._broken_subtrees.add("*")   # what the file defines is unknown: calls are not checked
        return None

    def _include(self, include: str, doc: SourcedYaml, where: Path_, stack: list[Path]) -> None:
        here = Path(doc.file).parent
        root = self._roots.get(Path(doc.file).resolve(), self.root_dir)
        target, resolved, target_root = self._resolve_include(include, here, root, doc, where)
        if resolved in stack:
            chain = " -> ".join(p.name for p in [*stack[stack.index(resolved) :], resolved])
            raise doc.error(MissionError, f"include cycle: {chain}", where)
        if resolved in self._read:
            return  # the same library reached twice, by any spelling (not a cycle): read once
        if len(self._read) >= limits.MAX_INCLUDES:
            raise doc.error(MissionError, f"more than {limits.MAX_INCLUDES} files included "
                            f"(a limit, docs/missions.md)", where)
        self._read.add(resolved)
        self._roots[resolved] = target_root
        sub_doc = load_yaml(target, error=MissionError)
        library = self._validate_file(LibraryFile, sub_doc, "included file")
        self.files.append(sub_doc.file)
        self._add_subtrees(library, sub_doc)
        self._includes(library, sub_doc, [*stack, resolved])

    def _resolve_include(self, include: str, here: Path, root: Path, doc: SourcedYaml,
                         where: Path_) -> tuple[Path, Path, Path]:
        """The file an ``include`` entry names, its resolved path, and the folder it must stay in.

        ``iauv:lib/docking.yaml`` names a file of the bundled missions (the ``iauv.missions`` package),
        which must stay inside that package; anything else is relative to the including file and must stay
        under the folder of the file's root (the top mission's folder, or the package's)."""
        if PACKAGE_PREFIX and include.startswith(PACKAGE_PREFIX):
            root, base, name = BUNDLED_DIR, BUNDLED_DIR, include[len(PACKAGE_PREFIX):]
        else:
            base, name = here, include
        try:
            target = Path(os.path.normpath(base / name))
            resolved = target.resolve(strict=False)
            inside = resolved.is_relative_to(root)
            is_file = inside and resolved.is_file()
        except (OSError, RuntimeError, ValueError) as exc:   # a NUL in the name, a symlink loop ...
            reason = "a symlink loop" if isinstance(exc, RuntimeError) or getattr(exc, "errno", 0) == 40 \
                else exc.__class__.__name__
            raise doc.error(MissionError, f"include {include!r}: cannot resolve the path ({reason})",
                            where) from None
        if not inside:
            if root == BUNDLED_DIR:
                raise doc.error(MissionError, f"include '{include}' leaves the bundled missions", where)
            raise doc.error(
                MissionError,
                f"include '{include}' leaves the mission's folder "
                f"(includes must stay under the top mission file's directory)",
                where,
            )
        if not is_file:
            raise doc.error(MissionError, f"include '{include}': no such file", where)
        return target, resolved, root

    def _add_subtrees(self, model: LibraryFile, doc: SourcedYaml) -> None:
        for name, definition in model.subtrees.items():
            added = self.collecting(lambda name=name, definition=definition:
                                    self._add_subtree(name, definition, doc) or True)
            if added is None and name not in self.subtrees:
                self._broken_subtrees.add(name)

    def _add_subtree(self, name: str, definition: SubtreeDef, doc: SourcedYaml) -> None:
        """Register one subtree definition of ``doc``: its name free, its parameters' defaults of their
        declared types."""
        if name in self.subtrees:
            other = self.subtrees[name]
            line, _ = other.doc.mark(other.path, key=True)
            raise doc.error(
                MissionError,
                f"subtree '{name}' is already defined at {other.doc.file}:{line}",
                ("subtrees", name),
                key=True,
            )
        if registry.get(name) is not None or name in CONSTRUCTS:
            raise doc.error(
                MissionError,
                f"subtree name '{name}' is taken by a behaviour or keyword",
                ("subtrees", name),
                key=True,
            )
        for pname, decl in definition.parameters.items():
            if not decl.required:
                self._check_type(
                    decl,
                    decl.default,
                    doc,
                    ("subtrees", name, "parameters", pname, "default"),
                    f"subtree '{name}': parameter '{pname}' default",
                )
        self.subtrees[name] = _Subtree(name, definition, doc, ("subtrees", name))

    def _mission_parameters(self, top: MissionFile, doc: SourcedYaml) -> dict[str, Any]:
        unknown = sorted(set(self.overrides) - set(top.parameters))
        if unknown:
            raise MissionError(
                f"unknown parameter '{unknown[0]}' for mission '{top.mission}'; declared: "
                f"{', '.join(top.parameters) or 'none'}",
                file=doc.file,
                line=1,
                column=1,
            )
        values = {}
        for name, decl in top.parameters.items():
            value = self.collecting(lambda name=name, decl=decl: (self._parameter_value(name, decl, doc),))
            if value is None:
                self._broken_parameters.add(name)
            else:
                values[name] = value[0]
        return values

    def _parameter_value(self, name: str, decl: ParameterDecl, doc: SourcedYaml) -> Any:
        where = ("parameters", name)
        if name in self.overrides:
            value = self.overrides[name]
            return self._check_type(decl, value, doc, where, f"parameter '{name}' override")
        if decl.required:
            raise doc.error(
                MissionError, f"parameter '{name}' has no default and was not given", where, key=True
            )
        return self._check_type(decl, decl.default, doc, (*where, "default"), f"parameter '{name}' default")

    @staticmethod
    def _check_type(decl: ParameterDecl, value: Any, doc: SourcedYaml, where: Path_, what: str) -> Any:
        ok = {
            "int": isinstance(value, int) and not isinstance(value, bool),
            "float": isinstance(value, (int, float)) and not isinstance(value, bool),
            "bool": isinstance(value, bool),
            "str": isinstance(value, str),
            "list": isinstance(value, list),
            "dict": isinstance(value, dict),
        }[decl.type]
        if not ok:
            raise doc.error(
                MissionError,
                f"{what} must be of type {decl.type}, got {type(value).__name__} {value!r}",
                where,
            )
        return float(value) if decl.type == "float" else value

    # -- validation helpers ---------------------------------------------------------------------------
    def _validate_file(self, model: type[pydantic.BaseModel], doc: SourcedYaml, what: str) -> Any:
        """A file's top level as ``model`` (:class:`MissionFile` or :class:`LibraryFile`).

        When collecting, every problem of the top level is reported, not only the first: each section in
        error is left out (an unknown key, an entry of ``subtrees``, ``parameters`` or ``include``, or the
        whole section when it is not a mapping or a list) and the rest is validated again, so that the
        rest of the file is still checked; what uses a left-out parameter or subtree is not reported a
        second time (:class:`_Skipped`)."""
        try:
            return model.model_validate(doc.data, strict=True)
        except pydantic.ValidationError as exc:
            if not self.collect:
                raise self._validation_error(doc, doc.data, (), what, None, first_error(exc)) from None
            problems = exc.errors(include_url=False)
        data = dict(doc.data) if isinstance(doc.data, dict) else {}
        found = [(self._validation_error(doc, doc.data, (), what, None, err), err["loc"], err["type"])
                 for err in problems]
        for error, loc, err_type in sorted(found, key=lambda f: (f[0].line or 0, f[0].column or 0)):
            self._record(error)
            self._leave_out(data, loc, err_type)
        try:
            return model.model_validate(data, strict=True)
        except pydantic.ValidationError:   # pragma: no cover - what is left is valid by construction
            raise MissionErrors(self._in_file_order()) from None

    def _leave_out(self, data: dict[str, Any], loc: tuple[Any, ...], err_type: str) -> None:
        """Take the part of a file's top level where pydantic found an error of ``err_type`` at ``loc``
        out of ``data``."""
        if not loc:
            return
        section = loc[0]
        entries = data.get(section)
        if section in ("subtrees", "parameters") and len(loc) >= 2 and isinstance(entries, dict):
            data[section] = {k: v for k, v in entries.items() if k != loc[1]}
            broken = self._broken_subtrees if section == "subtrees" else self._broken_parameters
            broken.add(str(loc[1]))
        elif section == "include" and len(loc) >= 2 and isinstance(entries, list):
            data[section] = [e for e in entries if isinstance(e, str)]   # _includes skips the others too
        elif section == "mission":
            data[section] = "_"             # any valid name: the file is in error whatever it is
        elif section == "tree" and err_type != "extra_forbidden":    # a mission's tree: missing, or bad
            data[section] = {}
            self._no_tree = True
        else:
            data.pop(section, None)
            if section == "subtrees":
                self._broken_subtrees.add("*")
            elif section == "parameters":
                self._broken_parameters.add("*")
            elif section == "tree":
                self._no_tree = True

    @staticmethod
    def _validate(
        model: type[pydantic.BaseModel],
        doc: SourcedYaml,
        data: Any,
        prefix: Path_,
        what: str,
        refs: Mapping[Path_, str] | None = None,
    ) -> Any:
        try:
            return model.model_validate(data, strict=True)
        except pydantic.ValidationError as exc:
            raise _Loader._validation_error(doc, data, prefix, what, refs, first_error(exc)) from None

    @staticmethod
    def _validation_error(doc: SourcedYaml, data: Any, prefix: Path_, what: str,
                          refs: Mapping[Path_, str] | None, err: Any) -> MissionError:
        """One pydantic error as a located MissionError (``prefix``: where ``data`` sits in ``doc``)."""
        loc = tuple(
            p
            for p in err["loc"]
            if not (
                isinstance(p, str)
                and not _is_data_key(data, p)
                and p in ("int", "float", "str", "constrained-int")
            )
        )
        loc = tuple(
            p for p in loc if not (isinstance(p, str) and p.startswith(("literal[", "function-")))
        )
        on_key = err["type"] == "extra_forbidden"
        if loc and loc[-1] == "[key]":              # a mapping's key (a name) is what is wrong
            loc, on_key = loc[:-1], True
            err = {**err, "loc": loc}
        path = prefix + loc
        message = describe(err, name_parent=False)   # (the mission names what it is in: ``what``)
        if refs:
            ref = next(
                (refs[path[:n]] for n in range(len(path), len(prefix), -1) if path[:n] in refs), None
            )
            if ref:
                message = message.replace(
                    f"'{'.'.join(map(str, loc))}'", f"'{'.'.join(map(str, loc))}' (from ${ref})", 1
                )
        return doc.error(MissionError, f"{what}: {message}", path, key=on_key)

    @staticmethod
    def _check_numbers(
        doc: SourcedYaml, data: Any, path: Path_, what: str, refs: Mapping[Path_, str]
    ) -> None:
        """Every number finite and within its unit's magnitude (:mod:`iauv.numbers`), where it is used."""
        problem = first_out_of_range(data)
        if problem is None:
            return
        where, message = problem
        full = (*path, *where)
        ref = next((refs[full[:n]] for n in range(len(full), len(path), -1) if full[:n] in refs), None)
        raise doc.error(MissionError, f"{what}: {message}" + (f" (from ${ref})" if ref else ""), full)

    def _substitute(
        self, value: Any, doc: SourcedYaml, path: Path_, scope: _Scope, refs: dict[Path_, str]
    ) -> Any:
        if isinstance(value, str):
            if value.startswith("$$"):
                return value[1:]
            match = _REF.match(value)
            if match:
                name = match.group(1)
                if name not in scope.values and (name in scope.broken or "*" in scope.broken):
                    raise _Skipped()
                if name not in scope.values:
                    declared = ", ".join(f"${k}" for k in scope.values) or "none"
                    raise doc.error(
                        MissionError,
                        f"undeclared parameter '${name}' in {scope.owner} (declared: {declared})",
                        path,
                    )
                refs[path] = name
                return scope.values[name]
            if value.startswith("$"):
                raise doc.error(
                    MissionError,
                    f"'{value}' is not a parameter reference (write $name; a literal '$' is written '$$')",
                    path,
                )
            return value
        if isinstance(value, dict):
            return {k: self._substitute(v, doc, (*path, k), scope, refs) for k, v in value.items()}
        if isinstance(value, list):
            return [self._substitute(v, doc, (*path, i), scope, refs) for i, v in enumerate(value)]
        return value

    # -- nodes ---------------------------------------------------------------------------------------
    def _node(
        self,
        doc: SourcedYaml,
        raw: Any,
        path: Path_,
        scope: _Scope,
        calls: tuple[str, ...],
        parent_kind: str | None,
    ) -> NodeSpec:
        line, column = doc.mark(path)
        if not isinstance(raw, dict):
            raise doc.error(
                MissionError,
                f"a node must be a mapping with one kind key (e.g. 'sequence:'), got {_type_word(raw)}",
                path,
            )
        kinds = [k for k in raw if k not in COMMON_KEYS]
        if not kinds:
            raise doc.error(
                MissionError,
                "node has no kind: expected a construct (sequence, selector, retry, ...) or a behaviour name",
                path,
            )
        if len(kinds) > 1:
            raise doc.error(
                MissionError,
                f"node has more than one kind: '{kinds[0]}' and '{kinds[1]}' (put them in a sequence)",
                (*path, kinds[1]),
                key=True,
            )
        kind_key = kinds[0]
        kind = str(kind_key)
        name = raw.get("name")
        if name is not None and (not isinstance(name, str) or not name.strip()):
            raise doc.error(MissionError, "'name' must be a non-empty string", (*path, "name"))
        phase = raw.get("phase")
        if phase is not None and (not isinstance(phase, str) or not phase.strip()):
            raise doc.error(MissionError, "'phase' must be a non-empty string", (*path, "phase"))
        on_failure = self._on_failure(doc, raw, path, parent_kind)
        body_path = (*path, kind_key)
        body = raw[kind_key]
        if kind == "call":
            spec = self._call(doc, body, body_path, scope, calls, name)
            spec.phase = phase or spec.phase
            spec.on_failure = on_failure or spec.on_failure
            return spec
        spec = NodeSpec(
            kind=kind,
            name=name or kind,
            file=doc.file,
            line=line,
            column=column,
            phase=phase,
            on_failure=on_failure,
            explicit_name=name is not None,
        )
        if kind in ("sequence", "reactive_sequence", "selector", "reactive_selector"):
            if not isinstance(body, list) or not body:
                raise doc.error(
                    MissionError,
                    f"{kind}: expected a non-empty list of child nodes, got {_type_word(body)}",
                    body_path,
                )
            children = [self.collecting(lambda c=c, i=i: self._node(doc, c, (*body_path, i), scope, calls,
                                                                   kind))
                        for i, c in enumerate(body)]
            spec.children = [c for c in children if c is not None]
        elif kind == "condition":
            spec.condition = self._condition(doc, body, body_path, scope)
        elif kind in CONSTRUCTS:
            self._construct(doc, spec, body, body_path, scope, calls)
        else:
            self._behaviour(doc, spec, body, body_path, scope, name)
        return spec

    def _on_failure(
        self, doc: SourcedYaml, raw: dict, path: Path_, parent_kind: str | None
    ) -> tuple[str, ...]:
        if "on_failure" not in raw:
            return ()
        where = (*path, "on_failure")
        if parent_kind not in ("selector", "reactive_selector"):
            raise doc.error(
                MissionError, "'on_failure' is only allowed on a child of a selector", where, key=True
            )
        value = raw["on_failure"]
        reasons = [value] if isinstance(value, str) else value
        if (
            not isinstance(reasons, list)
            or not reasons
            or not all(isinstance(r, str) and _REASON.match(r) for r in reasons)
        ):
            raise doc.error(
                MissionError, "'on_failure' must be a reason code (UPPER_SNAKE_CASE) or a list of them", where
            )
        return tuple(reasons)

    def _construct(
        self, doc: SourcedYaml, spec: NodeSpec, body: Any, path: Path_, scope: _Scope, calls: tuple[str, ...]
    ) -> None:
        kind = spec.kind
        if not isinstance(body, dict):
            raise doc.error(
                MissionError, f"{kind}: expected a mapping of its fields, got {_type_word(body)}", path
            )
        node_fields = {"child", "children", "body", "cleanup", "condition"}
        refs: dict[Path_, str] = {}
        data = {
            k: (v if k in node_fields else self._substitute(v, doc, (*path, k), scope, refs))
            for k, v in body.items()
        }
        self._check_numbers(doc, {k: v for k, v in data.items() if k not in node_fields}, path, kind, refs)
        model = self._validate(BODY_MODELS[kind], doc, data, path, kind, refs)
        if kind == "parallel":
            spec.options["success"] = model.success
            children = [self.collecting(lambda c=c, i=i: self._node(doc, c, (*path, "children", i), scope,
                                                                   calls, kind))
                        for i, c in enumerate(model.children)]
            spec.children = [c for c in children if c is not None]
            return
        if kind == "try":
            spec.children = [
                self._node(doc, model.body, (*path, "body"), scope, calls, kind),
                self._node(doc, model.cleanup, (*path, "cleanup"), scope, calls, kind),
            ]
            return
        spec.children = [self._node(doc, model.child, (*path, "child"), scope, calls, kind)]
        if kind == "retry":
            spec.options["attempts"] = model.attempts
            if model.attempt_key is not None:
                if not all(p.isidentifier() for p in model.attempt_key.split(".")):
                    raise doc.error(
                        MissionError,
                        "retry: 'attempt_key' must be dot-separated names",
                        (*path, "attempt_key"),
                    )
                spec.options["attempt_key"] = model.attempt_key
        elif kind == "timeout":
            spec.options["timeout_s"] = float(model.timeout_s)
        elif kind == "repeat":
            spec.options["times"] = model.times
        elif kind == "guard":
            spec.condition = self._condition(doc, model.condition, (*path, "condition"), scope)
            spec.options["reason"] = model.reason
            spec.options["message"] = model.message

    def _condition(self, doc: SourcedYaml, raw: Any, path: Path_, scope: _Scope) -> Condition:
        if not isinstance(raw, dict):
            raise doc.error(
                MissionError,
                f"condition: expected a mapping (key/op/value, all, any or not), got {_type_word(raw)}",
                path,
            )
        for combinator in ("all", "any"):
            if combinator in raw:
                extra = sorted(set(raw) - {combinator})
                if extra:
                    raise doc.error(
                        MissionError,
                        f"condition: unknown key '{extra[0]}' beside '{combinator}'",
                        (*path, extra[0]),
                        key=True,
                    )
                items = raw[combinator]
                if not isinstance(items, list) or not items:
                    raise doc.error(
                        MissionError,
                        f"condition: '{combinator}' needs a non-empty list of conditions",
                        (*path, combinator),
                    )
                parts = tuple(
                    self._condition(doc, c, (*path, combinator, i), scope) for i, c in enumerate(items)
                )
                return AllOf(parts) if combinator == "all" else AnyOf(parts)
        if "not" in raw:
            extra = sorted(set(raw) - {"not"})
            if extra:
                raise doc.error(
                    MissionError,
                    f"condition: unknown key '{extra[0]}' beside 'not'",
                    (*path, extra[0]),
                    key=True,
                )
            return Not(self._condition(doc, raw["not"], (*path, "not"), scope))
        extra = sorted(set(map(str, raw)) - {"key", "op", "value"})
        if extra:
            raise doc.error(
                MissionError,
                f"condition: unknown key '{extra[0]}' (expected key, op, value; or all, any, not)",
                (*path, extra[0]),
                key=True,
            )
        for required in ("key", "op"):
            if required not in raw:
                raise doc.error(MissionError, f"condition: missing required key '{required}'", path)
        key, op = raw["key"], raw["op"]
        if not isinstance(key, str):
            raise doc.error(MissionError, "condition: 'key' must be a string", (*path, "key"))
        if not isinstance(op, str):
            raise doc.error(MissionError, "condition: 'op' must be a string such as \"<\"", (*path, "op"))
        value = self._substitute(raw.get("value"), doc, (*path, "value"), scope, {})
        problem = check_comparison(key, op, value, "value" in raw)
        if problem:
            if problem.startswith("unknown op"):
                where = "op"
            elif problem.startswith("unknown key") or "blackboard key" in problem:
                where = "key"
            else:
                where = "value" if "value" in raw else "op"
            raise doc.error(MissionError, f"condition: {problem}", (*path, where))
        return Comparison(key=key, op=op, value=value)

    def _behaviour(
        self, doc: SourcedYaml, spec: NodeSpec, body: Any, path: Path_, scope: _Scope, name: str | None
    ) -> None:
        kind = spec.kind
        cls = registry.get(kind)
        if cls is None:
            if kind in self.subtrees:
                raise doc.error(
                    MissionError,
                    f"'{kind}' is a subtree; call it with 'call: {{subtree: {kind}}}'",
                    path[:-1] + (kind,),
                    key=True,
                )
            known = [*registry.behaviours(), *CONSTRUCTS]
            close = difflib.get_close_matches(kind, known, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else "; `iauv behaviours` lists them"
            raise doc.error(MissionError, f"unknown behaviour or construct '{kind}'{hint}", path, key=True)
        if body is None:
            body = {}
        if not isinstance(body, dict):
            raise doc.error(
                MissionError, f"{kind}: expected a mapping of parameters, got {_type_word(body)}", path
            )
        refs: dict[Path_, str] = {}
        data = self._substitute(body, doc, path, scope, refs)
        params_model = cls.Params
        self._check_numbers(doc, data, path, kind, refs)
        try:
            params = params_model.model_validate(data, strict=True)
        except pydantic.ValidationError as exc:
            err = first_error(exc)
            if err["type"] == "extra_forbidden":
                field_name = str(err["loc"][-1])
                expected = ", ".join(params_model.model_fields) or "none"
                raise doc.error(
                    MissionError,
                    f"{kind}: unknown parameter '{field_name}' (parameters: {expected})",
                    (*path, *err["loc"]),
                    key=True,
                ) from None
            if err["type"] == "missing" and len(err["loc"]) == 1:
                raise doc.error(MissionError, f"{kind}: missing parameter '{err['loc'][0]}'", path) from None
            self._validate(params_model, doc, data, path, kind, refs)
            raise  # pragma: no cover - _validate always raises here
        spec.behaviour = kind
        spec.params = params
        spec.name = name or kind

    def _call(
        self,
        doc: SourcedYaml,
        body: Any,
        path: Path_,
        scope: _Scope,
        calls: tuple[str, ...],
        name: str | None,
    ) -> NodeSpec:
        if isinstance(body, str):
            raise doc.error(MissionError, f"call: write 'call: {{subtree: {body}}}'", path)
        if not isinstance(body, dict):
            raise doc.error(
                MissionError,
                f"call: expected a mapping with 'subtree' and 'args', got {_type_word(body)}",
                path,
            )
        refs: dict[Path_, str] = {}
        data = {
            k: (self._substitute(v, doc, (*path, k), scope, refs) if k == "args" else v)
            for k, v in body.items()
        }
        model = self._validate(BODY_MODELS["call"], doc, data, path, "call", refs)
        subtree = self.subtrees.get(model.subtree)
        if subtree is None and (model.subtree in self._broken_subtrees or "*" in self._broken_subtrees):
            raise _Skipped()
        if subtree is None:
            known = ", ".join(sorted(self.subtrees)) or "none"
            raise doc.error(
                MissionError,
                f"call: unknown subtree '{model.subtree}' (defined: {known})",
                (*path, "subtree"),
            )
        if model.subtree in calls:
            chain = " -> ".join([*calls[calls.index(model.subtree) :], model.subtree])
            raise doc.error(
                MissionError, f"call: subtree '{model.subtree}' calls itself ({chain})", (*path, "subtree")
            )
        declared = subtree.definition.parameters
        values: dict[str, Any] = {}
        for arg in model.args:
            if arg not in declared:
                raise doc.error(
                    MissionError,
                    f"call {model.subtree}: unknown argument '{arg}' (parameters: "
                    f"{', '.join(declared) or 'none'})",
                    (*path, "args", arg),
                    key=True,
                )
        for pname, decl in declared.items():
            if pname in model.args:
                what = f"call {model.subtree}: argument '{pname}'"
                if (*path, "args", pname) in refs:
                    what += f" (from ${refs[(*path, 'args', pname)]})"
                values[pname] = self._check_type(decl, model.args[pname], doc, (*path, "args", pname), what)
            elif decl.required:
                raise doc.error(MissionError, f"call {model.subtree}: missing argument '{pname}'", path)
            else:
                values[pname] = float(decl.default) if decl.type == "float" else decl.default
        inner = _Scope(values, f"subtree '{model.subtree}'")
        spec = self._node(
            subtree.doc,
            subtree.definition.tree,
            (*subtree.path, "tree"),
            inner,
            (*calls, model.subtree),
            parent_kind=None,
        )
        if name is not None:
            spec.name, spec.explicit_name = name, True
        elif not spec.explicit_name:
            spec.name = model.subtree
        return spec


class _Measure:
    """The size and height of a tree once every subtree call is expanded, measured on the raw YAML
    *before* anything is expanded, so that the limits of :mod:`iauv.limits` hold whatever the file asks
    for: each subtree is measured once (memoized), so subtrees that each call the next twice cost linear
    time here instead of exponential time in the loader. Every defined subtree is measured, called or not,
    so a subtree that calls itself is an error even when nothing calls it. Malformed nodes count as
    nothing: the loader reports them, with their place, afterwards."""

    def __init__(self, subtrees: Mapping[str, _Subtree]) -> None:
        self.subtrees = subtrees
        self.memo: dict[str, tuple[int, int]] = {}
        self.active: list[str] = []

    def every_subtree(self) -> None:
        for name, sub in self.subtrees.items():
            self.subtree(name, 1, sub.doc, (*sub.path, "tree"))

    def subtree(self, name: str, depth: int, doc: SourcedYaml, where: Path_) -> tuple[int, int]:
        if name in self.memo:
            return self.memo[name]
        if name in self.active:
            chain = " -> ".join([*self.active[self.active.index(name):], name])
            raise doc.error(MissionError, f"call: subtree '{name}' calls itself ({chain})", where)
        if len(self.active) >= limits.MAX_CALL_DEPTH:
            raise doc.error(MissionError, f"subtree calls nested more than {limits.MAX_CALL_DEPTH} deep "
                            f"(a limit, docs/missions.md)", where)
        sub = self.subtrees[name]
        self.active.append(name)
        measured = self.node(sub.doc, sub.definition.tree, (*sub.path, "tree"), depth)
        self.active.pop()
        self.memo[name] = measured
        return measured

    def node(self, doc: SourcedYaml, raw: Any, path: Path_, depth: int) -> tuple[int, int]:
        """(expanded node count, height) of the node ``raw`` found at ``path``, sitting at ``depth``."""
        if not isinstance(raw, dict):
            return 0, 0
        kinds = [k for k in raw if k not in COMMON_KEYS]
        if len(kinds) != 1:
            return 0, 0
        kind = kinds[0]
        body = raw[kind]
        if kind == "call":
            callee = body.get("subtree") if isinstance(body, dict) else None
            if not isinstance(callee, str) or callee not in self.subtrees:
                return 0, 0
            size, height = self.subtree(callee, depth, doc, (*path, kind, "subtree"))
            if depth - 1 + height > limits.MAX_TREE_DEPTH:
                raise doc.error(MissionError, f"the tree is nested more than {limits.MAX_TREE_DEPTH} "
                                f"levels deep once subtree '{callee}' is expanded (a limit, "
                                f"docs/missions.md)", path)
            return size, height
        if depth > limits.MAX_TREE_DEPTH:
            raise doc.error(MissionError, f"the tree is nested more than {limits.MAX_TREE_DEPTH} levels "
                            f"deep (a limit, docs/missions.md)", path)
        size, height = 1, 0
        for child, child_path in _children(kind, body, (*path, kind)):
            child_size, child_height = self.node(doc, child, child_path, depth + 1)
            size += child_size
            height = max(height, child_height)
            if size > limits.MAX_TREE_NODES:
                raise doc.error(MissionError, f"the tree expands to more than {limits.MAX_TREE_NODES} "
                                f"nodes after subtree calls (a limit, docs/missions.md)", path)
        return size, height + 1


def _children(kind: str, body: Any, path: Path_) -> list[tuple[Any, Path_]]:
    """The raw child nodes of a node of ``kind`` whose body is ``body`` (found at ``path``)."""
    if kind in ("sequence", "reactive_sequence", "selector", "reactive_selector"):
        return [(c, (*path, i)) for i, c in enumerate(body)] if isinstance(body, list) else []
    if not isinstance(body, dict):
        return []
    if kind == "parallel":
        children = body.get("children")
        return [(c, (*path, "children", i)) for i, c in enumerate(children)] if isinstance(children, list) \
            else []
    if kind == "try":
        return [(body[k], (*path, k)) for k in ("body", "cleanup") if k in body]
    if kind in CONSTRUCTS and "child" in body:
        return [(body["child"], (*path, "child"))]
    return []


def _is_data_key(data: Any, key: str) -> bool:
    return isinstance(data, dict) and key in data


def _type_word(value: Any) -> str:
    if value is None:
        return "nothing"
    return {dict: "a mapping", list: "a list", str: f"the string {value!r}", bool: f"{value}"}.get(
        type(value), f"{type(value).__name__} {value!r}"
    )
