"""A recording's Foxglove channels: their schemas are Foxglove's own (the foxglove-sdk package's,
byte for byte), every message decodes against them (protobuf, through mcap-protobuf-support),
and what they say agrees with the ticks beside them: the bodies where the model puts them, the
handle's pose, the scene, the force arrow to scale, at about 200 Hz. Older recordings (without
the channels) still read and replay."""

from __future__ import annotations

import foxglove.messages as fm
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

import rcube
from rcube.session import SCHEMA, read_recording
from rcube.view.mechanism import wxyz_to_matrix

TOPICS = {"/tf": "foxglove.FrameTransforms", "/scene": "foxglove.SceneUpdate", "/handle_pose": "foxglove.PoseInFrame"}


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("fox") / "wall.mcap"
    dev = rcube.Device.prototype()
    s = rcube.Session(dev, scene="wall", hand="push", duration=1.0, rate=2000, record=str(path), keep_telemetry=True)
    s.run(realtime=False)
    return dev, path, s


def decoded(path, topic):
    with open(path, "rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        return [(m.log_time * 1e-9, msg) for _, _, m, msg in r.iter_decoded_messages(topics=[topic])]


def test_the_channels_use_foxglove_schemas_byte_for_byte(recording):
    _, path, _ = recording
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    channels = {c.topic: c for c in summary.channels.values()}
    for topic, name in TOPICS.items():
        c = channels[topic]
        schema = summary.schemas[c.schema_id]
        assert (schema.name, schema.encoding, c.message_encoding) == (name, "protobuf", "protobuf")
        own = getattr(fm, name.split(".")[1]).get_schema()
        assert (own.name, own.encoding, bytes(own.data)) == (schema.name, schema.encoding, schema.data), topic
    # Beside the columnar ticks, which keep their own channel and format.
    assert "/rcube/ticks" in channels


def test_frame_transforms_put_every_body_where_the_model_does(recording):
    dev, path, s = recording
    tf = decoded(path, "/tf")
    t = s.telemetry
    # About 200 Hz of a 2 kHz session: every 10th tick.
    assert abs(len(tf) - len(t["tick"]) / 10) <= 1, (len(tf), len(t["tick"]))
    names = set(rcube.device.BODY_NAMES) | {"handle"}
    for time_s, msg in tf[::20]:
        k = int(np.argmin(np.abs(t["time"] - time_s)))
        assert abs(t["time"][k] - time_s) < 1e-6
        poses = dev.body_poses(t["theta"][k], frame="world")
        frames = {x.child_frame_id: x for x in msg.transforms}
        assert set(frames) == names and all(x.parent_frame_id == "world" for x in msg.transforms)
        for name, p in poses.items():
            tr = frames[name].translation
            assert np.allclose([tr.x, tr.y, tr.z], p["position"], atol=1e-12), name
            q = frames[name].rotation
            r = wxyz_to_matrix([q.w, q.x, q.y, q.z])
            assert np.allclose(r, p["rotation"], atol=1e-9), name
        h = frames["handle"].translation
        assert np.allclose([h.x, h.y, h.z], t["pos_w"][k], atol=1e-12)


def test_the_handle_pose_and_the_scene_follow_the_ticks(recording):
    dev, path, s = recording
    t = s.telemetry
    poses = decoded(path, "/handle_pose")
    scenes = decoded(path, "/scene")
    assert len(poses) == len(scenes) > 0
    for time_s, msg in poses[::25]:
        k = int(np.argmin(np.abs(t["time"] - time_s)))
        assert msg.frame_id == "world"
        q = msg.pose.orientation
        assert np.allclose([q.w, q.x, q.y, q.z], t["quat"][k], atol=1e-12)
    # The scene entity: the wall (a slab at its surface) and the workspace cube, sent at the start
    # and again each second; the device entity in every update.
    with_scene = [(ts, m) for ts, m in scenes if any(e.id == "scene" for e in m.entities)]
    assert with_scene[0][0] == scenes[0][0]
    wall = next(e for e in with_scene[0][1].entities if e.id == "scene")
    centre = dev.to_world(dev.workspace_center)
    slab = wall.cubes[0]
    assert abs(slab.pose.position.z - (centre[2] - 0.01 - 0.001)) < 1e-9  # the wall 10 mm below the centre
    assert len(wall.lines[0].points) == 24  # 12 edges
    # The force arrow: along the applied force, as long as the half side at the largest force.
    pushed = [(ts, m) for ts, m in scenes if any(e.arrows for e in m.entities)]
    assert pushed, "the push never drew a force"
    ts, m = pushed[-1]
    k = int(np.argmin(np.abs(t["time"] - ts)))
    arrow = next(e for e in m.entities if e.id == "device").arrows[0]
    half = float(np.min(dev.workspace_half_sides))
    f = np.linalg.norm(t["force_w"][k])
    assert abs(arrow.shaft_length + arrow.head_length - half * f / read_recording(path).config["max_force"]) < 1e-9
    q = arrow.pose.orientation
    x_axis = wxyz_to_matrix([q.w, q.x, q.y, q.z])[:, 0]
    assert np.allclose(x_axis, t["force_w"][k] / f, atol=1e-9)
    device = next(e for e in m.entities if e.id == "device")
    assert len(device.lines) == 3 and len(device.lines[0].points) == 10  # five links a leg
    assert len(device.cylinders) == 1  # the handle


def test_a_recording_with_the_channels_reads_and_replays(recording, tmp_path):
    dev, path, s = recording
    rec = read_recording(path)
    assert rec.metadata["format_version"] == str(SCHEMA["recording_format"])
    assert len(rec.telemetry["tick"]) == len(s.telemetry["tick"])
    assert np.all(rec.telemetry["contacts"] <= 1) and rec.telemetry["penetration"].max() > 0
    # Stepped, it replays bit for bit: the channels beside the ticks change nothing of them.
    replay = rcube.Session.from_recording(path, dev)
    replay.run(realtime=False)
    assert np.array_equal(replay.telemetry["torque"], s.telemetry["torque"])


def test_the_scene_entity_is_sent_again_each_second_and_follows_the_schedule(tmp_path):
    path = tmp_path / "switch.mcap"
    dev = rcube.Device.prototype()
    s = rcube.Session(dev, scene="wall", hand="free", duration=2.8, rate=2000, record=str(path),
                      schedule=[(1.5, {"scene": "box"})])
    s.run(realtime=False)
    sent = [(t, next(e for e in m.entities if e.id == "scene")) for t, m in decoded(path, "/scene")
            if any(e.id == "scene" for e in m.entities)]
    times = [t for t, _ in sent]
    # At the start, a second later, at the switch to the box, and a second after the switch.
    assert len(times) == 4 and times[0] == 0.0, times
    assert np.allclose(times[1:], [1.0, 1.5, 2.5], atol=1e-3), times
    wall, box = sent[1][1], sent[2][1]
    assert len(wall.cubes) == 1 and abs(wall.cubes[0].size.z - 0.002) < 1e-12      # the wall's slab
    assert len(box.cubes) == 1 and abs(box.cubes[0].size.z - 2 * 0.01) < 1e-9      # the box, 20 mm tall
