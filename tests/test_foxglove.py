"""A recorded run opens in Foxglove: every well-known message decodes with its schema (read back with the
``mcap`` reader and ``mcap-protobuf-support``), the JSON channels validate against their JSON Schemas, the
frames form one tree rooted at the world frame, the scene holds the panel, funnels and probes, the log
holds the mission's phases in order, images come with calibration and annotations, and replay still
verifies the log."""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import cv2
import jsonschema
import numpy as np
import pytest
from mcap.decoder import DecoderFactory as McapDecoderFactory
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from iauv.executive.loader import load_mission
from iauv.tools import cli
from iauv.tools.assembly import RunSpec, assemble
from iauv.tools.foxglove_channels import FoxgloveOptions
from iauv.tools.recorder import read_log
from iauv.tools.replay import replay
from iauv.vehicles.layout import load_layout, load_panel

ROOT = Path(__file__).resolve().parents[1]
DOCK = ROOT / "missions" / "dock.yaml"
WELL_KNOWN = {"/tf": "foxglove.FrameTransforms", "/scene": "foxglove.SceneUpdate",
              "/nav/pose_estimate": "foxglove.PoseInFrame", "/nav/pose_truth": "foxglove.PoseInFrame",
              "/nav/odometry": "foxglove.Odometry", "/log": "foxglove.Log"}


class _JsonDecoders(McapDecoderFactory):
    def decoder_for(self, message_encoding, schema):
        return json.loads if message_encoding == "json" else None


def read_channels(path):
    """topic -> (schema, channel, [decoded messages]) for every message of the log."""
    out = {}
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory(), _JsonDecoders()])
        for schema, channel, _, decoded in reader.iter_decoded_messages():
            out.setdefault(channel.topic, (schema, channel, []))[2].append(decoded)
    return out


def _record(path, perception="model", seed=1, timeout_s=None, **kwargs):
    run = assemble(RunSpec(load_mission(DOCK), seed=seed, perception=perception, log_path=path,
                           timeout_s=timeout_s, **kwargs))
    return run.run()


@pytest.fixture(scope="module")
def dock_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("foxglove") / "dock.mcap"
    result = _record(path)
    assert result.succeeded
    return path, result, read_channels(path)


def test_every_message_decodes_with_its_schema_and_the_json_ones_validate(dock_log):
    _, _, channels = dock_log
    for topic, name in WELL_KNOWN.items():
        schema, channel, messages = channels[topic]
        assert schema.name == name and schema.encoding == "protobuf"
        assert channel.message_encoding == "protobuf"
        assert messages
    for topic in ("/iauv/tree", "/iauv/tick", "/iauv/truth", "/iauv/tree_state", "/iauv/homing_error"):
        schema, channel, messages = channels[topic]
        assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
        validator = jsonschema.Draft202012Validator(json.loads(schema.data))
        assert json.loads(schema.data) != {"type": "object"}
        for message in messages:
            validator.validate(message)
    # Every message of every channel was decoded (none left over without a schema).
    with open(dock_log[0], "rb") as stream:
        summary = make_reader(stream).get_summary()
    counts = {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}
    assert counts == {topic: len(messages) for topic, (_, _, messages) in channels.items()}


def test_the_frames_form_one_tree_rooted_at_the_world_frame(dock_log):
    _, _, channels = dock_log
    parents: dict[str, set[str]] = defaultdict(set)
    for message in channels["/tf"][2]:
        for t in message.transforms:
            parents[t.child_frame_id].add(t.parent_frame_id)
            q = t.rotation
            assert abs(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2 - 1.0) < 1e-9
    assert all(len(p) == 1 for p in parents.values()), parents      # one parent per frame, always the same
    parent = {child: next(iter(p)) for child, p in parents.items()}
    assert "world" not in parent
    for frame in parent:
        seen = [frame]
        while seen[-1] != "world":
            assert seen[-1] in parent, f"{frame}: the chain {seen} does not reach world"
            seen.append(parent[seen[-1]])
            assert len(seen) < 20
    assert parent["body"] == parent["body_truth"] == parent["panel"] == parent["panel_truth"] == "world"
    assert parent["front"] == parent["stereo_left"] == parent["arm_base"] == "body"
    assert parent["end_effector"] == "arm_link4" and parent["arm_link1"] == "arm_base"


def test_the_estimate_frame_follows_the_navigation_and_the_truth_frame_the_simulator(dock_log):
    path, _, channels = dock_log
    log = read_log(path)
    last_truth = next(t for t in reversed(log.truths) if t is not None)
    truth_body = [t for m in channels["/tf"][2] for t in m.transforms if t.child_frame_id == "body_truth"]
    p = truth_body[-1].translation
    assert np.allclose([p.x, p.y, p.z], last_truth["vehicle"]["position_m"])
    pose = channels["/nav/pose_estimate"][2][-1].pose.position
    nav = [v for seg in log.inputs for _, v in seg["reads"].get("nav", ())][-1]
    assert np.allclose([pose.x, pose.y, pose.z], nav["position_m"])
    odometry = channels["/nav/odometry"][2][-1]
    assert len(odometry.pose_covariance) == 36 and odometry.pose_covariance[0] > 0.0


def test_the_scene_holds_the_panel_funnels_valve_connector_probes_and_vehicle(dock_log):
    _, _, channels = dock_log
    (update,) = channels["/scene"][2]
    entities = {e.id: e for e in update.entities}
    assert {"panel", "funnels", "valve", "connector", "probes", "vehicle"} <= set(entities)
    assert {entities[k].frame_id for k in ("panel", "funnels", "valve", "connector")} == {"panel_truth"}
    assert entities["probes"].frame_id == entities["vehicle"].frame_id == "body"
    funnels = entities["funnels"].cylinders
    panel, layout = load_panel(), load_layout()
    assert len(funnels) == len(panel.funnels.centres_yz_m)
    assert sorted((round(c.pose.position.y, 6), round(c.pose.position.z, 6)) for c in funnels) \
        == sorted((y, z) for y, z in panel.funnels.centres_yz_m)
    assert {round(c.size.x, 6) for c in funnels} == {2 * panel.funnels.mouth_radius_m}
    probes = entities["probes"].cylinders
    tips = sorted(tuple(round(v, 6) for v in t) for t in layout.probes_tip_m)
    ends = sorted((round(c.pose.position.x + 0.5 * c.size.z, 6), round(c.pose.position.y, 6),
                   round(c.pose.position.z, 6)) for c in probes)
    assert ends == tips


def test_the_phase_log_holds_the_mission_phases_in_order(dock_log):
    _, result, channels = dock_log
    logs = channels["/log"][2]
    started = [m.message.removeprefix("phase ").removesuffix(" started") for m in logs
               if m.name == "phase" and m.message.endswith(" started")]
    assert started == [p["name"] for p in result.summary["phases"]]
    assert started[:4] == ["Mapping", "Approach", "Homing", "Push"]
    assert any(m.name == "event" and "docked" in m.message for m in logs)
    assert logs[-1].name == "run" and logs[-1].message == "run ended: SUCCESS"
    stamps = [m.timestamp.seconds + 1e-9 * m.timestamp.nanos for m in logs]
    assert stamps == sorted(stamps)


def test_the_tree_state_names_every_node_and_ends_as_the_trace_does(dock_log):
    path, _, channels = dock_log
    log = read_log(path)
    schema, _, states = channels["/iauv/tree_state"]
    properties = json.loads(schema.data)["properties"]["nodes"]["properties"]
    assert [p["title"] for p in properties.values()] == [n["path"] for n in log.tree]
    assert len(states) == len(log.ticks)
    final = log.trace.tree and {n["path"]: "INVALID" for n in log.tree}
    for tick in log.ticks:
        for index, status in tick["status"]:
            final[log.tree[index]["path"]] = status
    keys = list(properties)
    assert [states[-1]["nodes"][k] for k in keys] == [final[n["path"]] for n in log.tree]
    assert any(s["nodes"]["home"] == "RUNNING" for s in states)


def test_a_new_log_with_the_foxglove_channels_replays_identically(dock_log):
    assert replay(dock_log[0]).identical


def test_a_failed_run_logs_its_failure_with_the_reason(tmp_path):
    path = tmp_path / "timeout.mcap"
    result = _record(path, timeout_s=3.0)
    assert result.status == "FAILURE"
    logs = read_channels(path)["/log"][2]
    failures = [m.message for m in logs if m.name == "failure"]
    assert failures and failures[0].startswith("MISSION_TIMEOUT at runner:")
    assert logs[-1].message == "run ended: FAILURE"


def test_images_are_jpeg_with_calibration_and_the_detections_drawn(tmp_path):
    path = tmp_path / "images.mcap"
    _record(path, perception="images", timeout_s=2.5)
    channels = read_channels(path)
    schema, _, images = channels["/camera/front/image"]
    assert schema.name == "foxglove.CompressedImage" and images
    stamps = [m.timestamp.seconds + 1e-9 * m.timestamp.nanos for m in images]
    # Each image is the camera's latest (5 Hz) when the option's period (0.5 s) has passed: 2 Hz on average.
    period_s = FoxgloveOptions().image_period_s
    assert len(set(stamps)) == len(stamps) and len(stamps) <= (stamps[-1] - stamps[0]) / period_s + 1 + 1e-9
    picture = cv2.imdecode(np.frombuffer(images[0].data, np.uint8), cv2.IMREAD_COLOR)
    assert images[0].format == "jpeg" and picture.shape == (480, 640, 3)
    (calibration, *_) = channels["/camera/front/calibration"][2]
    assert (calibration.width, calibration.height, calibration.frame_id) == (640, 480, "front")
    annotations = channels["/camera/front/annotations"][2]
    assert len(annotations) == len(images)
    outlines = [p for a in annotations for p in a.points]
    assert outlines, "the panel is detected in the first seconds: its outline is drawn"
    for outline in outlines:
        assert len(outline.points) == 4
        assert all(-640 < pt.x < 2 * 640 and -480 < pt.y < 2 * 480 for pt in outline.points)
    assert any(t.text.startswith("panel q=") for a in annotations for t in a.texts)


def test_modelled_perception_and_images_hz_0_write_no_images(tmp_path):
    path = tmp_path / "model.mcap"
    _record(path, timeout_s=1.0)
    assert not read_channels(path).get("/camera/front/image")
    path = tmp_path / "off.mcap"
    code = cli.main(["run", str(DOCK), "--perception", "images", "--timeout-s", "1", "--images-hz", "0",
                     "--log", str(path), "--quiet"])
    assert code == 1                               # (timed out)
    assert not read_channels(path).get("/camera/front/image")


def test_the_shipped_layout_is_what_the_layout_builder_makes_and_names_the_channels():
    from iauv.tools.foxglove_layout import LAYOUT_PATH, layout_text

    assert LAYOUT_PATH.read_text(encoding="utf-8") == layout_text()
    layout = json.loads(layout_text())
    panels = []

    def walk(node):
        if node.get("type") == "panel":
            panels.append(node)
        for item in node.get("items", ()):
            walk(item["content"])

    walk(layout["content"])
    kinds = [p["panelType"] for p in panels]
    assert sorted(kinds) == ["Image", "Image", "Log", "Plot", "Plot", "StateTransitions", "ThreeDee"]
    text = json.dumps(layout)
    for topic in ("/scene", "/camera/front/image", "/camera/front/annotations", "/iauv/homing_error",
                  "/iauv/tree_state.phase", "/log", "/iauv/truth.truth.thrust_n[0]"):
        assert topic in text


def test_detections_are_drawn_where_the_camera_sees_them():
    from foxglove.messages import ImageAnnotations
    from mcap.records import Schema

    from iauv.tools.foxglove_channels import detection_annotations, stamp
    from iauv.vehicles.arm_kinematics import load_arm_config
    from iauv.vehicles.cameras import load_camera_config
    from iauv.vehicles.hal import Detection, DetectionKind

    intr = load_camera_config().stereo.intrinsics()
    panel = load_panel()
    ahead = np.eye(4)
    ahead[2, 3] = 0.55                                   # 0.55 m along the optical axis
    detections = [Detection(DetectionKind.VALVE, 1.0, "stereo_left", ahead, quality=0.9),
                  Detection(DetectionKind.CONNECTOR, 1.0, "stereo_left", ahead, quality=1.0)]
    data = detection_annotations(detections, intr, panel, load_arm_config().marker.size_m, stamp(1.0))
    decoded = DecoderFactory().decoder_for("protobuf", Schema(
        id=1, name="foxglove.ImageAnnotations", encoding="protobuf",
        data=ImageAnnotations.get_schema().data))(data)
    (circle,) = decoded.circles
    assert (circle.position.x, circle.position.y) == pytest.approx((intr.cx, intr.cy))
    assert circle.diameter == pytest.approx(2 * intr.fx * panel.valve.handle_radius_m / 0.55)
    (square,) = decoded.points
    half_px = intr.fx * 0.5 * panel.marker.size_m / 0.55
    xs, ys = sorted({round(p.x, 6) for p in square.points}), sorted({round(p.y, 6) for p in square.points})
    assert xs == pytest.approx([intr.cx - half_px, intr.cx + half_px])
    assert ys == pytest.approx([intr.cy - half_px, intr.cy + half_px])
    assert sorted(t.text for t in decoded.texts) == ["connector q=1.00", "valve q=0.90"]
