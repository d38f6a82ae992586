"""``oeg bench --online``: the three nodes on each rovers problem, and where the robot waited for them.

Why: the offline bench says how long a strategy takes; what a user deploys
is the robot, which must not stand still for its narrator. This runs what
``oeg demo`` runs (the nodes as processes, real-time steps, the wait bound of
docs/deadlines.md) per problem and prints the executor's step clock
(:mod:`oeg_ros.protocol.timing`), the mock human's surprises, and the
features told beside the offline oeg result, so the price of the bound in
features is on the same line as the seconds it saves.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from oeg_ros.core.errors import Exit
from oeg_ros.protocol.timing import StepClock
from oeg_ros.tools import demo


@dataclass
class OnlineRow:
    problem: str
    status: str  # "ok", or why the run gave no summary
    steps: int = 0
    explanations: int = 0
    features: int = 0
    offline_features: int | None = None  # oeg's total in the offline bench (--against), when known
    deadlines: int = 0  # steps cleared with a safe explanation
    deadline_features: int = 0  # the changes those explanations gave
    first_clearance_s: float | None = None
    waited_s: float = 0.0
    longest_wait_s: float = 0.0
    run_s: float | None = None
    surprises: int = 0


HEADER = (f"{'problem':<8}{'status':<8}{'steps':>6}{'expl':>5}{'feat':>5}{'offl':>5}{'added':>6}{'dl':>4}"
          f"{'dl_feat':>8}{'first_s':>8}{'waited_s':>9}{'longest_s':>10}{'run_s':>8}{'surpr':>6}")


def line(r: OnlineRow) -> str:
    def f(x: float | None) -> str:
        return "-" if x is None else f"{x:.2f}"

    offl = "-" if r.offline_features is None else str(r.offline_features)
    added = "-" if r.offline_features is None or r.status != "ok" else f"{r.features - r.offline_features:+d}"
    return (f"{r.problem:<8}{r.status[:7]:<8}{r.steps:>6}{r.explanations:>5}{r.features:>5}{offl:>5}{added:>6}"
            f"{r.deadlines:>4}{r.deadline_features:>8}{f(r.first_clearance_s):>8}{f(r.waited_s):>9}"
            f"{f(r.longest_wait_s):>10}{f(r.run_s):>8}{r.surprises:>6}")


def offline_features(path: str | None) -> dict[str, int]:
    """Return oeg's total features per problem from an ``oeg bench --json`` file (empty without one)."""
    if not path:
        return {}
    rows = json.loads(Path(path).read_text(encoding="utf-8"))
    return {r["problem"]: int(r["total"]) for r in rows if r.get("strategy") == "oeg" and r.get("status") == "ok"}


def demo_args(robot_domain: Path, problem: Path, human_domain: Path, args: argparse.Namespace) -> argparse.Namespace:
    """Return ``oeg demo``'s arguments for one problem (its own parser, so every default is the demo's)."""
    parser = argparse.ArgumentParser()
    demo.add_parser(parser.add_subparsers())
    argv = ["demo", "--robot-domain", str(robot_domain), "--robot-problem", str(problem),
            "--human-domain", str(human_domain), "--strategy", "oeg", "--planner", args.planner,
            "--planner-timeout", str(args.timeout), "--step-duration", str(args.step_duration),
            "--max-wait", str(args.max_wait), "--run-timeout", str(args.run_timeout)]
    if args.domain_id is not None:
        argv += ["--domain-id", str(args.domain_id)]
    return parser.parse_args(argv)


def run_one(name: str, dargs: argparse.Namespace) -> OnlineRow:
    """Run the nodes once on one problem; return its figures (status names the node that failed, if one did)."""
    run = demo.Demo(dargs, quiet=True)
    try:
        run.start()
        dead = run.wait()
    finally:
        run.stop()
    events = run.events()
    timing = StepClock.from_events(events).figures()
    cut = [e for e in events if e.get("node") == "explainer" and e.get("event") == "cleared"
           and e.get("reason") == "deadline"]
    given = sum(n for e in cut if isinstance(n := e.get("changes"), int))
    status, summary = "ok", run.summary or (0, 0, 0, 0)
    if run.summary is None:  # the robot's figures still count; the mock human's are missing
        status = "timeout" if dead == "timeout" else f"{dead} died"
        print(f"[online] {name}: {status}\n{run.tail(dead) if dead and dead != 'timeout' else ''}", file=sys.stderr)
    steps, explanations, features, surprises = summary[:4]
    return OnlineRow(name, status, steps, explanations, features, None, len(cut), given, timing.first_clearance_s,
                     round(timing.waited_s, 2), round(timing.longest_wait_s, 2), timing.run_s, surprises)


def main(args: argparse.Namespace, data: Path, problems: list[tuple[str, Path]]) -> int:
    """Run every (name, problem file) of ``data``'s rover pair in turn; print a line each, then the totals."""
    known = offline_features(args.against)
    print(f"# oeg bench --online: oeg through the nodes, {args.step_duration:g} s steps, max_wait_s "
          f"{args.max_wait:g}; offl = oeg's features offline ({args.against or 'not given'}); dl = deadlines")
    print(HEADER, flush=True)
    rows = []
    for name, pfile in problems:
        dargs = demo_args(data / args.robot_domain, pfile, data / args.human_domain, args)
        print(f"[online] {name} ...", file=sys.stderr, flush=True)
        row = run_one(name, dargs)
        row.offline_features = known.get(name)
        rows.append(row)
        print(line(row), flush=True)
    ok = [r for r in rows if r.status == "ok"]
    worst = max((r.longest_wait_s for r in ok), default=0.0)
    print(f"\nlongest single wait: {worst:.2f} s; surprises: {sum(r.surprises for r in ok)}; "
          f"deadlines: {sum(r.deadlines for r in ok)} giving {sum(r.deadline_features for r in ok)} features; "
          f"runs without a summary: {', '.join(r.problem for r in rows if r.status != 'ok') or 'none'}")
    if args.json:
        Path(args.json).write_text(json.dumps([asdict(r) for r in rows], indent=1))
    return Exit.OK if len(ok) == len(rows) and not any(r.surprises for r in ok) else Exit.FAILURE


def add_arguments(p: Any) -> None:
    p.add_argument("--online", action="store_true",
                   help="run the nodes (as oeg demo does) on each problem with oeg and print where the robot waited")
    p.add_argument("--max-wait", type=float, default=2.0, help="--online: the explainer's max_wait_s")
    p.add_argument("--step-duration", type=float, default=1.0, help="--online: seconds per step")
    p.add_argument("--run-timeout", type=float, default=1800.0, help="--online: seconds per problem")
    p.add_argument("--domain-id", type=int, default=None, help="--online: ROS_DOMAIN_ID (default: random)")
    p.add_argument("--against", default=None, metavar="BENCH.json",
                   help="--online: an oeg bench --json file whose oeg totals the features are compared with")
