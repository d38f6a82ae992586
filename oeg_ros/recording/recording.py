"""Recordings of a run in MCAP, the rosbag2 default storage, free of rclpy.

The recorder node hands this module the serialized (CDR) bytes exactly as
they came off the wire, so a file holds what a ``ros2 bag record`` of the same
topics would hold: one channel per topic with ``cdr`` messages and its
``ros2msg`` schema (the full message definition, dependencies included), which
is what ``ros2 bag play``, Foxglove and rosbags need to decode it. Reading goes
through mcap-ros2-support's decoder; nothing here parses CDR by hand.
"""

from __future__ import annotations

import struct
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from oeg_ros.core.errors import MessageError, UsageError
from oeg_ros.protocol import messages

STRING = "std_msgs/msg/String"
DIAGNOSTICS = "diagnostic_msgs/msg/DiagnosticArray"
TOPIC_TYPES: dict[str, str] = {**dict.fromkeys(messages.TOPICS, STRING), "/diagnostics": DIAGNOSTICS}
"""Every topic a recording of a run holds, with its ROS 2 message type."""

BUILTIN = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 string wstring".split()
)
SEPARATOR = "=" * 80
# Small chunks: a recorder that is killed loses at most one chunk, and the
# writer's memory stays bounded however long the run.
CHUNK_BYTES = 64 * 1024


def _msg_file(pkg: str, name: str) -> Path:
    """Find ``pkg/msg/name.msg`` in the ament index, else in this Python's share/ (pip-installed ROS)."""
    roots: list[Path] = []
    try:
        from ament_index_python.packages import get_package_share_directory

        roots.append(Path(get_package_share_directory(pkg)))
    except Exception:  # noqa: BLE001 - no ament index (AMENT_PREFIX_PATH unset) or package not in it
        pass
    roots.append(Path(sys.prefix) / "share" / pkg)
    for root in roots:
        path = root / "msg" / f"{name}.msg"
        if path.is_file():
            return path
    raise MessageError(f"message definition {pkg}/msg/{name}.msg not found in {', '.join(map(str, roots))}")


def _field_types(text: str, pkg: str) -> list[tuple[str, str]]:
    """Return the (package, type) of every non-builtin field in a .msg text, in order."""
    out = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        base = line.split()[0].split("[", 1)[0].split("<=", 1)[0]
        if base in BUILTIN:
            continue
        parts = base.split("/")
        if len(parts) == 1:
            out.append(("std_msgs", "Header") if base == "Header" else (pkg, base))
        else:
            out.append((parts[0], parts[-1]))
    return out


def message_definition(type_name: str) -> str:
    """Return the ``ros2msg`` schema text of ``pkg/msg/Type``: its .msg text, then each dependency's.

    The layout (a line of 80 '=' and ``MSG: pkg/Type`` before each
    dependency, depth first, each once) is the one rosbag2 writes.
    """
    pkg, _, name = type_name.split("/")
    main = _msg_file(pkg, name).read_text()
    parts: list[str] = []
    seen: set[tuple[str, str]] = {(pkg, name)}

    def visit(text: str, owner: str) -> None:
        for dep in _field_types(text, owner):
            if dep in seen:
                continue
            seen.add(dep)
            dep_text = _msg_file(*dep).read_text()
            parts.append(f"{SEPARATOR}\nMSG: {dep[0]}/{dep[1]}\n{dep_text.rstrip()}")
            visit(dep_text, dep[0])

    visit(main, pkg)
    return "\n".join([main.rstrip(), *parts]) + "\n"


class Recording:
    """An MCAP file being written; ``add`` is thread-safe and keeps arrival order."""

    def __init__(self, path: str | Path, topics: dict[str, str] | None = None) -> None:
        from mcap.writer import Writer

        self.path = Path(path)
        if not self.path.parent.is_dir():
            raise UsageError(f"cannot record to {self.path}: folder {self.path.parent} does not exist")
        try:
            self._file: IO[bytes] = self.path.open("wb")
        except OSError as err:
            raise UsageError(f"cannot record to {self.path}: {err.strerror}") from None
        self._writer = Writer(self._file, chunk_size=CHUNK_BYTES)
        self._writer.start(profile="ros2", library="oeg_ros")
        self._lock = threading.Lock()
        self._channels: dict[str, int] = {}
        self.count = 0
        schemas: dict[str, int] = {}
        for topic, type_name in (topics or TOPIC_TYPES).items():
            if type_name not in schemas:
                schemas[type_name] = self._writer.register_schema(
                    name=type_name, encoding="ros2msg", data=message_definition(type_name).encode()
                )
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding="cdr", schema_id=schemas[type_name]
            )
        self._closed = False
        self._last = 0

    def add(self, topic: str, data: bytes, publish_time_ns: int = 0) -> None:
        """Append one serialized message as received; its log time is the receipt time.

        Log times strictly increase, so readers that sort by log time (all do)
        see the messages in the order they arrived.
        """
        with self._lock:
            if self._closed:
                return
            now = max(time.time_ns(), self._last + 1)
            self._last = now
            self._writer.add_message(
                self._channels[topic], log_time=now, data=data, publish_time=publish_time_ns or now,
                sequence=self.count,
            )
            self.count += 1

    @property
    def closed(self) -> bool:
        return self._closed

    def close(self) -> None:
        """Write the summary and close the file (a file closed this way is indexed for fast reading)."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._writer.finish()
            self._file.close()


@dataclass(frozen=True)
class Event:
    """One recorded message: its topic, its payload (JSON topics) or fields (/diagnostics), its receipt time."""

    topic: str
    payload: dict[str, Any]
    log_time_ns: int


def read(path: str | Path) -> Iterator[Event]:
    """Yield the messages of a recording in the order they were received.

    A file whose writer was killed has no summary: it is read as a stream,
    up to its last whole chunk. Payloads of the JSON topics are validated
    against their schemas; a bad one raises :class:`MessageError` naming the
    topic and its position.
    """
    from mcap.exceptions import EndOfFile, McapError
    from mcap.reader import NonSeekingReader, SeekingReader
    from mcap_ros2.decoder import DecoderFactory

    p = Path(path)
    if not p.is_file():
        raise UsageError(f"recording {p} not found")
    with p.open("rb") as fh:
        try:
            reader: SeekingReader | NonSeekingReader = SeekingReader(fh, decoder_factories=[DecoderFactory()])
            whole = reader.get_summary() is not None
        except (McapError, EndOfFile, ValueError, struct.error):
            whole = False
        if not whole:
            fh.seek(0)
            reader = NonSeekingReader(fh, decoder_factories=[DecoderFactory()])
        n = 0
        try:
            # Log times strictly increase in file order (see Recording.add), so
            # file order and time order agree; a stream is read in file order.
            for _schema, channel, message, ros_msg in reader.iter_decoded_messages(log_time_order=False):
                yield _event(p, n, channel.topic, ros_msg, message.log_time)
                n += 1
        except (McapError, EndOfFile, ValueError, struct.error) as err:
            if whole:
                raise UsageError(f"{p} is not a readable MCAP recording: {err or type(err).__name__}") from None
            if n == 0:
                raise UsageError(f"{p} is not a readable MCAP recording: no whole chunk of messages in it "
                                 f"(not MCAP, or its writer was killed before the first {CHUNK_BYTES // 1024} KiB)"
                                 ) from None
            # else: cut short; what was read is what there is


def _event(p: Path, n: int, topic: str, ros_msg: Any, log_time: int) -> Event:
    if topic in messages.TOPICS:
        try:
            payload = messages.decode(messages.TOPICS[topic], ros_msg.data)
        except MessageError as err:
            raise err.with_context(f"{p}: message {n} on {topic}") from None
    else:
        payload = _fields(ros_msg)
    return Event(topic, payload, log_time)


def _fields(msg: Any) -> dict[str, Any]:
    """Turn a decoded ROS message (mcap-ros2-support's dynamic classes) into plain data."""
    def plain(v: Any) -> Any:
        if isinstance(v, list | tuple):
            return [plain(x) for x in v]
        if hasattr(v, "__slots__"):
            return {k: plain(getattr(v, k)) for k in v.__slots__}
        return v

    out = plain(msg)
    return out if isinstance(out, dict) else {"value": out}
