"""The ``oeg`` command: explain, features, plan, bench, report, demo."""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import json
import sys
import time
from collections.abc import Sequence
from enum import IntEnum
from pathlib import Path

from .errors import ModelError, OegError, PlanError, PlannerError


class Exit(IntEnum):
    """Named exit codes: other tools rely on these numbers."""

    OK = 0
    FAILURE = 1  # the job ran but its outcome is negative (e.g. demo surprises)
    USAGE = 2
    BAD_MODEL = 3
    BAD_PLAN = 4
    PLANNER = 5


def demo_dir() -> Path:
    """Return the shipped demo scenario: the source tree, else share/oeg_ros/config when installed."""
    from .resources import find_share, share_candidates

    return find_share("config", "demo_robot_domain.pddl") or share_candidates("config")[0]


def add_model_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot-domain", required=True, help="robot's PDDL domain (M^R)")
    p.add_argument("--robot-problem", required=True, help="robot's PDDL problem")
    p.add_argument("--human-domain", default=None, help="human's domain (default: the robot's)")
    p.add_argument("--human-problem", default=None, help="human's problem (default: the robot's)")


def add_planner_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--planner", choices=["symk", "fd"], default="symk")
    p.add_argument("--timeout", type=float, default=600.0, help="seconds per planner call")
    p.add_argument("--jobs", type=int, default=1, help="planner calls in parallel")


def progress_printer(enabled: bool):  # type: ignore[no-untyped-def]
    start = time.monotonic()

    def emit(msg: str) -> None:
        if enabled:
            print(f"[oeg {time.monotonic() - start:7.1f}s] {msg}", file=sys.stderr, flush=True)

    return emit


def cmd_explain(args: argparse.Namespace) -> int:
    from . import api
    from .model import read_plan
    from .narration import Narrator

    say = progress_printer(not args.quiet)
    robot, human = api.load_pair(args.robot_domain, args.robot_problem, args.human_domain, args.human_problem)
    plan = read_plan(args.plan) if args.plan else None
    phrases = api.load_phrases(args.phrases)
    oracle = api.make_oracle(args.planner, args.timeout, args.jobs)
    say(f"explaining with {args.strategy} ({args.explicability}), planner {args.planner}")
    run = api.explain(robot, human, args.strategy, oracle, plan, args.explicability, progress=say)
    data = run.to_json(Narrator(robot, phrases))
    if args.explicability == "plan":
        data["planner"] = oracle.backend.version() if hasattr(oracle.backend, "version") else args.planner
    print(json.dumps(data) if args.json else api.transcript(data))
    return Exit.OK


def cmd_features(args: argparse.Namespace) -> int:
    from . import api
    from .features import delta, is_vacuous

    robot, human = api.load_pair(args.robot_domain, args.robot_problem, args.human_domain, args.human_problem)
    changes = delta(robot, human)
    if args.json:
        print(json.dumps([dict(c.to_json(), vacuous=is_vacuous(c, robot, human)) for c in changes]))
    else:
        for c in changes:
            j = c.to_json()
            tag = "  (vacuous: never needed)" if is_vacuous(c, robot, human) else ""
            print(f"{j['change']:>6} {j['kind']:<22} {j['action'] or '-':<24} {j['atom'] or j.get('value')}{tag}")
        print(f"{len(changes)} differences")
    return Exit.OK


def cmd_plan(args: argparse.Namespace) -> int:
    from . import api

    model = api.load_pair(args.domain, args.problem)[0]
    oracle = api.make_oracle(args.planner, args.timeout)
    steps, cost = api.robot_plan(oracle, model, None)
    if args.json:
        print(json.dumps({"plan": [s.to_json(i) for i, s in enumerate(steps)], "plan_cost": cost}))
    else:
        for s in steps:
            print(s.text())
        print(f"; cost = {cost} ({'general cost' if model.has_costs else 'unit cost'})")
    return Exit.OK


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="oeg", description="Online explanation generation (model reconciliation)")
    sub = ap.add_subparsers(dest="command", required=True)

    ex = sub.add_parser("explain", help="explain a robot plan to a human model")
    add_model_args(ex)
    ex.add_argument("--plan", help="robot plan (IPC format); default: an optimal plan of M^R")
    ex.add_argument("--strategy", choices=["oeg", "oeg-minimal", "mce", "mme"], default="oeg")
    ex.add_argument("--explicability", choices=["tie-robust", "plan"], default="tie-robust")
    ex.add_argument("--phrases", help="YAML narration phrases")
    ex.add_argument("--json", action="store_true", help="print exactly one JSON object")
    ex.add_argument("--quiet", action="store_true", help="no progress on stderr")
    add_planner_args(ex)
    ex.set_defaults(func=cmd_explain)

    fe = sub.add_parser("features", help="list the differences Δ between M^R and M^H")
    add_model_args(fe)
    fe.add_argument("--json", action="store_true")
    fe.set_defaults(func=cmd_features)

    pl = sub.add_parser("plan", help="print an optimal plan of a model")
    pl.add_argument("--domain", required=True)
    pl.add_argument("--problem", required=True)
    pl.add_argument("--json", action="store_true")
    add_planner_args(pl)
    pl.set_defaults(func=cmd_plan)

    from . import bench

    bench.add_parser(sub)
    for name in ("report", "demo"):
        if importlib.util.find_spec(f"oeg_ros.{name}") is not None:
            importlib.import_module(f"oeg_ros.{name}").add_parser(sub)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    ap = build_parser()
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:  # argparse exits 2 on usage errors already
        return int(exc.code or 0)
    try:
        return int(args.func(args))
    except ModelError as err:
        print(f"oeg: error: bad model input: {err}", file=sys.stderr)
        return Exit.BAD_MODEL
    except PlanError as err:
        print(f"oeg: error: {err}", file=sys.stderr)
        return Exit.BAD_PLAN
    except PlannerError as err:
        print(f"oeg: error: planner failure: {err}", file=sys.stderr)
        return Exit.PLANNER
    except OegError as err:
        print(f"oeg: error: {err}", file=sys.stderr)
        return Exit.USAGE
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # The reader went away (`oeg plan | head`): not an error of ours.
        sys.stderr.close()
        return Exit.OK


if __name__ == "__main__":
    sys.exit(main())

