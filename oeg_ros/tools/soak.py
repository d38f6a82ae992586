"""``oeg soak``: a long mission on ROS 2, checking that nothing is lost or repeated and memory stays flat.

The three nodes run as processes (as ``oeg demo`` starts them) with 0 s
steps; the executor runs the mission many times over, each from the initial
state, and fails a step every few dozen steps so that it replans. A
monitor node counts the traffic, and every node's resident memory is
sampled once a second. The figures are printed, never asserted by a timed
test: the command exits 1 if a step was lost or repeated, a clearance timed
out, a message was dropped, or a node grew more than ``--max-growth-mb``
after warm-up.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING

from oeg_ros.core.errors import Exit
from oeg_ros.planners.pddl_io import PLANNERS
from oeg_ros.resources import demo_dir
from oeg_ros.tools.args import positive_float, positive_int
from oeg_ros.tools.demo import death_signal, demo_env, node_command, ros_args

if TYPE_CHECKING:
    from oeg_ros.ros.monitor import Monitor

NODES = ("explainer", "mock_human", "rover_executor")
DROPS = ("invalid", "oversized", "stale", "duplicate", "foreign", "out_of_turn", "evicted", "errors")


def add_parser(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser("soak", help="long mission on ROS 2: nothing lost or repeated, memory flat")
    d = demo_dir()
    p.add_argument("--robot-domain", default=str(d / "demo_robot_domain.pddl"))
    p.add_argument("--robot-problem", default=str(d / "demo_problem.pddl"))
    p.add_argument("--human-domain", default=str(d / "demo_human_domain.pddl"))
    p.add_argument("--missions", type=positive_int, default=120, help="times the mission is run (18 steps each)")
    p.add_argument("--fail-every", type=positive_int, default=40, help="a step fails every this many steps")
    p.add_argument("--warmup", type=float, default=0.2, help="fraction of the missions counted as warm-up")
    p.add_argument("--max-growth-mb", type=positive_float, default=50.0,
                   help="largest growth of a node's memory after warm-up")
    p.add_argument("--planner", choices=PLANNERS, default=PLANNERS[0])
    p.add_argument("--planner-timeout", type=positive_float, default=120.0, help="seconds per planner call")
    p.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: a random one, 1-101)")
    p.add_argument("--run-timeout", type=positive_float, default=7200.0, help="give up after this many seconds")
    p.add_argument("--idle-timeout", type=positive_float, default=120.0,
                   help="give up when no message came for this many seconds after the first mission")
    p.set_defaults(func=run)


def rss_mb(pid: int) -> float | None:
    """Return the resident memory of a process in MB (None once it is gone)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None


class Samples:
    """Memory of each node over the run; the baseline is taken when warm-up ends."""

    def __init__(self) -> None:
        self.now: dict[str, float] = {}
        self.base: dict[str, float] = {}
        self.peak_after: dict[str, float] = {}
        self.first: dict[str, float] = {}

    def take(self, procs: dict[str, subprocess.Popen[bytes]], warm: bool) -> None:
        for name, proc in procs.items():
            mb = rss_mb(proc.pid)
            if mb is None:
                continue
            self.first.setdefault(name, mb)
            self.now[name] = mb
            if warm:
                self.base.setdefault(name, mb)
                self.peak_after[name] = max(self.peak_after.get(name, mb), mb)

    def growth(self, name: str) -> float:
        base = self.base.get(name, self.first.get(name, 0.0))
        return max(self.peak_after.get(name, base), self.now.get(name, base)) - base


def commands(args: argparse.Namespace) -> dict[str, list[str]]:
    models = {"robot_domain": args.robot_domain, "robot_problem": args.robot_problem}
    planning = {"planner": args.planner, "planner_timeout_s": float(args.planner_timeout)}
    human = {**models, "human_domain": args.human_domain, **planning}
    return {
        "explainer": node_command("explainer") + ros_args(human),
        "mock_human": node_command("mock_human") + ros_args(human),
        "rover_executor": node_command("rover_executor") + ros_args(
            {**models, **planning, "step_duration_s": 0.0, "missions": args.missions,
             "fail_every": args.fail_every, "min_subscribers": 3, "clearance_timeout_s": 600.0}),
    }


def validation_figures() -> None:
    """Print what reading a bad and a large good message costs (decode = parse + schema check)."""
    import json
    import tracemalloc

    from oeg_ros.protocol import messages

    step = {"index": 0, "action": "navigate", "args": ["rover0", "waypoint1", "waypoint2"]}
    cases = {
        "bad plan, 80000 empty steps": {"plan_id": "a-1", "steps": [{}] * 80000, "cost": 0, "prefix": []},
        "bad PENDING, record of 60000 {}": {"plan_id": "a-1", "step": step, "status": "PENDING",
                                            "record": [{}] * 60000},
        "good plan, 3000 steps": {"plan_id": "a-1", "steps": [dict(step, index=i) for i in range(3000)],
                                  "cost": 3000, "prefix": []},
    }
    schema = {"bad plan, 80000 empty steps": "plan", "bad PENDING, record of 60000 {}": "plan_step",
              "good plan, 3000 steps": "plan"}
    for name, payload in cases.items():
        text = json.dumps(payload, separators=(",", ":"))
        def decode(kind: str = schema[name], text: str = text) -> str:
            try:
                messages.decode(kind, text)
                return "valid"
            except messages.MessageError as err:
                return str(err).split(": ", 1)[-1][:60]

        decode()  # the schema's checking code is compiled once per process
        t0 = time.perf_counter()
        json.loads(text)
        parse = time.perf_counter() - t0
        t0 = time.perf_counter()
        verdict = decode()
        took = time.perf_counter() - t0
        tracemalloc.start()  # apart from the timing: tracing slows allocation down
        decode()
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        print(f"  decode {name} ({len(text) / 1024:.0f} KiB): {took * 1000:.1f} ms (parsing alone "
              f"{parse * 1000:.1f} ms), peak {peak / 2**20:.1f} MiB; {verdict}")


def run(args: argparse.Namespace) -> int:
    from oeg_ros.ros.monitor import Monitor

    print("message validation (first error; see oeg_ros/protocol/messages.py):")
    validation_figures()
    tmp = tempfile.TemporaryDirectory(prefix="oeg-soak-")
    env = demo_env(args.domain_id, tmp.name)
    print(f"oeg soak: {args.missions} missions of {Path(args.robot_problem).name}, a failure every "
          f"{args.fail_every} steps, 0 s steps; ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}", flush=True)
    monitor = Monitor(int(env["ROS_DOMAIN_ID"]))
    procs: dict[str, subprocess.Popen[bytes]] = {}
    samples = Samples()
    start = time.monotonic()
    try:
        hook = death_signal()
        for name, cmd in commands(args).items():
            log = (Path(tmp.name) / f"{name}.log").open("wb")
            procs[name] = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, preexec_fn=hook)
        warm_after = max(1, round(args.missions * args.warmup))
        last_report = [0.0]

        def tick() -> None:
            samples.take(procs, warm=len(monitor.summaries) >= warm_after)
            if time.monotonic() - last_report[0] > 30:
                last_report[0] = time.monotonic()
                mem = ", ".join(f"{n} {samples.now.get(n, 0):.0f} MB" for n in NODES)
                print(f"  {time.monotonic() - start:6.0f} s: mission {len(monitor.summaries)}/{args.missions}, "
                      f"{sum(monitor.executing.values())} steps; {mem}", flush=True)

        def finished() -> bool:
            # Also stop when the topics fell silent mid-run (a step lost, the mission stalled).
            stalled = monitor.summaries and time.monotonic() - monitor.last_event > args.idle_timeout
            return (len(monitor.summaries) >= args.missions or bool(stalled)
                    or any(p.poll() is not None for p in procs.values()))

        ok = monitor.spin_until(finished, args.run_timeout, tick)
        monitor.spin_until(lambda: False, 2.0, tick)  # the last diagnostics and verdicts
        dead = [n for n, p in procs.items() if p.poll() is not None]
        return report(args, monitor, samples, time.monotonic() - start, ok, dead, Path(tmp.name))
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.terminate()
        for proc in procs.values():
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
        monitor.close()
        tmp.cleanup()


def report(args: argparse.Namespace, m: Monitor, samples: Samples, wall: float, ok: bool, dead: list[str],
           logs: Path) -> int:
    steps = [k for k in m.executing]
    twice = sum(1 for k in steps if m.executing[k] > 1 or m.verdicts[k] > 1)
    unjudged = sum(1 for k in steps if m.verdicts[k] == 0)
    repeated = sum(1 for k, n in m.explained.items() if n > 1)
    drops = {n: {k: int(m.diag.get(n, {}).get(k, 0)) for k in DROPS if int(m.diag.get(n, {}).get(k, 0))}
             for n in NODES}
    timeouts = int(m.diag.get("rover_executor", {}).get("timeouts", 0))
    last = m.summaries[-1] if m.summaries else {}
    print(f"missions: {len(m.summaries)} of {args.missions}; plans: {len(set(m.plans))} "
          f"(missions and replans after a failure); wall {wall:.0f} s")
    print(f"steps executed: {len(steps) - len(m.ends)} (and {len(m.ends)} plan ends); judged once: "
          f"{len(steps) - twice - unjudged}, repeated: {twice}, never judged: {unjudged}; "
          f"surprises: {last.get('surprises', '?')}")
    print(f"explanations: {sum(m.explained.values())}, repeated: {repeated}; clearance timeouts: {timeouts}; "
          f"dropped or evicted: {drops}")
    print("memory (RSS, MB)      start  after warm-up    end  growth after warm-up")
    for n in NODES:
        print(f"  {n:<18} {samples.first.get(n, 0):6.0f} {samples.base.get(n, 0):14.0f} "
              f"{samples.now.get(n, 0):6.0f} {samples.growth(n):+21.1f}")
    bad = []
    if not ok or len(m.summaries) < args.missions:
        why = ", ".join(f"{n} exited" for n in dead) or (
            f"no message for {args.idle_timeout:g} s" if m.summaries else f"timeout after {args.run_timeout:g} s")
        bad.append(f"the run did not finish ({why})")
        for n in dead or NODES:
            tail = (logs / f"{n}.log").read_text(errors="replace").splitlines()[-5:]
            print(f"--- {n} (last lines of its log)\n" + "\n".join(tail), file=sys.stderr)
    if twice or unjudged or repeated or timeouts or any(drops.values()) or last.get("surprises"):
        bad.append("something was lost, repeated, dropped or surprising")
    grown = [n for n in NODES if samples.growth(n) > args.max_growth_mb]
    if grown:
        bad.append(f"memory grew more than {args.max_growth_mb:g} MB after warm-up: {', '.join(grown)}")
    for b in bad:
        print(f"oeg soak: {b}", file=sys.stderr)
    return Exit.FAILURE if bad else Exit.OK
