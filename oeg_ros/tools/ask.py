"""``oeg ask``: answer "Why?", "Why not X?" or "What next?" about step K, as the explainer would then.

The strategy runs on the whole plan first; what it explained before step K
(its sub-explanations at steps up to K, e_K included: it is said just
before step K) counts as told, exactly as in the explainer's session. The
reasoning is :mod:`oeg_ros.core.questions`; this module parses arguments
and prints one answer (``--json``: one object, docs/questions.md).
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from oeg_ros.core.errors import Exit, PlanError, UsageError
from oeg_ros.core.explicability import MODES
from oeg_ros.core.strategies import STRATEGIES

QUESTION_BUDGET_HELP = "seconds a why-not answer may spend on planner calls (default: --timeout); past it: not sure"


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from oeg_ros.tools.args import add_model_args, add_planner_args, positive_float

    p = sub.add_parser("ask", help="answer Why? / Why not X? / What next? about one step of the robot's plan")
    add_model_args(p)
    p.add_argument("--plan", help="robot plan (IPC format); default: an optimal plan of M^R")
    p.add_argument("--strategy", choices=STRATEGIES, default="oeg", help="what was explained before step K")
    p.add_argument("--explicability", choices=MODES, default=MODES[0])
    p.add_argument("--allow-suboptimal", action="store_true", help="accept a --plan that is not optimal in M^R")
    p.add_argument("--step", type=int, required=True, metavar="K", help="0-based step (plan length: the end)")
    q = p.add_mutually_exclusive_group(required=True)
    q.add_argument("--why", action="store_true", help="what step K is for (and what explained it)")
    q.add_argument("--why-not", metavar="'(action arg ...)'", help="why step K rather than this ground action")
    q.add_argument("--what-next", action="store_true", help="steps K.. in words, and which come with an explanation")
    p.add_argument("--phrases", help="YAML narration phrases")
    p.add_argument("--budget", type=positive_float, default=None, help=QUESTION_BUDGET_HELP)
    p.add_argument("--json", action="store_true", help="print exactly one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    add_planner_args(p)
    p.set_defaults(func=cmd_ask)


def cmd_ask(args: argparse.Namespace) -> int:
    from oeg_ros import api
    from oeg_ros.core import question_words as say
    from oeg_ros.core import questions
    from oeg_ros.core.features import delta, is_vacuous
    from oeg_ros.core.model import check_steps, parse_plan, read_plan
    from oeg_ros.core.narration import Narrator
    from oeg_ros.tools.args import progress_printer

    log = progress_printer(not args.quiet)
    robot, human = api.load_pair(args.robot_domain, args.robot_problem, args.human_domain, args.human_problem)
    plan = read_plan(args.plan) if args.plan else None
    narrator = Narrator(robot, api.load_phrases(args.phrases))
    foil = None
    if args.why_not is not None:
        try:
            steps = parse_plan(args.why_not, "--why-not")
            if len(steps) != 1:
                raise PlanError(f"expected one ground action, got {len(steps)}")
            check_steps(robot, steps)
        except PlanError as err:
            raise UsageError(f"--why-not {args.why_not!r}: {err.reason}") from None
        foil = steps[0]
    oracle = api.make_oracle(args.planner, args.timeout, args.jobs)
    log(f"explaining with {args.strategy} to know what was told before step {args.step}")
    run = api.explain(robot, human, args.strategy, oracle, plan, args.explicability, progress=log,
                      allow_suboptimal=args.allow_suboptimal)
    full = run.result.plan
    k, n = args.step, len(full)
    if not 0 <= k <= n:
        raise UsageError(f"--step {k} is outside the plan: 0..{n} ({n} is the end of the plan)")
    parts = {p.step: p.changes for p in run.result.parts}
    out: dict[str, Any]
    if args.why:
        answer = questions.why(robot, full, k, parts.get(k, ()))
        step = full[k] if k < n else None
        text = f"Why {say.doing(narrator, step)}? " + say.purpose(narrator, full, answer.chain, answer.links, k)
        if answer.changes:
            text += f" Just before it I told you: {say.tail(narrator.sentence(answer.changes, step, full))}"
        out = answer.to_json()
    elif foil is not None:
        told = frozenset(c for j, cs in parts.items() if j <= k for c in cs)
        relevant = [c for c in delta(robot, human) if not is_vacuous(c, robot, human)]
        contrast = questions.Contrast(robot, human, full, oracle, relevant,
                                      questions.budget(args.budget or args.timeout))
        found = contrast.ask(k, foil, told)
        text = say.why_not(narrator, full, found, unit=not robot.has_costs)
        out = found.to_json()
    else:
        upcoming = tuple((j, j in parts) for j in range(k, n + 1))
        text = say.what_next(narrator, full, upcoming)
        texts = [say.doing(narrator, full[j] if j < n else None) for j, _ in upcoming]
        out = questions.WhatNext(k, upcoming).to_json(texts)
    out = {**out, "plan": [s.to_json(i) for i, s in enumerate(full)], "text": text}
    print(json.dumps(out) if args.json else text)
    return Exit.OK
