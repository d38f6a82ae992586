"""The ``oeg`` command: explain, features, plan, phrases, bench, report, demo, replay, soak, ask, study."""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from collections.abc import Sequence

from oeg_ros.core.errors import Exit, OegError, exit_code
from oeg_ros.core.explicability import MODES
from oeg_ros.core.strategies import STRATEGIES
from oeg_ros.planners.pools import CLUSTER_HELP
from oeg_ros.tools.args import add_model_args, add_planner_args, progress_printer


def cmd_explain(args: argparse.Namespace) -> int:
    from oeg_ros import api
    from oeg_ros.core.model import read_plan
    from oeg_ros.core.narration import Narrator

    say = progress_printer(not args.quiet)
    robot, human = api.load_pair(args.robot_domain, args.robot_problem, args.human_domain, args.human_problem)
    plan = read_plan(args.plan) if args.plan else None
    phrases = api.load_phrases(args.phrases)
    pool = None
    if args.cluster:
        from oeg_ros.planners.pools import DaskPool

        pool = DaskPool(args.cluster)
        say(f"cluster {args.cluster}: {pool.workers} worker(s) take the planner calls")
    try:
        oracle = api.make_oracle(args.planner, args.timeout, args.jobs, pool=pool)
        say(f"explaining with {args.strategy} ({args.explicability}), planner {args.planner}")
        run = api.explain(robot, human, args.strategy, oracle, plan, args.explicability, progress=say,
                          allow_suboptimal=args.allow_suboptimal)
    finally:
        if pool is not None:
            pool.close()
    data = run.to_json(Narrator(robot, phrases))
    if args.explicability == "plan":
        data["planner"] = oracle.backend.version() if hasattr(oracle.backend, "version") else args.planner
    print(json.dumps(data) if args.json else api.transcript(data))
    return Exit.OK


def cmd_features(args: argparse.Namespace) -> int:
    from oeg_ros import api
    from oeg_ros.core.features import delta, is_vacuous

    robot, human = api.load_pair(args.robot_domain, args.robot_problem, args.human_domain, args.human_problem)
    changes = delta(robot, human)
    if args.json:
        print(json.dumps([dict(c.to_json(), vacuous=is_vacuous(c, robot, human)) for c in changes]))
    else:
        for c in changes:
            j = c.to_json()
            tag = "  (vacuous: never needed)" if is_vacuous(c, robot, human) else ""
            when = f" [{j['time']}]" if "time" in j else ""
            print(f"{j['change']:>6} {j['kind']:<22} {j['action'] or '-':<24} {j['atom'] or j.get('value')}{when}{tag}")
        print(f"{len(changes)} differences")
    return Exit.OK


def cmd_plan(args: argparse.Namespace) -> int:
    from oeg_ros import api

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


def cmd_phrases(args: argparse.Namespace) -> int:
    from oeg_ros.core.lexicon import infer
    from oeg_ros.planners.pddl_io import load_domain

    model = load_domain(args.domain)
    print(infer(model).to_yaml(args.domain), end="")
    return Exit.OK


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="oeg", description="Online explanation generation (model reconciliation)")
    sub = ap.add_subparsers(dest="command", required=True)

    ex = sub.add_parser("explain", help="explain a robot plan to a human model")
    add_model_args(ex)
    ex.add_argument("--plan", help="robot plan (IPC format); default: an optimal plan of M^R")
    ex.add_argument("--strategy", choices=STRATEGIES, default="oeg")
    ex.add_argument("--explicability", choices=MODES, default=MODES[0])
    ex.add_argument("--allow-suboptimal", action="store_true",
                    help="accept a --plan that is valid but not optimal in M^R; the robot's own waste is "
                         "not explained (regret, docs/semantics.md)")
    ex.add_argument("--phrases", help="YAML narration phrases")
    ex.add_argument("--json", action="store_true", help="print exactly one JSON object")
    ex.add_argument("--quiet", action="store_true", help="no progress on stderr")
    add_planner_args(ex)
    ex.add_argument("--cluster", metavar="ADDRESS", default=None, help=CLUSTER_HELP)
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

    ph = sub.add_parser("phrases", help="print the phrases inferred from a domain as a phrase file, to correct")
    ph.add_argument("--domain", required=True, help="PDDL domain")
    ph.set_defaults(func=cmd_phrases)

    from oeg_ros.tools import ask, bench, demo, replay, report, soak, study

    for tool in (bench, report, demo, replay, soak, ask, study):
        tool.add_parser(sub)
    return ap


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the program is so that every ``with`` block (UP's temporary folders) unwinds."""


def _on_signal(signum: int, frame: object) -> None:
    from oeg_ros import api

    # The planner runs in its own session, so the signal did not reach it: end it first,
    # then unwind, and UP's `with` removes the call's temporary folder.
    api.stop_planners()
    raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def main(argv: Sequence[str] | None = None) -> int:
    ap = build_parser()
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:  # argparse exits 2 on usage errors already
        return int(exc.code or 0)
    main_thread = threading.current_thread() is threading.main_thread()
    before = {sig: signal.signal(sig, _on_signal) for sig in (signal.SIGTERM, signal.SIGINT)} if main_thread else {}
    try:
        return int(args.func(args))
    except OegError as err:
        code = exit_code(err)
        what = {Exit.BAD_MODEL: "bad model input: ", Exit.PLANNER: "planner failure: "}.get(code, "")
        print(f"oeg: error: {what}{err}", file=sys.stderr)
        return code
    except Terminated:
        return Exit.TERMINATED
    except KeyboardInterrupt:
        return Exit.INTERRUPTED
    except BrokenPipeError:
        # The reader went away (`oeg plan | head`): not an error of ours.
        sys.stderr.close()
        return Exit.OK
    finally:
        for sig, handler in before.items():
            signal.signal(sig, handler)


if __name__ == "__main__":
    sys.exit(main())

