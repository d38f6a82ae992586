"""Plans that are not optimal in M^R (docs/semantics.md, "Plans from other executors"): regret-based explicability.

The robot's own waste (a detour its planner took) is never explained; what
surprises the human only because its model differs still is.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from conftest import (
    assert_no_repeated_queries,
    check_run,
    checking_oracle,
    explicable_by_definition,
    recorded_oracle,
    reference_backend,
    regret_by_definition,
    shown,
    subsets,
)

from oeg_ros import api
from oeg_ros.core.errors import Exit, PlanError
from oeg_ros.core.explicability import Judge, plan_quality
from oeg_ros.core.features import apply_changes, delta
from oeg_ros.core.model import Step, parse_plan
from oeg_ros.core.strategies import STRATEGIES, Reconciler
from oeg_ros.resources import demo_dir

DEMO = demo_dir()


def oeg_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    """Run the real CLI in this process; return (exit code, stdout, stderr)."""
    from oeg_ros.tools.cli import main

    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_robot_regrets_are_the_definition_and_add_up_to_the_cost_gap(scenario: Any) -> None:
    pair = scenario("detour")
    assert pair.plan is not None
    judge = Judge(checking_oracle(), pair.plan, robot=pair.robot)
    regrets = [judge.regret(k) for k in range(len(pair.plan))]
    assert regrets == [regret_by_definition(pair.robot, pair.plan, k) for k in range(len(pair.plan))]
    # a -> d wastes one step (h* goes 2 -> 2); the rest is optimal from where it stands.
    assert regrets == [1, 0, 0]
    q = plan_quality(checking_oracle(), pair.robot, pair.plan)
    assert (q.cost, q.optimal_cost, q.gap, q.optimal) == (3, 2, 1, False)
    assert sum(regrets) == q.gap


def test_regret_explicability_agrees_with_the_definition_on_every_model_between(scenario: Any) -> None:
    pair = scenario("detour")
    assert pair.plan is not None
    judge = Judge(checking_oracle(), pair.plan, robot=pair.robot)
    verdicts = {}
    for sub in subsets(delta(pair.robot, pair.human)):
        m = apply_changes(pair.human, sub)
        for k in range(len(pair.plan) + 1):
            want = explicable_by_definition(m, pair.plan, k, robot=pair.robot)
            assert judge.explicable(m, k) == want, (sorted(c.key for c in sub), k)
            verdicts[(frozenset(sub), k)] = want
    # M^R itself finds its own plan explicable everywhere, detour included ...
    full = frozenset(delta(pair.robot, pair.human))
    assert all(verdicts[(full, k)] for k in range(len(pair.plan) + 1))
    # ... while the definition for optimal plans would call the detour a surprise there.
    assert not explicable_by_definition(pair.robot, pair.plan, 0)


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_every_strategy_explains_a_suboptimal_plan_soundly(scenario: Any, strategy: str) -> None:
    pair = scenario("detour")
    oracle = recorded_oracle()
    run = api.explain(pair.robot, pair.human, strategy, oracle, pair.plan, allow_suboptimal=True)
    check_run(pair.robot, pair.human, run.result)
    assert_no_repeated_queries(oracle)
    assert run.quality is not None and run.quality.gap == 1
    # The human, believing in (link a c), finds a -> d twice as wasteful as the robot does
    # (regret 2 against 1): that is explained, and only that.
    got = shown([(p.step, p.changes) for p in run.result.parts])
    assert got == [(0, ["remove init - (link a c)"])], got


def test_a_suboptimal_plan_is_rejected_unless_allowed(scenario: Any) -> None:
    pair = scenario("detour")
    with pytest.raises(PlanError, match="costs 3, the optimal cost is 2"):
        api.explain(pair.robot, pair.human, "oeg", recorded_oracle(), pair.plan)


def test_whole_plan_test_is_today_s_when_the_plan_is_optimal_even_with_cost_differences(scenario: Any) -> None:
    # travel: π* = (walk) costs 1 in M^R, 2 for the human, who also thinks fly (cost 1) needs no wings.
    # h*_{M^H}(I) = 1 >= h*_{M^R}(I) = 1, yet π* is not optimal for the human: the
    # waste cost_M(π) - h*_M(I) <= cost_R(π) - h*_R(I) keeps it needing an explanation.
    pair = scenario("travel")
    plan = reference_backend(pair.robot, pair.robot.init).plan
    assert plan is not None and [s.text() for s in plan] == ["(walk)"]
    judge = Judge(checking_oracle(), plan, robot=pair.robot)
    assert not judge.plan_within_regret(pair.human)
    assert judge.plan_within_regret(pair.robot)
    # So mce still explains something, as it did before regrets existed.
    assert Reconciler(pair.robot, pair.human, plan, checking_oracle()).mce()


# -- the demo scenario, with the real planner ---------------------------------------------


def demo_plan() -> tuple[Step, ...]:
    oracle = recorded_oracle()
    robot, _ = api.load_pair(DEMO / "demo_robot_domain.pddl", DEMO / "demo_problem.pddl")
    return api.robot_plan(oracle, robot, None)[0]


def with_detour(plan: tuple[Step, ...]) -> tuple[tuple[Step, ...], int]:
    """Insert a drive back and forth right after the rover first reaches waypoint2."""
    at = next(i for i, s in enumerate(plan) if s.action == "navigate" and s.args[2] == "waypoint2") + 1
    back, forth = ("rover0", "waypoint2", "waypoint1"), ("rover0", "waypoint1", "waypoint2")
    detour = (Step("navigate", back), Step("navigate", forth))
    return plan[:at] + detour + plan[at:], at


def test_a_detour_on_the_demo_is_never_explained_but_model_differences_still_are(tmp_path: Path) -> None:
    robot, human = api.load_pair(DEMO / "demo_robot_domain.pddl", DEMO / "demo_problem.pddl",
                                 DEMO / "demo_human_domain.pddl")
    optimal = demo_plan()
    plan, at = with_detour(optimal)
    oracle = recorded_oracle()
    base = api.explain(robot, human, "oeg", oracle, optimal).result
    run = api.explain(robot, human, "oeg", oracle, plan, allow_suboptimal=True)
    assert run.quality is not None and (run.quality.cost, run.quality.optimal_cost) == (20, 18)
    steps = [p.step for p in run.result.parts]
    assert at not in steps and at + 1 not in steps, "the detour itself was explained"
    # Each sub-explanation of the optimal plan comes at the same action, two steps later when after the detour.
    shifted = [(p.step + 2 if p.step >= at else p.step, p.changes) for p in base.parts]
    assert [(p.step, p.changes) for p in run.result.parts] == shifted
    assert len(shifted) == 3
    # Every step is explicable once all is said, the detour included, and the detour is not for the
    # optimal-plan definition: the robot's regret is what the human is allowed.
    judge = Judge(oracle, plan, robot=robot)
    told = apply_changes(human, run.result.changes)
    assert all(judge.explicable(told, k) for k in range(len(plan) + 1))
    assert judge.regret(at) == 2 and sum(judge.regret(k) for k in range(len(plan))) == 2
    assert not Judge(oracle, plan).explicable(told, at)
    # And a human with the robot's model hears nothing at all.
    same = api.explain(robot, robot, "oeg", oracle, plan, allow_suboptimal=True).result
    assert same.parts == ()


def test_cli_allow_suboptimal(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    plan, _ = with_detour(demo_plan())
    path = tmp_path / "detour.plan"
    path.write_text("".join(s.text() + "\n" for s in plan))
    models = ["--robot-domain", str(DEMO / "demo_robot_domain.pddl"),
              "--robot-problem", str(DEMO / "demo_problem.pddl"), "--human-domain",
              str(DEMO / "demo_human_domain.pddl"), "--plan", str(path), "--quiet"]
    code, out, err = oeg_cli(capsys, "explain", *models)
    assert code == Exit.BAD_PLAN, err
    assert "not optimal" in err and "--allow-suboptimal" in err
    code, out, err = oeg_cli(capsys, "explain", *models, "--allow-suboptimal", "--json")
    assert code == Exit.OK, err
    data = json.loads(out)
    assert (data["plan_cost"], data["optimal_cost"], data["cost_gap"]) == (20, 18, 2)
    assert len(data["explanations"]) == 3
    assert parse_plan("".join(s.text() + "\n" for s in plan)) == plan
    code, _, err = oeg_cli(capsys, "explain", *models, "--allow-suboptimal", "--explicability", "plan")
    assert code == Exit.USAGE and "tie-robust" in err
