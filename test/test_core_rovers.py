"""The authors' rover pair (oeg-robot-domain + human-domain-H) on p01 and p02, tie-robust.

docs/semantics.md: one change suffices for every strategy on each problem --
"take_image needs (calibrated ?i ?r)" -- and the two delete effects of
communicate_image_data that the action adds back are never worth saying.
The pair is the one the repository ships in data/rovers.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from conftest import STRATEGIES, assert_no_repeated_queries, check_run, parts_of, recorded_oracle, show

from oeg_ros import api
from oeg_ros.core.features import delta, is_vacuous

PROBLEMS = {"p01": "oeg-p01.pddl", "p02": "p02.pddl"}
CALIBRATED = "add precondition take_image (calibrated ?i ?r)"
VACUOUS = {
    "add delete_effect communicate_image_data (available ?r)",
    "add delete_effect communicate_image_data (channel_free ?l)",
}


@pytest.fixture(scope="module", params=sorted(PROBLEMS))
def solved(request: pytest.FixtureRequest, rovers: Path) -> dict[str, Any]:
    """Load the pair, fix one optimal robot plan, run every strategy once, and check every result."""
    problem = rovers / PROBLEMS[request.param]
    robot, human = api.load_pair(rovers / "oeg-robot-domain.pddl", problem, rovers / "human-domain-H.pddl", problem)
    oracle = recorded_oracle()
    plan, cost = api.robot_plan(oracle, robot, None)
    results = {s: api.explain(robot, human, s, oracle, plan).result for s in STRATEGIES}
    assert_no_repeated_queries(oracle)
    checker = api.make_oracle("symk", 120)  # fresh: shares nothing with the runs
    for strategy, res in results.items():
        assert res.strategy == strategy and res.plan == plan and res.plan_cost == cost
        check_run(robot, human, res, oracle=checker, brute=False)
    return {"name": request.param, "robot": robot, "human": human, "plan": plan, "results": results}


def test_rover_pair_has_eleven_differences_two_of_them_vacuous(solved: dict[str, Any]) -> None:
    d = delta(solved["robot"], solved["human"])
    assert len(d) == 11
    assert {show(c) for c in d if is_vacuous(c, solved["robot"], solved["human"])} == VACUOUS
    assert CALIBRATED in {show(c) for c in d}


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_every_strategy_gives_exactly_the_calibrated_precondition_of_take_image(
    solved: dict[str, Any], strategy: str
) -> None:
    res = solved["results"][strategy]
    assert res.total_features == 1
    ((step, changes),) = parts_of(res)
    assert [show(c) for c in changes] == [CALIBRATED]
    if strategy in ("mce", "mme"):
        assert step == 0
    else:
        # Published before the first step the human cannot explain, which is not the end.
        assert 0 <= step < len(solved["plan"])


def test_vacuous_delete_effects_of_communicate_image_data_are_never_explained(solved: dict[str, Any]) -> None:
    said = {show(c) for res in solved["results"].values() for c in res.changes}
    assert said == {CALIBRATED}
    assert not (said & VACUOUS)
