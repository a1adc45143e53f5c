"""``iauv run --live``: a Foxglove WebSocket client (the ``websockets`` package speaking the Foxglove
WebSocket protocol; foxglove-sdk's server names its subprotocol ``foxglove.sdk.v1``, earlier servers
``foxglove.websocket.v1``) connected to a running mission receives its channels."""

from __future__ import annotations

import base64
import json
import os
import re
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.records import Schema
from mcap_protobuf.decoder import DecoderFactory
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

ROOT = Path(__file__).resolve().parents[1]
DOCK = ROOT / "missions" / "dock.yaml"
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
WANTED = ("/tf", "/scene", "/iauv/tree_state", "/iauv/tick", "/iauv/tree", "/log")
MESSAGE_DATA = 0x01          # server -> client binary opcode: subscription id u32, log time u64, payload


def _start(*args: str) -> subprocess.Popen:
    code = "import sys; from iauv.tools.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.Popen([sys.executable, "-c", code, "run", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=ROOT, env=dict(os.environ))


def _address(proc: subprocess.Popen) -> str:
    """The address the run prints when its server listens (port 0: the free port the system chose)."""
    for line in proc.stderr:
        found = re.search(r"ws://[\d.]+:\d+", line)
        if found:
            return found.group(0)
    raise AssertionError(f"the run never served: exit {proc.wait()}")


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
    proc.wait(timeout=30)


def test_a_websocket_client_receives_transforms_scene_and_tree_while_the_mission_runs():
    proc = _start(str(DOCK), "--perception", "model", "--seed", "1", "--live", "0", "--rate", "8")
    received: dict[str, list[bytes]] = {}
    try:
        address = _address(proc)
        with connect(address, subprotocols=SUBPROTOCOLS, open_timeout=30) as ws:
            channels: dict[int, dict] = {}
            subscriptions: dict[int, dict] = {}
            deadline = time.monotonic() + 120
            try:
                while time.monotonic() < deadline:
                    frame = ws.recv(timeout=30)
                    if isinstance(frame, str):
                        msg = json.loads(frame)
                        if msg.get("op") == "advertise":
                            new = []
                            for ch in msg["channels"]:
                                channels[ch["id"]] = ch
                                if ch["topic"] not in WANTED:
                                    continue
                                sub_id = len(subscriptions) + 1
                                subscriptions[sub_id] = ch
                                new.append({"id": sub_id, "channelId": ch["id"]})
                            ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                        continue
                    assert frame[0] == MESSAGE_DATA
                    sub_id, _ = struct.unpack_from("<IQ", frame, 1)
                    ch = subscriptions[sub_id]
                    received.setdefault(ch["topic"], []).append(frame[13:])
            except ConnectionClosed:
                pass                     # the server stops when the run ends
        code = proc.wait(timeout=120)
    finally:
        _stop(proc)
    assert code == 0, proc.stderr.read()         # the mission succeeded while being served
    topics = {ch["topic"]: ch for ch in channels.values()}
    counts = {topic: len(messages) for topic, messages in received.items()}
    for topic in WANTED:
        assert received.get(topic), f"nothing received on {topic}; got {counts}"
    # The protobuf messages decode with the advertised schemas (base64 FileDescriptorSets).
    factory = DecoderFactory()

    def decoder(topic):
        ch = topics[topic]
        assert ch["encoding"] == "protobuf" and ch["schemaEncoding"] == "protobuf"
        schema = Schema(id=ch["id"], name=ch["schemaName"], encoding="protobuf",
                        data=base64.b64decode(ch["schema"]))
        return factory.decoder_for("protobuf", schema)

    frames = {t.child_frame_id for data in received["/tf"] for t in decoder("/tf")(data).transforms}
    assert {"body", "body_truth", "panel_truth", "front", "arm_base"} <= frames
    entities = {e.id for data in received["/scene"] for e in decoder("/scene")(data).entities}
    assert {"panel", "funnels", "probes", "vehicle"} <= entities
    # The tree state is JSON with the schema advertised beside it, and names the tree's nodes.
    schema = json.loads(topics["/iauv/tree_state"]["schema"])
    last = json.loads(received["/iauv/tree_state"][-1])
    assert set(last["nodes"]) == set(schema["properties"]["nodes"]["properties"])
    assert last["nodes"]["docking_mission"] == "SUCCESS"


def test_without_live_nothing_listens_and_a_bad_port_is_a_one_line_error():
    from iauv.tools import cli

    parser = cli.make_parser()
    assert parser.parse_args(["run"]).live is None
    assert parser.parse_args(["run", "--live"]).live == 8765
    assert parser.parse_args(["run", "--live", "9001"]).live_host == "127.0.0.1"
    proc = subprocess.run([sys.executable, "-c", "import sys; from iauv.tools.cli import main; "
                           "sys.exit(main(sys.argv[1:]))", "run", "--live", "70000"],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "invalid port '70000'" in proc.stderr


@pytest.mark.parametrize("rate", ["0", "-1", "fast"])
def test_a_rate_that_is_not_positive_is_refused(rate, capsys):
    from iauv.tools import cli

    assert cli.main(["run", "--live", "0", "--rate", rate]) == 2
    assert "invalid rate" in capsys.readouterr().err
