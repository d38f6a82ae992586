"""``oeg replay FILE.mcap``: print the transcript of a recorded run, as ``oeg demo`` printed it live.

The transcript is rebuilt from the recorded topics alone (no planner, no
ROS graph): see :func:`oeg_ros.recording.transcript.replay`. ``--messages``
lists the recording itself instead, one message a line, in arrival order.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter

from oeg_ros.core.errors import Exit


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("replay", help="print the transcript of a run recorded with oeg demo --record")
    p.add_argument("file", metavar="FILE.mcap", help="recording (oeg demo --record, or the recorder node)")
    p.add_argument("--messages", action="store_true", help="list every recorded message instead (topic, JSON)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from oeg_ros.recording import recording, transcript

    events = list(recording.read(args.file))
    topics = Counter(e.topic for e in events)
    print(f"oeg replay: {args.file}: {len(events)} messages on {len(topics)} topics", file=sys.stderr)
    if args.messages:
        for e in events:
            print(f"{e.log_time_ns} {e.topic} {json.dumps(e.payload, sort_keys=True)}")
        return Exit.OK
    lines = list(transcript.replay((e.topic, e.payload) for e in events if e.topic != "/diagnostics"))
    for line in lines:
        print(line)
    if not any(line.startswith("summary:") for line in lines):
        print("oeg replay: the recording ends before the run's summary (cut short?)", file=sys.stderr)
        return Exit.FAILURE
    return Exit.OK
