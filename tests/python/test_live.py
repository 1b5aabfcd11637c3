"""A Foxglove WebSocket client against `lcsbot view` on a running lockstep graph.

The viewer is started before the graph (it waits for the graph's first message); the
client connects mid-run with the `foxglove.sdk.v1` subprotocol (the Foxglove WebSocket
protocol under the name Foxglove's SDK and app use now; the protocol of the older name
`foxglove.websocket.v1`, which the SDK's server refuses), receives the server
info and the channel advertisements (the view channels, with their schemas), sends garbage
and an unknown op (the server answers with an error status and carries on), subscribes to
the scene and the LDR channel, and decodes what arrives: the scene with the protobuf
descriptor set the advertisement carries (mcap-protobuf-support's decoder), the LDRs as
JSON validated against their JSON Schema. Then it disconnects; the run finishes normally
and the viewer stops by itself once the run has ended.
"""

import base64
import json
import re
import struct
import subprocess
import time

import jsonschema
from mcap.records import Schema
from mcap_protobuf.decoder import DecoderFactory
from websockets.sync.client import connect

from test_mcap import BIN, LIMIT_S, ROOT, graph
from test_view import VIEW_CHANNELS

SUBPROTOCOL = "foxglove.sdk.v1"


def free_port():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_websocket_client_gets_the_view_of_a_running_graph(tmp_path):
    assert BIN.is_file(), f"{BIN} not built"
    g = graph(tmp_path)
    g.write_text(g.read_text().replace("trials = 2", "trials = 100", 1))
    listen = f"127.0.0.1:{free_port()}"
    viewer = subprocess.Popen([str(BIN), "view", str(g), "--listen", listen, "--wait", "60"], cwd=ROOT,
                              stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    run = subprocess.Popen([str(BIN), "run", str(g), "--out", str(tmp_path / "run")], cwd=ROOT,
                           stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        line = ""
        deadline = time.monotonic() + 120
        while "serving " not in line and time.monotonic() < deadline:
            line = viewer.stderr.readline()
            assert line, "the viewer ended before serving"
        m = re.search(r"ws://(\S+)", line)
        assert m and m.group(1) == listen, line

        with connect(f"ws://{listen}", subprotocols=[SUBPROTOCOL], open_timeout=30, max_size=None) as ws:
            assert ws.subprotocol == SUBPROTOCOL
            info = json.loads(ws.recv(timeout=30))
            assert info["op"] == "serverInfo" and info["name"].startswith("lcsbot view"), info
            channels = {}
            while set(channels) != VIEW_CHANNELS:
                msg = json.loads(ws.recv(timeout=30))
                if msg["op"] == "advertise":
                    channels.update({c["topic"]: c for c in msg["channels"]})
            scene, ldr = channels["/view/scene"], channels["/view/ldr"]
            assert scene["encoding"] == "protobuf" and scene["schemaName"] == "foxglove.SceneUpdate"
            assert ldr["encoding"] == "json" and ldr["schemaEncoding"] == "jsonschema"

            # Garbage and an unknown op: answered, not fatal.
            ws.send("this is not json")
            ws.send(b"\x07\x00garbage")
            ws.send(json.dumps({"op": "fly", "to": "the moon"}))
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": 1, "channelId": scene["id"]}, {"id": 2, "channelId": ldr["id"]}]}))

            decode_scene = DecoderFactory().decoder_for(
                "protobuf", Schema(id=1, name=scene["schemaName"], encoding="protobuf",
                                   data=base64.b64decode(scene["schema"])))
            validator = jsonschema.Draft202012Validator(json.loads(ldr["schema"]))
            got = {1: 0, 2: 0}
            statuses = []
            deadline = time.monotonic() + 60
            while (got[1] < 3 or got[2] < 3) and time.monotonic() < deadline:
                msg = ws.recv(timeout=30)
                if isinstance(msg, str):
                    statuses.append(json.loads(msg))
                    continue
                op, sub, log_time = struct.unpack_from("<BIQ", msg, 0)
                assert op == 1, f"binary opcode {op}"
                payload = msg[13:]
                if sub == 1:
                    s = decode_scene(payload)
                    ids = {e.id for e in s.entities}
                    assert {"tile/home", "tile/white", "tile/black", "robot"} <= ids, ids
                else:
                    validator.validate(json.loads(payload))
                assert log_time > 0
                got[sub] += 1
            assert got[1] >= 3 and got[2] >= 3, (got, statuses)
            assert any(s.get("op") == "status" for s in statuses), statuses
        # Disconnected mid-run: the run goes on to its end.
        out, _ = run.communicate(timeout=LIMIT_S)
        assert run.returncode == 0, out
        _, err = viewer.communicate(timeout=60)
        assert viewer.returncode == 0, err
        assert "the run ended" in err, err
        assert "Invalid message" in err, err  # the server's warning about the garbage
    finally:
        for p in (run, viewer):
            if p.poll() is None:
                p.kill()
                p.wait()
