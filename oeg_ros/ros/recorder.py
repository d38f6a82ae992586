"""recorder: write every oeg topic of a run to an MCAP file (what ``ros2 bag record`` would write).

A node of its own, so recording never touches the explainer's timing: it
subscribes to each topic with that topic's QoS (latched topics reach it even
when it starts late), takes the serialized bytes as they came off the wire
and hands them to :class:`oeg_ros.recording.recording.Recording`. Nothing is
decoded here, so a bad message is recorded as sent, which is what a recording
is for.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import String

from oeg_ros.core.errors import UsageError
from oeg_ros.recording.recording import TOPIC_TYPES, Recording
from oeg_ros.ros.common import READ_QOS, JsonNode, main_for

TYPES = {"std_msgs/msg/String": String, "diagnostic_msgs/msg/DiagnosticArray": DiagnosticArray}


class Recorder(JsonNode):
    """Record the oeg topics to ``file`` until shut down; the file is finished on close."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("recorder", **kwargs)
        par = self.params()
        path, diagnostics, self.stop_on_summary = par["file"], par["diagnostics"], par["stop_on_summary"]
        if not path:
            raise UsageError("parameter file is required: the MCAP file to write, e.g. -p file:=run.mcap")
        topics = {t: ty for t, ty in TOPIC_TYPES.items() if diagnostics or t != "/diagnostics"}
        self.recording = Recording(path, topics)
        for topic, type_name in topics.items():
            self.create_subscription(TYPES[type_name], topic, self._writer(topic),  # type: ignore[arg-type]
                                     READ_QOS[topic], raw=True)
        self.get_logger().info(f"recording {len(topics)} topics to {path}")

    def _writer(self, topic: str) -> Callable[[bytes, Any], None]:
        def write(data: bytes, info: Any) -> None:
            self.recording.add(topic, data, int(info.get("source_timestamp", 0) or 0))
            # Noted, not published: publishing on every message would record itself without end.
            self.diag.set("recorded", self.recording.count)
            if self.stop_on_summary and topic == "/human/feedback" and _is_summary(data):
                # The run is over: finish the file now, so whoever waits on this
                # process knows the recording is complete when it exits.
                self.close()
                self.context.try_shutdown()

        return write

    def close(self) -> None:
        if not self.recording.closed:
            self.recording.close()
            self.get_logger().info(f"wrote {self.recording.count} messages to {self.recording.path}")


def _is_summary(data: bytes) -> bool:
    """Tell whether a serialized String on /human/feedback is a summary (not decoded beyond that)."""
    from rclpy.serialization import deserialize_message

    try:
        return json.loads(deserialize_message(data, String).data).get("kind") == "summary"
    except (ValueError, AttributeError):
        return False


def main(argv: list[str] | None = None) -> int:
    return main_for(Recorder, "recorder", argv)


if __name__ == "__main__":
    sys.exit(main())
