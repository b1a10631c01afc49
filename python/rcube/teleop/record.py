"""One MCAP file of a teleoperation, written by subscribing to both sides' channels: the master's
`teleop/master` and operating state, the slave's `teleop/slave`, `teleop/contact` and
`teleop/slave_state`, each on its own channel as it came (CDR with its `ros2msg` schema, or JSON),
stamped with its arrival. It is of rcube's versioned recording format: its `rcube` metadata says
`kind = teleop` and the `format_version` (the runtime's, as a session's recording); a file from
before the version was written reads as before, one of a newer format is refused, naming its
version. `read` gives the samples back, decoded; the runtime's reader reads the file."""

from __future__ import annotations

import json
import queue
import threading
import time

from .. import _native
from ..client import TYPES, decode
from ..extras import require

# The keys recorded, after rcube/<name>/.
KEYS = ["teleop/master", "teleop/slave", "teleop/contact", "teleop/slave_state", "operating_state", "status"]
KIND = "teleop"
#: The recording format this rcube writes (the runtime's `record::FORMAT_VERSION`).
FORMAT_VERSION: int = _native.RECORDING_FORMAT


class Recorder:
    """Subscribes on `session` (a zenoh session) to the keys of service `name` and writes them to
    `path`, from a thread of its own (Zenoh's callbacks only queue)."""

    def __init__(self, session, name: str, path: str, metadata: dict):
        Writer = require("mcap.writer", "the teleoperation recording", extra="network").Writer
        self._f = open(path, "wb")
        self._w = Writer(self._f)
        self._w.start(profile="ros2", library="rcube")
        meta = {k: v if isinstance(v, str) else json.dumps(v) for k, v in metadata.items()}
        self._w.add_metadata("rcube", {"kind": KIND, "format_version": str(FORMAT_VERSION), **meta})
        self._channels = {}
        for k in KEYS:
            ty = TYPES[k]
            if ty == "application/json":
                self._channels[k] = self._w.register_channel(topic=f"/{k}", message_encoding="json", schema_id=0)
            else:
                schema = _native.ros2msg_schema(ty)
                if schema is None:
                    schema = _native.SERVICE["operating_state_msg"] + _deps()
                sid = self._w.register_schema(name=ty, encoding="ros2msg", data=schema.encode())
                self._channels[k] = self._w.register_channel(topic=f"/{k}", message_encoding="cdr", schema_id=sid)
        self._q: queue.SimpleQueue = queue.SimpleQueue()
        self.counts = dict.fromkeys(KEYS, 0)
        prefix = f"rcube/{name}/"
        self._subs = [session.declare_subscriber(prefix + k, self._on(k)) for k in KEYS]
        self._thread = threading.Thread(target=self._drain, name="rcube-teleop-record", daemon=True)
        self._thread.start()

    def _on(self, key):
        def cb(sample):
            self._q.put((key, time.time_ns(), sample.payload.to_bytes()))
        return cb

    def _drain(self) -> None:
        while True:
            item = self._q.get()
            if item is None:
                return
            key, t, data = item
            self._w.add_message(channel_id=self._channels[key], log_time=t, publish_time=t, data=data)
            self.counts[key] += 1

    def close(self) -> dict:
        for s in self._subs:
            s.undeclare()
        self._q.put(None)
        self._thread.join()
        self._w.finish()
        self._f.close()
        return self.counts


def _deps() -> str:
    # (OperatingState's header.)
    sep = "=" * 80
    return (f"{sep}\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
            f"{sep}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n")


def stamp_of(m: dict) -> float:
    """A decoded message's header stamp (s, CLOCK_REALTIME)."""
    return m["header"]["stamp"]["sec"] + m["header"]["stamp"]["nanosec"] * 1e-9


def vec(d: dict) -> list[float]:
    """A decoded `Vector3` as a list."""
    return [d["x"], d["y"], d["z"]]


def is_teleop(path: str) -> bool:
    """Whether an MCAP file is a teleoperation's recording (its `rcube` metadata says so)."""
    try:
        records = _native.read_recording(path, telemetry=False)["metadata_records"]
    except (ValueError, OSError):  # any file that is not such a recording
        return False
    return records.get("rcube", {}).get("kind") == KIND


def read(path: str) -> dict:
    """The recording's samples by key (each a list of (arrival s, decoded message)) and metadata."""
    r = _native.read_recording(path, telemetry=False, topics=[f"/{k}" for k in KEYS])
    meta = dict(r["metadata_records"].get("rcube", {}))
    raw = meta.get("format_version", "0")
    try:
        version = int(raw)
    except ValueError:
        raise ValueError(f"{path}: format_version = {raw!r}: not a recording format version (a whole number)") from None
    if version > FORMAT_VERSION:
        raise ValueError(f"{path}: recording format version {version}: this rcube reads up to {FORMAT_VERSION}")
    out: dict = {k: [] for k in KEYS}
    for topic, messages in r["messages"].items():
        key = topic.lstrip("/")
        for t, data in messages:
            try:
                out[key].append((t, decode(key, data)))
            except ValueError:
                continue
    return {"samples": out, "metadata": meta}
