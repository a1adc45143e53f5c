"""``iauv schema`` in a real editor engine: yaml-language-server (the engine of the VS Code YAML extension)
driven over stdio with the Language Server Protocol, as an editor drives it.

The test writes the schema to a file, starts the server with ``node``, associates the schema with the
sample missions through the ``yaml.schemas`` setting (as a user's editor settings do), opens the samples
and asks for diagnostics, completion and hover. It checks what a user sees: each behaviour and construct
offered once with its documentation, top-level keys offered in a mission file, hover text for a behaviour,
and a misspelt key reported as that one unknown key.

The server comes from npm (``yaml-language-server``); ``.ci/run`` installs Node.js and the server and puts
its ``bin`` on ``PATH``. Elsewhere the test is skipped when ``node`` or the server is missing, except under
CI (``CI=true``), where a missing server is a failure. ``YAML_LANGUAGE_SERVER`` may name the server's
executable.
"""

from __future__ import annotations

import json
import os
import queue
import shutil
import subprocess
import threading
from pathlib import Path
from typing import Any

import pytest

from iauv.executive.schema import mission_json_schema

TIMEOUT_S = 60.0

SAMPLE = """\
mission: sample
description: A sample mission for the editor test.
tree:
  sequence:
    - wait: {duration_s: 1}
    - push: {force_n: 35}
    - \
"""   # the last item is being typed: "    - " and the cursor
MISSPELT = """\
mission: misspelt
tree:
  sequnce:
    - wait: {duration_s: 1}
"""
VALID = """\
mission: valid
include: [lib/docking.yaml]
tree:
  sequence:
    - phase: Settle
      wait: {duration_s: 1}
    - guard:
        condition: {key: detection.panel.age_s, op: "<", value: 2.0}
        reason: PANEL_LOST
        child: {push: {force_n: 35}}
"""
TOP = """\
mission: top
"""


def _server_command() -> list[str] | None:
    named = os.environ.get("YAML_LANGUAGE_SERVER") or shutil.which("yaml-language-server")
    if named is None or shutil.which("node") is None:
        return None
    return [named, "--stdio"]


class LanguageServer:
    """A minimal LSP client over the server's stdin/stdout (JSON-RPC with Content-Length framing)."""

    def __init__(self, command: list[str], settings: dict[str, Any]) -> None:
        self.settings = settings
        self.proc = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.DEVNULL)
        self.messages: queue.Queue[dict[str, Any]] = queue.Queue()
        self.diagnostics: dict[str, list[dict[str, Any]]] = {}
        self._next_id = 0
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        stream = self.proc.stdout
        assert stream is not None
        while True:
            length = None
            while True:
                line = stream.readline()
                if not line:
                    return
                line = line.strip()
                if not line:
                    break
                name, _, value = line.decode("ascii").partition(":")
                if name.lower() == "content-length":
                    length = int(value)
            if length is None:
                continue
            self.messages.put(json.loads(stream.read(length)))

    def _send(self, message: dict[str, Any]) -> None:
        body = json.dumps({"jsonrpc": "2.0", **message}).encode("utf-8")
        assert self.proc.stdin is not None
        self.proc.stdin.write(b"Content-Length: %d\r\n\r\n" % len(body) + body)
        self.proc.stdin.flush()

    def notify(self, method: str, params: dict[str, Any]) -> None:
        self._send({"method": method, "params": params})

    def request(self, method: str, params: dict[str, Any]) -> Any:
        self._next_id += 1
        wanted = self._next_id
        self._send({"id": wanted, "method": method, "params": params})
        return self._wait(lambda m: m.get("id") == wanted and "method" not in m)["result"]

    def wait_diagnostics(self, uri: str) -> list[dict[str, Any]]:
        if uri not in self.diagnostics:
            self._wait(lambda m: m.get("method") == "textDocument/publishDiagnostics"
                       and m["params"]["uri"] == uri)
        return self.diagnostics[uri]

    def _wait(self, match) -> dict[str, Any]:
        while True:
            try:
                message = self.messages.get(timeout=TIMEOUT_S)
            except queue.Empty:
                raise AssertionError(f"yaml-language-server did not answer within {TIMEOUT_S:g} s") from None
            if message.get("method") == "textDocument/publishDiagnostics":
                self.diagnostics[message["params"]["uri"]] = message["params"]["diagnostics"]
            if "method" in message and "id" in message:   # a request from the server: answer it
                self._answer(message)
                continue
            if match(message):
                return message

    def _answer(self, message: dict[str, Any]) -> None:
        result: Any = None
        if message["method"] == "workspace/configuration":
            result = [self.settings.get(item.get("section", ""), None) for item in message["params"]["items"]]
        self._send({"id": message["id"], "result": result})

    def close(self) -> None:
        try:
            self.request("shutdown", {})
            self.notify("exit", {})
            self.proc.wait(timeout=10)
        except (AssertionError, OSError, subprocess.TimeoutExpired):
            pass
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait()


@pytest.fixture(scope="module")
def editor(tmp_path_factory):
    command = _server_command()
    if command is None:
        if os.environ.get("CI") == "true":
            pytest.fail("yaml-language-server or node is missing: .ci/run installs them")
        pytest.skip("yaml-language-server (npm) or node is not installed")
    folder = tmp_path_factory.mktemp("editor")
    schema_path = folder / "iauv-mission.schema.json"
    schema_path.write_text(json.dumps(mission_json_schema(), indent=2), encoding="utf-8")
    settings = {"yaml": {"schemas": {schema_path.as_uri(): ["*.yaml"]}, "validate": True, "hover": True,
                         "completion": True, "format": {"enable": False}, "schemaStore": {"enable": False}}}
    server = LanguageServer(command, settings)
    try:
        server.request("initialize", {
            "processId": os.getpid(), "rootUri": folder.as_uri(),
            "capabilities": {"workspace": {"configuration": True},
                             "textDocument": {"completion": {"completionItem": {
                                 "snippetSupport": True, "documentationFormat": ["markdown", "plaintext"]}},
                                 "hover": {"contentFormat": ["markdown", "plaintext"]}}},
            "initializationOptions": {}})
        server.notify("initialized", {})
        server.notify("workspace/didChangeConfiguration", {"settings": settings})
        yield server, folder
    finally:
        server.close()


def _open(editor, name: str, text: str) -> str:
    """Open a document and wait for its diagnostics: then the server has read the schema and the text."""
    server, folder = editor
    uri = (folder / name).as_uri()
    server.notify("textDocument/didOpen", {"textDocument": {"uri": uri, "languageId": "yaml", "version": 1,
                                                            "text": text}})
    server.wait_diagnostics(uri)
    return uri


def _complete(editor, uri: str, line: int, character: int) -> list[dict[str, Any]]:
    server, _ = editor
    result = server.request("textDocument/completion", {"textDocument": {"uri": uri},
                                                        "position": {"line": line, "character": character}})
    return result["items"] if isinstance(result, dict) else result


def _text(doc: Any) -> str:
    if isinstance(doc, dict):
        return doc.get("value", "")
    if isinstance(doc, list):
        return "\n".join(_text(d) for d in doc)
    return doc or ""


def test_a_node_offers_every_behaviour_and_construct_once_with_its_documentation(editor):
    uri = _open(editor, "sample.yaml", SAMPLE)
    items = _complete(editor, uri, 6, 6)          # after "    - " on the last line
    labels = [item["label"] for item in items]
    assert len(labels) == len(set(labels)), sorted(labels)        # no duplicates
    assert {"sequence", "selector", "retry", "guard", "try", "call", "wait", "push", "home", "rotate_jaw",
            "name", "phase", "on_failure"} <= set(labels)
    kinds = mission_json_schema()["$defs"]["node"]["properties"]
    assert sorted(labels) == sorted(kinds)   # the kinds and the common keys, and nothing else
    push = next(item for item in items if item["label"] == "push")
    server, _ = editor
    resolved = push if push.get("documentation") else server.request("completionItem/resolve", push)
    assert "the paper uses 35 N" in _text(resolved.get("documentation"))


def test_top_level_keys_are_offered_in_a_mission_file(editor):
    uri = _open(editor, "top.yaml", TOP)
    labels = {item["label"] for item in _complete(editor, uri, 1, 0)}
    assert {"description", "parameters", "include", "tree", "subtrees"} <= labels


def test_hover_on_a_behaviour_shows_its_documentation(editor):
    uri = _open(editor, "hover.yaml", SAMPLE)
    server, _ = editor
    hover = server.request("textDocument/hover", {"textDocument": {"uri": uri},
                                                  "position": {"line": 5, "character": 8}})   # on "push"
    text = _text(hover["contents"])
    assert "Step iv: push forward (X = `force_n` on the wrench controller)" in text
    assert "- `force_n` (float, default 35.0): Forward force (N); the paper uses 35 N." in text
    hover = server.request("textDocument/hover", {"textDocument": {"uri": uri},
                                                  "position": {"line": 3, "character": 4}})   # "sequence"
    assert "Children in order, with memory" in _text(hover["contents"])


def test_a_valid_mission_has_no_diagnostics(editor):
    server, _ = editor
    assert server.wait_diagnostics(_open(editor, "valid.yaml", VALID)) == []


def test_a_misspelt_key_is_one_unknown_key_not_also_a_missing_sequence(editor):
    server, _ = editor
    messages = [d["message"] for d in server.wait_diagnostics(_open(editor, "misspelt.yaml", MISSPELT))]
    assert messages == ["Property sequnce is not allowed."]


def test_the_schema_file_is_what_iauv_schema_prints(capsys):
    from iauv.tools import cli

    assert cli.main(["schema"]) == 0
    assert json.loads(capsys.readouterr().out) == json.loads(json.dumps(mission_json_schema()))


def test_the_sample_missions_load(tmp_path):
    """The samples are real missions: what the editor accepts, the loader accepts too."""
    from iauv.executive.loader import parse_mission

    lib = tmp_path / "lib"
    lib.mkdir()
    root = Path(__file__).resolve().parents[1]
    (lib / "docking.yaml").write_text((root / "missions" / "lib" / "docking.yaml").read_text())
    assert parse_mission(VALID, str(tmp_path / "valid.yaml")).name == "valid"
