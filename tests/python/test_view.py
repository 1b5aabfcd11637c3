"""The view channels of a recording decode with the standard Python tools.

One short lockstep run of the shipped sim graph is recorded (with the view channels), and
the file is read with `mcap.reader.make_reader`:

- every view channel (`view/...`) has a schema encoding and a message encoding of the MCAP
  well-known registry (protobuf + protobuf, or jsonschema + json);
- every message of every view channel decodes with its own schema: protobuf with
  `mcap-protobuf-support`'s decoder (built from the schema's descriptor set), JSON parsed and
  validated against its channel's JSON Schema with `jsonschema`;
- `view/scene` is `foxglove.SceneUpdate`, its entities hold the pen, the three tiles and the
  robot, and the robot's pose in each scene equals the arena's pose (the postcard
  `world/pose` channel) with the same stamp; `view/tf` likewise;
- `lcsbot export-view` on a recording in the previous format (postcard channels only, chunks
  uncompressed: rewritten here from a `--no-view` recording with the Python writer, as the
  recorder wrote files before the view channels) keeps every postcard message as it was and
  adds the same view channels.
"""

import json
import math
import struct
import subprocess

import jsonschema
import pytest
from mcap.decoder import DecoderFactory as McapDecoderFactory
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from mcap_protobuf.decoder import DecoderFactory

from test_mcap import BIN, LIMIT_S, ROOT, record_run

WELL_KNOWN = {("protobuf", "protobuf"), ("jsonschema", "json")}
VIEW_CHANNELS = {"/view/scene", "/view/tf", "/view/log", "/view/ldr", "/view/contacts", "/view/wheels/cmd",
                 "/view/wheels/state", "/view/tile", "/view/reward", "/view/learner"}


class JsonSchemaDecoderFactory(McapDecoderFactory):
    """Decodes `json` messages of a `jsonschema` channel: parsed, then validated against the
    channel's own schema (an invalid message raises)."""

    def decoder_for(self, message_encoding, schema):
        if message_encoding != "json" or schema is None or schema.encoding != "jsonschema":
            return None
        validator = jsonschema.Draft202012Validator(json.loads(schema.data))

        def decode(data):
            obj = json.loads(data)
            validator.validate(obj)
            return obj

        return decode


DECODERS = [DecoderFactory(), JsonSchemaDecoderFactory()]


def record(tmp_path, name, *extra):
    """Records one run of the sim graph (2 trials) into tmp_path/name; returns the path."""
    return record_run(tmp_path, name, *extra)[0]


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    assert BIN.is_file(), f"{BIN} not built: cargo build --release --workspace --bins"
    return record(tmp_path_factory.mktemp("view"), "run.mcap")


def varint(b, i):
    """A postcard (LEB128) unsigned varint at b[i:]; returns (value, next index)."""
    v = shift = 0
    while True:
        c = b[i]
        i += 1
        v |= (c & 0x7F) << shift
        shift += 7
        if c < 0x80:
            return v, i


def robot_pose(data):
    """A postcard `lcsbot::RobotPose`: header (seq, stamp varints), x, y, heading (f32), pad."""
    _, i = varint(data, 0)
    stamp, i = varint(data, i)
    x, y, h = struct.unpack_from("<fff", data, i)
    return stamp, (x, y, h)


def yaw(q):
    return 2.0 * math.atan2(q.z, q.w)


def check_view(path):
    """Every view channel well-known and every message decoding and valid; returns
    (messages per view channel, decoded scenes and transforms with their publish times,
    postcard poses by stamp). JSON messages are validated as they are decoded."""
    counts = {}
    scenes, tfs, poses, ldrs = [], [], {}, []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=DECODERS)
        summary = reader.get_summary()
        view = {c.topic: c for c in summary.channels.values() if c.topic.startswith("/view/")}
        assert set(view) == VIEW_CHANNELS
        for c in view.values():
            schema = summary.schemas[c.schema_id]
            assert (schema.encoding, c.message_encoding) in WELL_KNOWN, (c.topic, schema.encoding)
            if schema.encoding == "jsonschema":
                jsonschema.Draft202012Validator.check_schema(json.loads(schema.data))
            else:
                assert schema.name.startswith("foxglove.")
        assert summary.schemas[view["/view/scene"].schema_id].name == "foxglove.SceneUpdate"
        assert summary.schemas[view["/view/tf"].schema_id].name == "foxglove.FrameTransform"
        assert summary.schemas[view["/view/log"].schema_id].name == "foxglove.Log"
        for schema, channel, message in reader.iter_messages():
            if channel.topic == "world/pose":
                stamp, p = robot_pose(message.data)
                assert stamp == message.publish_time
                poses[stamp] = p
        f.seek(0)
        reader = make_reader(f, decoder_factories=DECODERS)
        for schema, channel, message, decoded in reader.iter_decoded_messages(topics=sorted(VIEW_CHANNELS)):
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/view/ldr":
                ldrs.append(decoded)
            elif channel.topic == "/view/scene":
                scenes.append((message.publish_time, decoded))
            elif channel.topic == "/view/tf":
                tfs.append((message.publish_time, decoded))
    # The scaled LDRs appear once the learner has calibrated (the view rebuilds it).
    assert ldrs and ldrs[0]["scaled"] is None and ldrs[-1]["scaled"] is not None
    return counts, scenes, tfs, poses


def test_every_view_message_decodes_and_the_scene_shows_the_robot_where_the_arena_had_it(recording):
    counts, scenes, tfs, poses = check_view(recording)
    # Every view channel carries something in a run with trials (the motor state changes,
    # the learner publishes statistics, the trials log and reward).
    assert set(counts) == VIEW_CHANNELS, counts
    assert counts["/view/ldr"] > 100 and counts["/view/reward"] == 2 and counts["/view/learner"] >= 2
    assert counts["/view/scene"] > 50 and counts["/view/tf"] == counts["/view/scene"]
    assert poses, "no postcard poses"
    with_robot = 0
    for t, scene in scenes:
        ids = {e.id for e in scene.entities}
        assert {"pen", "tile/home", "tile/white", "tile/black", "lamp", "path"} <= ids, ids
        if "robot" not in ids:
            continue
        with_robot += 1
        robot = next(e for e in scene.entities if e.id == "robot")
        body = robot.cylinders[0].pose
        x, y, h = poses[t]  # a scene's publish time is the stamp of the pose it shows
        assert body.position.x == pytest.approx(x, abs=1e-6) and body.position.y == pytest.approx(y, abs=1e-6)
        d = (yaw(body.orientation) - h + math.pi) % (2 * math.pi) - math.pi
        assert abs(d) < 1e-6, (t, yaw(body.orientation), h)
        tiles = {e.id: {kv.key: kv.value for kv in e.metadata} for e in scene.entities if e.id.startswith("tile/")}
        assert sum(m["lit"] == "true" for m in tiles.values()) <= 1
    assert with_robot == len(scenes), "a sim scene without the robot"
    # Some scene has a lit tile (the robot starts trials on home) and a path of a trial.
    assert any(any(kv.key == "lit" and kv.value == "true" for e in s.entities for kv in e.metadata) for _, s in scenes)
    assert any(len(e.lines) and len(e.lines[0].points) > 5 for _, s in scenes for e in s.entities if e.id == "path")
    for t, tf in tfs:
        x, y, h = poses[t]
        assert (tf.parent_frame_id, tf.child_frame_id) == ("pen", "robot")
        assert tf.translation.x == pytest.approx(x, abs=1e-6) and tf.translation.y == pytest.approx(y, abs=1e-6)


def test_the_log_holds_each_trials_start_and_end(recording):
    logs = []
    with open(recording, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, _, _, log in reader.iter_decoded_messages(topics=["/view/log"]):
            logs.append(log.message)
    assert sum(m.startswith("trial ") and " started " in m for m in logs) == 2, logs
    ended = [m for m in logs if " ended " in m]
    assert len(ended) == 2 and all(any(o in m for o in ("correct goal", "wrong goal", "timeout")) for m in ended), ended
    assert "calibrated" in logs and "the run has finished" in logs, logs


def rewrite_as_previous_format(src, dst):
    """The postcard channels of `src`, rewritten as the recorder wrote files before the view
    channels: the same metadata, schemas, channels and messages, chunks not compressed."""
    with open(src, "rb") as f, open(dst, "wb") as g:
        reader = make_reader(f)
        summary = reader.get_summary()
        w = Writer(g, compression=CompressionType.NONE)
        w.start(profile="", library="lcsbot (previous format, rewritten by the test)")
        for m in reader.iter_metadata():
            w.add_metadata(m.name, m.metadata)
        schema_ids, channel_ids = {}, {}
        for cid in sorted(summary.channels):
            c = summary.channels[cid]
            s = summary.schemas[c.schema_id]
            assert c.message_encoding == "postcard", "the --no-view recording has a view channel"
            if s.id not in schema_ids:
                schema_ids[s.id] = w.register_schema(s.name, s.encoding, s.data)
            channel_ids[cid] = w.register_channel(c.topic, c.message_encoding, schema_ids[s.id])
        for _, channel, message in reader.iter_messages(log_time_order=False):
            w.add_message(channel_ids[channel.id], message.log_time, message.data, message.publish_time,
                          message.sequence)
        w.finish()


def test_export_view_adds_the_view_to_a_recording_of_the_previous_format(tmp_path):
    assert BIN.is_file(), f"{BIN} not built"
    plain = record(tmp_path, "plain.mcap", "--no-view")
    old = tmp_path / "old.mcap"
    rewrite_as_previous_format(plain, old)
    out = tmp_path / "exported.mcap"
    r = subprocess.run([str(BIN), "export-view", str(old), str(out)], cwd=ROOT, capture_output=True, text=True,
                       timeout=LIMIT_S)
    assert r.returncode == 0, r.stderr

    def postcard(path):
        with open(path, "rb") as f:
            return [(c.topic, m.sequence, m.log_time, m.publish_time, m.data)
                    for _, c, m in make_reader(f).iter_messages(log_time_order=False) if not c.topic.startswith("/view/")]

    assert postcard(out) == postcard(old), "export-view changed a postcard message"
    counts, scenes, tfs, poses = check_view(out)
    assert set(counts) == VIEW_CHANNELS and counts["/view/reward"] == 2
    assert scenes and all(any(e.id == "robot" for e in s.entities) for _, s in scenes)
    with open(out, "rb") as f:
        meta = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    with open(old, "rb") as f:
        assert meta["lcsbot"] == {m.name: m.metadata for m in make_reader(f).iter_metadata()}["lcsbot"]
    assert "lcsbot.view" in meta
    # Exporting into the input itself is refused (it would destroy the recording).
    r = subprocess.run([str(BIN), "export-view", str(old), str(old)], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "the output is the input" in r.stderr, r.stderr
    # A file that is not a recording: a clear error, exit 2.
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file")
    r = subprocess.run([str(BIN), "export-view", str(bad), str(tmp_path / "x.mcap")], cwd=ROOT, capture_output=True,
                       text=True)
    assert r.returncode == 2 and "bad.mcap" in r.stderr, r.stderr
