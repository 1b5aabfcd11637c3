"""A recording made by `lcsbot record` opens with the standard Python MCAP reader.

Records a short lockstep run of the shipped sim graph (2 trials, an iceoryx2 prefix of its
own) and reads the file with `mcap.reader.make_reader`: the summary (channels, schemas,
statistics) is there, every channel names its topic, the `postcard` encoding and its
schema, the message counts agree with the recorder's and with the statistics, and the
metadata holds the graph and the wire protocol version.

    python3 -m venv /tmp/rec-venv && /tmp/rec-venv/bin/pip install mcap pytest
    cargo build --release --workspace --bins
    /tmp/rec-venv/bin/pytest tests/python

The binary is `$LCSBOT_BIN`, default `target/release/lcsbot` under the repository root; the
service binaries are found beside it, as `lcsbot run` finds them.
"""

import os
import re
import subprocess
import time
from pathlib import Path

from mcap.reader import make_reader

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("LCSBOT_BIN", ROOT / "target" / "release" / "lcsbot"))
if not BIN.is_absolute():
    BIN = ROOT / BIN
TRIALS = 2
# The wire protocol version, as common/runtime/msgs declares it.
PROTOCOL = re.search(r"PROTOCOL_VERSION: u16 = (\d+);", (ROOT / "common/runtime/msgs/src/lib.rs").read_text()).group(1)
LIMIT_S = 600


def graph(tmp_path: Path) -> Path:
    text = (ROOT / "launch" / "graphs" / "sim.toml").read_text()
    text = text.replace('iceoryx2_prefix = "lcsbot_sim_"', f'iceoryx2_prefix = "lcsbot_py{os.getpid()}_"', 1)
    text = text.replace('experiment = "xtcs-two"', f'experiment = "xtcs-two"\ntrials = {TRIALS}', 1)
    p = tmp_path / "sim.toml"
    p.write_text(text)
    return p


def wait_for_line(proc: subprocess.Popen, pat: str, limit_s: float) -> None:
    """Reads the recorder's stderr until a line holds `pat` (it prints it once recording)."""
    deadline = time.monotonic() + limit_s
    seen = []
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        seen.append(line)
        if pat in line:
            return
    proc.kill()
    raise AssertionError(f"no line with {pat!r}:\n{''.join(seen)}")


def record_run(tmp_path: Path, name: str, *extra: str):
    """Records one run of the sim graph into tmp_path/name (`lcsbot record` started first, then
    `lcsbot run`); returns the file and the recorder's stdout and stderr. The recorder stops by
    itself once the run has ended, and prints `topic count` lines."""
    g = graph(tmp_path)
    out = tmp_path / name
    rec = subprocess.Popen([str(BIN), "record", str(g), "--out", str(out), *extra], cwd=ROOT,
                           stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for_line(rec, "recording ", 60)
        run = subprocess.run([str(BIN), "run", str(g), "--out", str(tmp_path / ("run-" + name))], cwd=ROOT,
                             stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=LIMIT_S)
        assert run.returncode == 0, run.stdout + run.stderr
        stdout, stderr = rec.communicate(timeout=60)
    finally:
        if rec.poll() is None:
            rec.kill()
            rec.wait()
    assert rec.returncode == 0, stderr
    return out, stdout, stderr


def test_a_recording_opens_with_the_python_mcap_reader(tmp_path):
    assert BIN.is_file(), f"{BIN} not built: cargo build --release --workspace --bins"
    out, stdout, stderr = record_run(tmp_path, "run.mcap")
    assert "the run ended" in stderr, stderr
    counts = {t: int(n) for t, n in (line.split() for line in stdout.splitlines())}

    with open(out, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None, "no summary section"
        # The postcard channels (the view channels beside them: test_view.py).
        channels = {c.topic: c for c in summary.channels.values() if not c.topic.startswith("/view/")}
        expected = {"sensors", "tile", "motor/cmd", "motor/state", "trial", "learner/stats", "clock",
                    "world/pose", "world/state", "peers"}
        expected |= {f"clock/ack/{p}" for p in ("arena", "sensors", "tile-monitor", "motor-driver", "learner")}
        assert set(channels) == expected
        assert {t for t in counts if not t.startswith("/view/")} == expected
        for c in channels.values():
            assert c.message_encoding == "postcard"
            schema = summary.schemas[c.schema_id]
            assert schema.name.startswith("lcsbot::") and schema.encoding == "lcsbot-msgs"
        assert channels["sensors"].schema_id and summary.schemas[channels["sensors"].schema_id].name == "lcsbot::SensorSample"

        per_topic = {}
        last_log = {}
        for schema, channel, message in reader.iter_messages():
            per_topic[channel.topic] = per_topic.get(channel.topic, 0) + 1
            assert message.log_time >= last_log.get(channel.topic, 0), "log times fall"
            last_log[channel.topic] = message.log_time
        assert {t: n for t, n in counts.items() if n} == per_topic
        stats = summary.statistics
        assert stats.message_count == sum(counts.values())
        assert {channels_by_id.topic: n for channels_by_id, n in
                ((summary.channels[i], n) for i, n in stats.channel_message_counts.items())} == \
            {t: n for t, n in counts.items() if n}
        assert counts["sensors"] > 100 and counts["motor/cmd"] == counts["sensors"]
        assert counts["trial"] > 0 and counts["world/pose"] > counts["sensors"]

        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert meta["lcsbot"]["graph"] == (tmp_path / "sim.toml").read_text()
        assert meta["lcsbot"]["protocol_version"] == PROTOCOL
        assert meta["lcsbot"]["machine"] == "local" and meta["lcsbot"]["robot"] == "r1"
