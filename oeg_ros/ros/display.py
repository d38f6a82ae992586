"""display: a live web page of the plan, its explanations and the human's verdicts; speaks if asked.

Thin: callbacks hand each payload to the ROS-free
:class:`oeg_ros.human.display_state.DisplayState` and push what it returns
to the browsers through :class:`oeg_ros.human.web.DisplayServer`; a
"Why?" click comes back from the server and is published on
``/human/question``. With ``speak:=true`` each explanation (and answer) is
also said by :class:`oeg_ros.human.speech.Speaker`, and so is each event the
executor's narration tells (a failure, a replan...).
"""

from __future__ import annotations

import sys
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from oeg_ros.core.errors import UsageError
from oeg_ros.human.display_state import DisplayState, speech_key
from oeg_ros.human.speech import Speaker
from oeg_ros.human.web import DisplayServer
from oeg_ros.ros.common import JsonNode, main_for

TOPICS = ("/plan", "/plan_step", "/explanation", "/human/feedback")


class Display(JsonNode):
    """Serve http://host:port/ and keep it in step with the topics."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("display", **kwargs)
        par = self.params()
        host, port, hold, speak, output, folder = (par[n] for n in ("host", "port", "hold_s", "speak", "speech_output",
                                                                  "speech_dir"))
        allowed, token, rate = par["allowed_hosts"], par["token"], par["questions_per_s"]
        if not 0 <= port <= 65535:
            raise UsageError(f"port must be within 0..65535, not {port}")
        self.state = DisplayState(hold_s=hold)
        self._lock = threading.Lock()  # the web thread reads snapshots while ROS callbacks write
        self.speaker = Speaker(folder or Path(tempfile.gettempdir()) / "oeg_ros_speech", output) if speak else None
        self.pub_question = self.json_publisher("/human/question")
        self.server = DisplayServer(host, port, self._snapshot, self._question, allowed_hosts=allowed,
                                    token=token or None, questions_per_s=rate)
        self.url = self.server.start()
        for topic in TOPICS:
            self.json_subscription(topic, self._handler(topic))
        self.create_timer(0.5, self._release)
        where = ""
        if self.speaker is not None:
            to = f" to {self.speaker.folder}" if self.speaker.output.value == "wav" else ""
            where = f"; speaking ({self.speaker.output.value}{to})"
        self.get_logger().info(f"display at {self.url}{where}")
        self.get_logger().info(f"display {self.server.guard.describe()}")
        self.diag.set("url", self.url)

    def close(self) -> None:
        self.server.stop()
        if self.speaker is not None:
            self.speaker.close()

    def _handler(self, topic: str) -> Callable[[dict[str, Any]], None]:
        return lambda payload: self.on_payload(topic, payload)

    def on_payload(self, topic: str, payload: dict[str, Any]) -> None:
        with self._lock:
            events = self.state.ingest(topic, payload)
        self.server.push(events)
        # A why-not's menu of foils is for the page, not to be read out.
        if self.speaker is not None and topic == "/explanation" and payload.get("answer") != "options":
            self.speaker.say(payload["sentence"], speech_key(payload))

    def _release(self) -> None:
        with self._lock:
            events = self.state.release()
        self.server.push(events)
        self.diag.set("questions", self.server.questions)
        self.diag.set("rejected_questions", self.server.rejected)
        self.diag.set("refused_requests", sum(self.server.guard.refused.values()))
        if self.speaker is not None:
            self.diag.set("spoken", self.speaker.count)

    def _snapshot(self) -> dict[str, Any]:
        with self._lock:
            return self.state.snapshot()

    def _question(self, question: dict[str, Any]) -> None:
        self.pub_question(question)  # rclpy publishers are thread-safe


def main(argv: list[str] | None = None) -> int:
    return main_for(Display, "display", argv)


if __name__ == "__main__":
    sys.exit(main())
