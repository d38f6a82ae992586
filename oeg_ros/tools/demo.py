"""``oeg demo``: run the three nodes as separate processes and print what the human experiences.

This module only launches processes (as a user would with ``ros2 run``) and
relays the mock human's transcript; it imports no ROS code. Every run gets
its own ROS_DOMAIN_ID with discovery limited to this machine, so two demos
(or a demo and the tests) never talk to each other.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import random
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

from oeg_ros.core.errors import Exit
from oeg_ros.core.explicability import MODES
from oeg_ros.planners.pddl_io import PLANNERS
from oeg_ros.protocol.session import NODE_STRATEGIES
from oeg_ros.protocol.timing import StepClock, read_events
from oeg_ros.ros import params
from oeg_ros.tools.args import positive_float

SUMMARY = re.compile(r"^summary: steps=(\d+) explanations=(\d+) features=(\d+) surprises=(\d+)(?: late=(\d+))?$")
NODES = {"rover_executor": "executor", "explainer": "explainer", "mock_human": "mock_human", "display": "display",
         "recorder": "recorder", "plansys2_bridge": "plansys2_bridge", "plansys2_executor_sim": "plansys2_executor"}
EXECUTORS = ("oeg", "plansys2")
RECORDER_WAIT_S = 30.0  # longest wait for the recorder to finish its file once the summary is out


def add_parser(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser("demo", help="run executor, explainer and mock human on ROS 2 and narrate the plan")
    # The nodes' own defaults (ros/params.py), where the demo uses the same.
    node, ex, disp = (functools.partial(params.default, n)
                      for n in (params.EXPLAINER, params.EXECUTOR, params.DISPLAY))
    p.add_argument("--robot-domain", default=node("robot_domain"), help="robot's PDDL domain (M^R)")
    p.add_argument("--robot-problem", default=node("robot_problem"), help="robot's PDDL problem")
    p.add_argument("--human-domain", default=node("human_domain"), help="human's PDDL domain (M^H)")
    p.add_argument("--human-problem", default=None, help="human's PDDL problem (default: the robot's)")
    p.add_argument("--strategy", choices=NODE_STRATEGIES, default=node("strategy"),
                   help="'none' shows what would surprise")
    p.add_argument("--explicability", choices=MODES, default=node("explicability"))
    p.add_argument("--phrases", default=None, help="YAML narration phrases (default: the demo's, on the demo models)")
    p.add_argument("--planner", choices=PLANNERS, default=node("planner"))
    p.add_argument("--planner-timeout", type=positive_float, default=120.0, help="seconds per planner call")
    p.add_argument("--max-wait", type=float, default=0.0, metavar="SECONDS",
                   help="longest wait of a step for its check; past it the explainer gives a safe explanation, "
                        "not minimal (docs/deadlines.md); 0: no bound")
    p.add_argument("--step-duration", type=float, default=ex("step_duration_s"), help="simulated seconds per step")
    p.add_argument("--fail-at-step", type=int, default=ex("fail_at_step"),
                   help="inject a failure at this step (replan)")
    p.add_argument("--wait-at-step", type=int, default=-1,
                   help="plansys2: this step waits 3 s for its requirements first, which shifts the plan (told)")
    p.add_argument("--clearance-timeout", type=positive_float, default=900.0,
                   help="longest wait of the executor for the explainer, per step")
    p.add_argument("--executor", choices=EXECUTORS, default="oeg",
                   help="oeg: rover_executor waits for each explanation; plansys2: a simulated PlanSys2 executor "
                        "(waits for nobody) followed by plansys2_bridge")
    p.add_argument("--start-delay", type=float, default=30.0,
                   help="plansys2: seconds from publishing the plan to its first action (the explainer's head start)")
    p.add_argument("--plan", default=None, help="plansys2: the plan PlanSys2 runs, any valid one (default: optimal)")
    p.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: a random one, 1-101)")
    p.add_argument("--record", metavar="FILE.mcap", default=None,
                   help="also record every oeg topic to this MCAP file (replay: oeg replay FILE.mcap)")
    p.add_argument("--run-timeout", type=positive_float, default=900.0, help="give up after this many seconds")
    p.add_argument("--verbose", action="store_true", help="also show the nodes' logs")
    p.add_argument("--display", action="store_true", help="also run the live display and open it in a browser")
    p.add_argument("--display-port", type=int, default=disp("port"), help="port of the live display (0: any free one)")
    p.add_argument("--speak", action="store_true",
                   help="say each explanation with espeak-ng (WAV files in --speech-dir without an audio device)")
    p.add_argument("--speech-dir", default=disp("speech_dir"),
                   help="folder of the WAV files (default: <tmp>/oeg_ros_speech)")
    p.add_argument("--timeline", default=None, metavar="FILE.png",
                   help="draw when each step was announced, cleared, started and finished, and when the "
                        "explainer's planner calls ran")
    p.set_defaults(func=run)


def death_signal() -> Callable[[], None] | None:
    """Return a pre-exec hook that makes Linux SIGTERM a node when the demo dies (None elsewhere).

    libc is loaded here, in the parent; the child only makes the system call.
    """
    try:
        import ctypes

        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None  # not Linux: stop() still ends the nodes on every normal exit
    return lambda: prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


def node_command(name: str) -> list[str]:
    """Return the console script next to this Python (what ``ros2 run oeg_ros <name>`` starts)."""
    script = Path(sys.executable).parent / name
    if script.is_file() and os.access(script, os.X_OK):
        return [str(script)]
    return [sys.executable, "-m", f"oeg_ros.ros.{NODES[name]}"]


def ros_args(params: dict[str, object]) -> list[str]:
    out = ["--ros-args"]
    for key, value in params.items():
        if isinstance(value, bool):
            text = "true" if value else "false"
        elif isinstance(value, str):
            text = "''" if value == "" else value
        else:
            text = str(value)
        out += ["-p", f"{key}:={text}"]
    return out


def demo_env(domain_id: int | None, log_dir: str) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id if domain_id is not None else random.randrange(1, 102))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_STATIC_PEERS", None)
    env.setdefault("ROS_LOG_DIR", log_dir)
    env["PYTHONUNBUFFERED"] = "1"
    return env


def commands(args: argparse.Namespace, logs: Path | None = None) -> dict[str, list[str]]:
    """Return each node's command line; with ``logs``, the explainer and executor keep event logs there."""
    timeline = {name: str(logs / f"{name}.events") if logs else "" for name in ("explainer", "rover_executor")}
    models = {"robot_domain": args.robot_domain, "robot_problem": args.robot_problem}
    human = {"human_domain": args.human_domain or args.robot_domain, "human_problem": args.human_problem or ""}
    planning = {"planner": args.planner, "planner_timeout_s": float(args.planner_timeout)}
    if args.executor == "plansys2":
        return plansys2_commands(args, models, human, planning)
    out = {
        "explainer": node_command("explainer") + ros_args(
            {**models, **human, **planning, "strategy": args.strategy, "explicability": args.explicability,
             "phrases": "auto" if args.phrases is None else args.phrases, "timeline_file": timeline["explainer"],
             "max_wait_s": float(getattr(args, "max_wait", 0.0))}),
        "mock_human": node_command("mock_human") + ros_args(
            {**models, **human, **planning, "explicability": args.explicability, "transcript": True}),
    }
    if args.display or args.speak:
        # The display serves the page and speaks; it starts before the executor, which waits for it.
        display = node_command("display") + ros_args(
            {"port": args.display_port, "speak": bool(args.speak), "speech_dir": args.speech_dir})
        out = {"display": display, **out}
    if getattr(args, "record", None):
        # Before the executor, which then waits for it too: the recording starts with the first step.
        out["recorder"] = node_command("recorder") + ros_args(
            {"file": str(Path(args.record).resolve()), "stop_on_summary": True})
    # Last: the executor starts the plan once every other node listens on /plan_step.
    out["rover_executor"] = node_command("rover_executor") + ros_args(
        {**models, **planning, "step_duration_s": float(args.step_duration), "fail_at_step": args.fail_at_step,
         "clearance_timeout_s": float(args.clearance_timeout), "min_subscribers": len(out),
         "timeline_file": timeline["rover_executor"], "phrases": "auto" if args.phrases is None else args.phrases})
    return out


def plansys2_commands(args: argparse.Namespace, models: dict[str, object], human: dict[str, object],
                      planning: dict[str, object]) -> dict[str, list[str]]:
    """The bridge and the mock human watching PlanSys2's topics, then the simulated PlanSys2 executor."""
    return {
        "plansys2_bridge": node_command("plansys2_bridge") + ros_args(
            {**models, **human, **planning, "strategy": args.strategy, "explicability": args.explicability,
             "phrases": "auto" if args.phrases is None else args.phrases}),
        "mock_human": node_command("mock_human") + ros_args(
            {**models, **human, **planning, "explicability": args.explicability, "transcript": True,
             "source": "plansys2", "explanation_wait_s": float(args.run_timeout)}),
        "plansys2_executor_sim": node_command("plansys2_executor_sim") + ros_args(
            {**models, **planning, "step_duration_s": float(args.step_duration), "fail_at_step": args.fail_at_step,
             "start_delay_s": float(args.start_delay), "plan_file": args.plan or "", "min_subscribers": 2,
             "wait_at_step": args.wait_at_step}),
    }


class Demo:
    """The three processes, the relayed transcript and the summary it ends with."""

    def __init__(self, args: argparse.Namespace, quiet: bool = False) -> None:
        self.args, self.quiet = args, quiet  # quiet: parse the transcript without printing it (oeg bench --online)
        self.tmp = tempfile.TemporaryDirectory(prefix="oeg-demo-")
        self.env = demo_env(args.domain_id, self.tmp.name)
        self.procs: dict[str, subprocess.Popen[str]] = {}
        self.logs: dict[str, Path] = {}
        self.summary: tuple[int, ...] | None = None
        self.finished = threading.Event()

    def start(self) -> None:
        # The executor waits until both others subscribe to /plan_step, so it starts last.
        hook = death_signal()  # the demo has no other thread yet, so a pre-exec hook is safe
        for name, cmd in commands(self.args, Path(self.tmp.name)).items():
            self.logs[name] = Path(self.tmp.name) / f"{name}.log"
            err = None if self.args.verbose and name != "display" else self.logs[name].open("w")
            out = subprocess.PIPE if name == "mock_human" else err
            self.procs[name] = subprocess.Popen(cmd, env=self.env, stdout=out, stderr=err, text=True,
                                                preexec_fn=hook)
        threading.Thread(target=self._relay, daemon=True).start()
        if "display" in self.procs:
            threading.Thread(target=self._open_display, daemon=True).start()

    def _open_display(self) -> None:
        """Print the display's URL once it serves (and open it in a browser with --display)."""
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and self.procs["display"].poll() is None:
            text = self.logs["display"].read_text(errors="replace") if self.logs["display"].is_file() else ""
            m = re.search(r"display at (http://[^\s;]+)(.*)", text)
            if m:
                print(f"oeg demo: live display at {m.group(1)}{m.group(2)}", flush=True)
                if self.args.display:
                    import webbrowser

                    webbrowser.open(m.group(1))  # beside the terminal transcript; no browser: nothing happens
                return
            time.sleep(0.2)

    def _relay(self) -> None:
        stream = self.procs["mock_human"].stdout
        assert stream is not None
        for line in stream:
            if not self.quiet:
                print(line.rstrip("\n"), flush=True)
            m = SUMMARY.match(line.strip())
            if m:
                self.summary = tuple(int(x or 0) for x in m.groups())
                self.finished.set()
        self.finished.set()

    def wait(self) -> str | None:
        """Wait for the summary; return the name of a node that died first, if one did."""
        deadline = time.monotonic() + self.args.run_timeout
        while not self.finished.wait(0.2):
            for name, proc in self.procs.items():
                # The recorder ends by itself, with code 0, once it has recorded the summary.
                if proc.poll() is not None and not (name == "recorder" and proc.returncode == 0):
                    return name
            if time.monotonic() > deadline:
                return "timeout"
        if self.summary is None:
            # The transcript ended without a summary: the mock human is exiting. Name whichever
            # node ended, so its own exit code and error line are reported, not a vague failure.
            end = time.monotonic() + 10.0
            while time.monotonic() < end:
                for name, proc in self.procs.items():
                    if proc.poll() is not None:
                        return name
                time.sleep(0.1)
        return None

    def wait_recorder(self) -> int | None:
        """Wait (bounded) for the recorder to finish its file after the summary; return its exit code."""
        proc = self.procs.get("recorder")
        if proc is None:
            return None
        try:
            return proc.wait(timeout=RECORDER_WAIT_S)
        except subprocess.TimeoutExpired:
            return None  # stop() ends it with SIGINT, which finishes the file too

    def stop(self) -> None:
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc in self.procs.values():
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()

    def events(self) -> list[dict[str, object]]:
        """Return the explainer's and the executor's events of this run, in time order."""
        return read_events(Path(self.tmp.name) / f"{name}.events" for name in ("explainer", "rover_executor"))

    def tail(self, name: str, lines: int = 5) -> str:
        path = self.logs.get(name)
        if path is None or not path.is_file():
            return ""
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])


def run(args: argparse.Namespace) -> int:
    # 0..232 is what ROS accepts on Linux; 102..232 can meet ephemeral ports, hence the random default's range.
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        print("oeg demo: error: --domain-id must be within 0..232 (the range ROS accepts on Linux)", file=sys.stderr)
        return Exit.USAGE
    if args.max_wait < 0:
        print("oeg demo: error: --max-wait must be >= 0 (0: no bound)", file=sys.stderr)
        return Exit.USAGE
    if args.record and not Path(args.record).resolve().parent.is_dir():
        print(f"oeg demo: error: cannot record to {args.record}: its folder does not exist", file=sys.stderr)
        return Exit.USAGE
    demo = Demo(args)
    env = demo.env
    human = args.human_domain or args.robot_domain
    print(f"oeg demo: strategy {args.strategy}; ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}, discovery on localhost only")
    print(f"  robot model: {args.robot_domain} + {args.robot_problem}")
    print(f"  human model: {human} + {args.human_problem or args.robot_problem}")
    if args.executor == "plansys2":
        print(f"  (PlanSys2 waits for nobody: its first action starts {args.start_delay:g} s after its plan; an "
              "explanation that comes after its action started is flagged late)", flush=True)
    if args.strategy == "none":
        print("  (no explanations: the human's surprises show what it would not have expected)", flush=True)
    else:
        print("  (the explainer clears each step as soon as it has checked it; it searches ahead while the "
              "robot moves)", flush=True)
    try:
        demo.start()
        dead = demo.wait()
    except KeyboardInterrupt:
        demo.stop()
        return Exit.INTERRUPTED
    if dead is not None and demo.summary is None:
        code = demo.procs[dead].returncode if dead in demo.procs else None
        demo.stop()
        if dead == "timeout":
            print(f"oeg demo: error: no summary within {args.run_timeout:g} s", file=sys.stderr)
            return Exit.FAILURE
        print(f"oeg demo: error: {dead} exited with code {code} before the plan finished:", file=sys.stderr)
        print(demo.tail(dead), file=sys.stderr)
        return int(code) if code else Exit.FAILURE
    if args.record:
        code = demo.wait_recorder()
        if code not in (0, None):
            demo.stop()
            print(f"oeg demo: error: the recorder exited with code {code}:\n{demo.tail('recorder')}", file=sys.stderr)
            return int(code)
    demo.stop()
    if demo.summary is None:
        print("oeg demo: error: the mock human ended without a summary", file=sys.stderr)
        return Exit.FAILURE
    events = demo.events()
    if args.executor == "plansys2":
        # The step clock and the timeline are the oeg executor's (PlanSys2 keeps no such log).
        if args.timeline:
            print("oeg demo: --timeline is not drawn with --executor plansys2", file=sys.stderr)
    else:
        print(StepClock.from_events(events).figures().line(), flush=True)
    if args.timeline and args.executor != "plansys2":
        from oeg_ros.tools.timeline import breakdown, draw

        png = Path(args.timeline)
        draw(png, events, f"oeg demo: strategy {args.strategy}, {Path(args.robot_problem).name}")
        data = png.with_suffix(".jsonl")  # the events drawn, for a closer look
        data.write_text("".join(json.dumps(e, sort_keys=True) + "\n" for e in events), encoding="utf-8")
        print(f"oeg demo: timeline written to {png} (its events: {data})", file=sys.stderr)
        print(f"oeg demo: {breakdown(events)}", file=sys.stderr)
    surprises = demo.summary[3]
    if len(demo.summary) > 4 and demo.summary[4]:
        print(f"oeg demo: {demo.summary[4]} explanation(s) came after their step had started", file=sys.stderr)
    if surprises:
        print(f"oeg demo: the human was surprised {surprises} time(s)", file=sys.stderr)
        return Exit.FAILURE
    return Exit.OK

