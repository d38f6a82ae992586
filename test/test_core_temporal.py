"""PlanSys2-style temporal domains (docs/semantics.md, "Temporal domains"): durative actions read as one instantaneous
action in two phases, features that keep their time specifier, on PlanSys2's own example domains and the demo.
"""

from __future__ import annotations

import itertools
import json
import random
from pathlib import Path
from typing import Any

import pytest
from conftest import assert_no_repeated_queries, check_run, recorded_oracle

from oeg_ros import api
from oeg_ros.core.errors import Exit, ModelError
from oeg_ros.core.features import Change, Feature, Kind, apply_changes, delta, gamma
from oeg_ros.core.model import AT_END, AT_START, OVER_ALL, TIMES, State, Step, durative_action, validate
from oeg_ros.core.narration import Narrator, Phrases
from oeg_ros.core.strategies import STRATEGIES
from oeg_ros.protocol import messages
from oeg_ros.resources import demo_dir
from oeg_ros.tools.cli import main

DATA = Path(__file__).resolve().parent / "data" / "plansys2"
DEMO = demo_dir()


def simple(human: str | None = None) -> tuple[Any, Any]:
    hd = DATA / f"simple_human_{human}.pddl" if human else None
    return api.load_pair(DATA / "simple_example.pddl", DATA / "simple_problem.pddl", hd)


def json_parts(result: Any) -> list[tuple[int, list[dict[str, Any]]]]:
    return [(p.step, [c.to_json() for c in p.changes]) for p in result.parts]


# -- the reading ------------------------------------------------------------------------


def test_plansys2_durative_actions_read_into_timed_parts_and_one_instantaneous_action() -> None:
    robot, _ = simple()
    move = robot.action("move")
    assert move.durative and not move.never
    assert move.part("pre", AT_START) == {("connected", "?r1", "?r2"), ("robot_at", "?r", "?r1")}
    assert move.part("pre", OVER_ALL) == {("battery_full", "?r")}
    assert move.part("delete", AT_START) == {("robot_at", "?r", "?r1")}
    assert move.part("add", AT_END) == {("robot_at", "?r", "?r2")}
    # Instantaneous reading: the over-all condition is not one of move's start adds, so it is needed in s.
    assert move.pre == {("connected", "?r1", "?r2"), ("robot_at", "?r", "?r1"), ("battery_full", "?r")}
    assert (move.add, move.delete) == ({("robot_at", "?r", "?r2")}, {("robot_at", "?r", "?r1")})
    assert move.cost == 1  # the duration (5) is read and ignored
    feats = {f for f in gamma(robot) if f.action == "move"}
    assert Feature(Kind.PRECONDITION, "move", ("battery_full", "?r"), time=OVER_ALL) in feats
    assert all(f.time in TIMES for f in feats)


def test_features_that_differ_only_in_time_are_different_and_round_trip_through_json() -> None:
    a = Feature(Kind.PRECONDITION, "move", ("battery_full", "?r"), time=AT_START)
    b = Feature(Kind.PRECONDITION, "move", ("battery_full", "?r"), time=OVER_ALL)
    assert a != b and len({a, b}) == 2
    for f in (a, b):
        ch = Change(f, "add")
        data = ch.to_json()
        assert data["time"] == f.time
        messages.validate("human_model_update", {"plan_id": "r-1", "changes": [data]})
        assert Change.from_json(json.loads(json.dumps(data))) == ch
    untimed = Change(Feature(Kind.INIT, None, ("battery_low", "leia")), "add").to_json()
    assert "time" not in untimed
    with pytest.raises(messages.MessageError, match="time"):
        Change.from_json({**untimed, "time": "at start"})
    with pytest.raises(messages.MessageError):
        messages.validate("human_model_update", {"plan_id": "r-1", "changes": [{**a_json(), "time": "sometime"}]})


def a_json() -> dict[str, Any]:
    return Change(Feature(Kind.PRECONDITION, "move", ("battery_full", "?r"), time=OVER_ALL), "add").to_json()


def two_phase(parts: frozenset[tuple[str, str, tuple[str, ...]]], s: State) -> State | None:
    """docs/semantics.md's two phases, simulated directly: None when the action cannot run from s."""
    def part(f: str, t: str) -> set[tuple[str, ...]]:
        return {at for ff, tt, at in parts if ff == f and tt == t}

    if not part("pre", AT_START) <= s or part("neg_pre", AT_START) & s:
        return None
    mid = (s - part("delete", AT_START)) | part("add", AT_START)
    later = part("pre", OVER_ALL) | part("pre", AT_END)
    later_neg = part("neg_pre", OVER_ALL) | part("neg_pre", AT_END)
    if not later <= mid or later_neg & mid:
        return None
    return frozenset((mid - part("delete", AT_END)) | part("add", AT_END))


def test_instantaneous_reading_equals_the_two_phases_on_random_actions() -> None:
    rng = random.Random(10)
    atoms = [("p",), ("q",), ("r",)]
    slots = [(f, t) for f in ("pre", "neg_pre") for t in TIMES] + [(f, t) for f in ("add", "delete")
                                                                    for t in (AT_START, AT_END)]
    states = [frozenset(c) for k in range(4) for c in itertools.combinations(atoms, k)]
    for _ in range(400):
        parts = frozenset((f, t, at) for f, t in slots for at in atoms if rng.random() < 0.15)
        a = durative_action("x", (), parts)
        for s in states:
            want = two_phase(parts, s)
            ok = not a.never and a.pre <= s and not (a.neg_pre & s)
            assert ok == (want is not None), (sorted(parts), sorted(s))
            if ok:
                assert (s - a.delete) | a.add == want, (sorted(parts), sorted(s))


def test_an_over_all_condition_deleted_at_start_makes_the_action_never_applicable() -> None:
    a = durative_action("x", (("?o", "obj"),), {("pre", AT_START, ("p", "?o")), ("delete", AT_START, ("p", "?o")),
                                                 ("pre", OVER_ALL, ("p", "?o"))})
    assert a.never
    # ... unless it is added again at start as well.
    b = a.with_timed(a.timed | {("add", AT_START, ("p", "?o"))})  # type: ignore[operator]
    assert not b.never and b.pre == {("p", "?o")}


def test_atoms_that_may_name_the_same_fact_for_some_arguments_are_rejected() -> None:
    with pytest.raises(ModelError, match=r"\(p \?a\) and \(p \?b\) may name the same fact"):
        durative_action("x", (("?a", "obj"), ("?b", "obj")),
                        {("pre", OVER_ALL, ("p", "?a")), ("delete", AT_START, ("p", "?b"))})


@pytest.mark.parametrize("old, new, says", [
    ("(at end(battery_full ?r))", "(at end (when (battery_low ?r) (battery_full ?r)))", "conditional effects"),
    ("(at end(battery_full ?r))", "(at end(battery_full ?r)) (at end (increase (battery_level ?r) 10))",
     "numeric effects are not supported"),
    ("(over all(battery_full ?r))", "(over all(battery_full ?r)) (at start (> (battery_level ?r) 10))",
     "unsupported expression"),
    (";; Actions ;;", "(:derived (battery_low ?r - robot) (not (battery_full ?r)))\n;; Actions ;;",
     "derived predicates"),
])
def test_unsupported_pddl_exits_3_naming_the_construct(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                                       old: str, new: str, says: str) -> None:
    text = (DATA / "simple_example.pddl").read_text()
    assert old in text
    text = text.replace(old, new).replace("(:functions\n\n)", "(:functions (battery_level ?r - robot))")
    bad = tmp_path / "bad.pddl"
    bad.write_text(text)
    code = main(["explain", "--robot-domain", str(bad), "--robot-problem", str(DATA / "simple_problem.pddl"),
                 "--quiet"])
    err = capsys.readouterr().err
    assert code == Exit.BAD_MODEL == 3, err
    assert says in err and "bad.pddl" in err


def test_a_duration_computed_from_a_numeric_fluent_is_read_and_ignored(tmp_path: Path) -> None:
    text = (DATA / "simple_example.pddl").read_text()
    text = text.replace("(:functions\n\n)", "(:functions (distance ?a ?b - room))")
    text = text.replace(":duration ( = ?duration 5)\n    :condition (and\n        (at start(connected",
                        ":duration ( = ?duration (distance ?r1 ?r2))\n    :condition (and\n        (at start(connected")
    assert "(distance ?r1 ?r2))" in text
    dom, prob = tmp_path / "d.pddl", tmp_path / "p.pddl"
    dom.write_text(text)
    prob.write_text((DATA / "simple_problem.pddl").read_text().replace(
        "(robot_at leia entrance))", "(robot_at leia entrance) (= (distance entrance dinning) 3))"))
    with_fluent = api.load_pair(dom, prob)[0]
    plain = simple()[0]
    assert with_fluent.actions == plain.actions and with_fluent.init == plain.init
    assert "distance" not in dict(with_fluent.predicates)


# -- explanations on PlanSys2's examples ---------------------------------------------------


SIMPLE_CASES = {
    # A missing at-start condition: the human thinks the robot can drive between any two rooms,
    # which surprises only once it has charged and drives the long way round.
    "no_connected": [(2, [{"kind": "precondition", "action": "move", "atom": "(connected ?r1 ?r2)",
                           "change": "add", "time": "at start"}])],
    # A missing at-end effect: charging does nothing useful, so no plan makes sense.
    "no_battery_full": [(0, [{"kind": "add_effect", "action": "charge", "atom": "(battery_full ?r)",
                              "change": "add", "time": "at end"}])],
    # A missing over-all condition: driving on a low battery, why go charging first?
    "no_over_all": [(0, [{"kind": "precondition", "action": "move", "atom": "(battery_full ?r)",
                          "change": "add", "time": "over all"}])],
}


@pytest.mark.parametrize("human", sorted(SIMPLE_CASES))
def test_plansys2_simple_example_with_a_human_model_edit(human: str) -> None:
    robot, hmodel = simple(human)
    oracle = recorded_oracle()
    for strategy in STRATEGIES:
        run = api.explain(robot, hmodel, strategy, oracle)
        check_run(robot, hmodel, run.result)
        if strategy.startswith("oeg"):
            assert json_parts(run.result) == SIMPLE_CASES[human], strategy
        else:
            assert [c for _, cs in json_parts(run.result) for c in cs] == SIMPLE_CASES[human][0][1], strategy
    assert_no_repeated_queries(oracle)
    assert validate(robot, run.result.plan).valid


def test_narration_says_when_a_condition_must_hold() -> None:
    robot, human = simple("no_over_all")
    change = delta(robot, human)[0]
    phrases = Phrases(actions={"move": "move", "charge": "charge"},
                      predicates={"battery_full": "the battery is charged"})
    text = Narrator(robot, phrases).sentence([change], Step("askcharge", ("leia", "entrance", "chargingroom")))
    assert text.endswith(": while I move, the battery must be charged."), text
    start = Change(Feature(Kind.PRECONDITION, "move", ("battery_full", "?r"), time=AT_START), "add")
    end_eff = Change(Feature(Kind.ADD_EFFECT, "charge", ("battery_full", "?r"), time=AT_END), "add")
    start_del = Change(Feature(Kind.DELETE_EFFECT, "move", ("robot_at", "?r", "?r1"), time=AT_START), "add")
    n = Narrator(robot, phrases)
    assert "I can only move when the battery is charged" in n.sentence([start], None)
    assert "after I charge, the battery is charged" in n.sentence([end_eff], None)
    assert "as soon as I start moving, the robot is no longer at the room" in n.sentence([start_del], None)


def test_plansys2_patrol_example_with_a_missing_at_start_condition() -> None:
    robot, human = api.load_pair(DATA / "patrol.pddl", DATA / "patrol_problem.pddl",
                                 DATA / "patrol_human_no_robot_at.pddl")
    run = api.explain(robot, human, "oeg", recorded_oracle())
    check_run(robot, human, run.result, brute=True)
    assert json_parts(run.result) == [(0, [{"kind": "precondition", "action": "patrol", "atom": "(robot_at ?r ?wp)",
                                            "change": "add", "time": "at start"}])]


def test_an_edit_that_makes_a_durative_action_instantaneous_is_bad_input(tmp_path: Path) -> None:
    inst = tmp_path / "inst.pddl"
    text = (DATA / "patrol.pddl").read_text()
    text = text.replace("""(:durative-action patrol
    :parameters (?r - robot ?wp - waypoint)
    :duration ( = ?duration 5)
    :condition (and
        (at start(robot_at ?r ?wp))
       )
    :effect (and
        (at end(patrolled ?wp))
    )
)""", "(:action patrol :parameters (?r - robot ?wp - waypoint) :precondition (robot_at ?r ?wp) "
      ":effect (patrolled ?wp))")
    inst.write_text(text)
    with pytest.raises(ModelError, match="durative in one model and instantaneous in the other"):
        api.load_pair(DATA / "patrol.pddl", DATA / "patrol_problem.pddl", inst)


# -- the demo, temporal -------------------------------------------------------------------------


def untimed(parts: list[tuple[int, list[dict[str, Any]]]]) -> list[tuple[int, list[tuple[str, str, str, str]]]]:
    return [(t, sorted((c["kind"], c["action"], c["atom"], c["change"]) for c in cs)) for t, cs in parts]


def test_the_temporal_demo_tells_the_same_story_as_the_demo_with_times() -> None:
    temporal = api.load_pair(DEMO / "demo_temporal_robot_domain.pddl", DEMO / "demo_problem.pddl",
                             DEMO / "demo_temporal_human_domain.pddl")
    plain = api.load_pair(DEMO / "demo_robot_domain.pddl", DEMO / "demo_problem.pddl",
                          DEMO / "demo_human_domain.pddl")
    oracle = recorded_oracle()
    plan = api.robot_plan(oracle, plain[0], None)[0]
    got_t = api.explain(*temporal, "oeg", oracle, plan).result
    got_p = api.explain(*plain, "oeg", oracle, plan).result
    assert untimed(json_parts(got_t)) == untimed(json_parts(got_p))
    assert len(got_t.parts) == 3
    times = {c.feature.time for c in got_t.changes}
    assert times <= {AT_START, AT_END} and AT_START in times and AT_END in times
    # Told everything, the human model is the robot's, timed parts and all.
    told = apply_changes(temporal[1], delta(*temporal))
    assert gamma(told) == gamma(temporal[0])
