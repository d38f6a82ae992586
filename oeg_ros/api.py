"""The package's front door: load a pair, check a plan, run a strategy, serialise.

The CLI, the benchmark, the report and the explainer node all go through
these functions, so they agree on what an answer is.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from oeg_ros.core.errors import ModelError, PlanError, PlannerError, UsageError
from oeg_ros.core.explicability import Mode, Quality, check_robot_plan, plan_quality
from oeg_ros.core.features import check_pair
from oeg_ros.core.model import Model, State, Step, check_steps
from oeg_ros.core.narration import Narrator, Phrases
from oeg_ros.core.oracle import Oracle
from oeg_ros.core.pool import Pool
from oeg_ros.core.strategies import Reconciler, Result

PathLike = str | os.PathLike[str]


def load_pair(
    robot_domain: PathLike,
    robot_problem: PathLike,
    human_domain: PathLike | None = None,
    human_problem: PathLike | None = None,
) -> tuple[Model, Model]:
    """Load M^R and M^H; the human's files default to the robot's."""
    from oeg_ros.planners.pddl_io import load_model

    robot = load_model(robot_domain, robot_problem)
    hd, hp = human_domain or robot_domain, human_problem or robot_problem
    human = load_model(hd, hp)
    try:
        return check_pair(robot, human)
    except ModelError as err:
        raise err.with_context(f"robot {robot_domain} + {robot_problem} vs human {hd} + {hp}") from None


def make_oracle(
    planner: str = "symk",
    timeout: float = 600.0,
    jobs: int = 1,
    progress: Callable[[Any], None] | None = None,
    naive: bool = False,
    pool: Pool | None = None,
    direct: bool | None = None,
) -> Oracle:
    """Return an oracle whose planner calls run ``jobs`` at a time, locally or in ``pool`` (a cluster).

    With a pool, as many candidate checks run at once as the pool has
    workers, so every worker has a planner call to run. Locally, with SymK,
    h* calls take the direct path (``direct``; default: unless $OEG_DIRECT
    is ``0``): the model is ground in Python and the search portfolio of
    :mod:`oeg_ros.planners.engines` runs, with the unified-planning engine
    as its fallback. The plan backend, whose plans themselves are the answer
    (the robot's plan, mode ``plan``), stays on the deterministic UP
    configuration so that those plans do not change.
    """
    from oeg_ros.planners.engines import DirectBackend
    from oeg_ros.planners.pddl_io import UPBackend

    if pool is not None:
        jobs = pool.workers
    if direct is None:
        direct = os.environ.get("OEG_DIRECT", "1") != "0"
    backend: Any = UPBackend(planner, jobs, pool=pool)
    if direct and planner == "symk" and pool is None:
        backend = DirectBackend(backend)
    return Oracle(
        backend,
        plan_backend=UPBackend(planner, 1, deterministic=True),
        timeout=timeout,
        jobs=jobs,
        progress=progress,
        use_cache=not naive,
        use_bounds=not naive,
    )


def stop_planners() -> int:
    """End every planner process this process is waiting on (on SIGTERM or shutdown)."""
    from oeg_ros.planners.pddl_io import stop_planners as stop

    return stop()


def robot_plan(
    oracle: Oracle, robot: Model, plan: Sequence[Step] | None, allow_suboptimal: bool = False
) -> tuple[tuple[Step, ...], int]:
    """Return (π*, cost): the given plan checked valid (and optimal, unless allowed) in M^R, or a fresh optimal plan."""
    if plan is not None:
        check_steps(robot, plan)
        return tuple(plan), check_robot_plan(oracle, robot, plan, allow_suboptimal)
    # The planner's own plan, from the deterministic configuration: the same
    # input gives the same robot plan (and so the same story) every run.
    res = oracle.returned_plan(robot, robot.init)
    if not res.solvable or res.plan is None or res.cost is None:
        raise ModelError("the robot model M^R has no plan to its goal (unsolvable)")
    return res.plan, res.cost


@dataclass
class Run:
    """One strategy run with what it cost."""

    result: Result
    wall_s: float
    oracle: Oracle
    quality: Quality | None = None  # set when a plan that need not be optimal was given

    def to_json(self, narrator: Narrator) -> dict[str, Any]:
        data = result_json(self.result, narrator, self.oracle, self.wall_s)
        if self.quality is not None:
            data["optimal_cost"] = self.quality.optimal_cost
            data["cost_gap"] = self.quality.gap
        return data


def explain(
    robot: Model,
    human: Model,
    strategy: str,
    oracle: Oracle,
    plan: Sequence[Step] | None = None,
    mode: Mode | str = Mode.TIE_ROBUST,
    progress: Callable[[str], None] | None = None,
    allow_suboptimal: bool = False,
) -> Run:
    """Run ``strategy`` for the robot plan (computed when not given).

    ``allow_suboptimal``: a given plan only has to be valid in M^R; it is
    explained with the regret definition of docs/semantics.md.
    """
    start = time.monotonic()
    if allow_suboptimal and Mode(mode) is Mode.PLAN:
        raise UsageError("--allow-suboptimal needs explicability tie-robust: mode 'plan' compares with the "
                         "planner's own (optimal) plan")
    steps, cost = robot_plan(oracle, robot, plan, allow_suboptimal)
    quality = plan_quality(oracle, robot, steps) if allow_suboptimal else None
    if Mode(mode) is Mode.PLAN:
        own = oracle.returned_plan(robot, robot.init)
        if own.plan != steps:
            raise PlanError(
                "in explicability mode 'plan' the robot plan must be the plan the planner returns for M^R "
                "(compare `oeg plan`); give no --plan, or use --explicability tie-robust"
            )
    rec = Reconciler(robot, human, steps, oracle, Mode(mode), progress=progress)
    try:
        result = rec.run(strategy, cost)
    except PlannerError as err:
        raise err.with_context(f"strategy {strategy}") from None
    return Run(result, time.monotonic() - start, oracle, quality)


def result_json(result: Result, narrator: Narrator, oracle: Oracle, wall_s: float) -> dict[str, Any]:
    """Return the JSON object of ``oeg explain --json`` (the CLI contract)."""
    plan = result.plan
    return {
        "strategy": result.strategy,
        "explicability": result.mode.value,
        "plan": [dict(s.to_json(i), text=narrator.action_phrase(s)) for i, s in enumerate(plan)],
        "plan_cost": result.plan_cost,
        "explanations": [
            {
                "step": part.step,
                "features": [c.to_json() for c in part.changes],
                "text": narrator.sentence(part.changes, plan[part.step] if part.step < len(plan) else None, plan),
            }
            for part in result.parts
        ],
        "total_features": result.total_features,
        "stats": {
            "planner_calls": oracle.stats.planner_calls,
            "cache_hits": oracle.stats.cache_hits + oracle.stats.bound_hits,
            "wall_s": round(wall_s, 3),
        },
    }


def transcript(data: dict[str, Any]) -> str:
    """Render the JSON result as a transcript a person can read."""
    gap = data.get("cost_gap")
    quality = f", {gap} above the optimum {data['optimal_cost']}" if gap else ""
    lines = [f"strategy: {data['strategy']} ({data.get('explicability', 'tie-robust')})",
             f"robot plan ({len(data['plan'])} steps, cost {data['plan_cost']}{quality}):"]
    by_step = {e["step"]: e for e in data["explanations"]}
    for st in data["plan"]:
        e = by_step.get(st["index"])
        if e is not None:
            lines.append(f"  >> {e['text']}")
        pddl = f"({' '.join([st['action'], *st['args']])})"
        lines.append(f"  {st['index']:>3}. {st['text']}  {pddl}" if st.get("text") else f"  {st['index']:>3}. {pddl}")
    end = by_step.get(len(data["plan"]))
    if end is not None:
        lines.append(f"  >> {end['text']}")
    lines.append("  done.")
    s = data["stats"]
    lines.append(
        f"explanations: {len(data['explanations'])}, features: {data['total_features']}, "
        f"planner calls: {s['planner_calls']}, cache hits: {s['cache_hits']}, wall: {s['wall_s']:.1f} s"
    )
    return "\n".join(lines)


def applicable_steps(model: Model, state: State) -> tuple[Step, ...]:
    """Return the ground actions of ``model`` applicable in ``state``, sorted by name and arguments."""
    from oeg_ros.planners.sas import applicable

    return applicable(model, state)


def load_phrases(path: PathLike | None) -> Phrases:
    return Phrases.load(path)


def phrases_for(robot_domain: PathLike, phrases: str) -> Phrases:
    """The nodes' ``phrases`` parameter: a file, empty (the inferred lexicon alone) or ``auto``.

    ``auto`` is the demo's phrase file on the demo robot models, else nothing.
    """
    if phrases == "auto":
        from pathlib import Path

        from oeg_ros.resources import demo_dir

        d = demo_dir()
        demos = [(d / f).resolve() for f in ("demo_robot_domain.pddl", "demo_temporal_robot_domain.pddl")]
        demo = Path(robot_domain).resolve() in demos
        phrases = str(d / "demo_phrases.yaml") if demo and (d / "demo_phrases.yaml").is_file() else ""
    return Phrases.load(phrases or None)
