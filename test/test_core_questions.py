"""The questions of core/questions.py on hand-built cases, checked against the suite's reference search.

Each "Why not X?" verdict is recomputed from docs/semantics.md ("Questions")
with conftest.reference_backend (uniform-cost search, independent of the
oracle, the bounds and the planner), and each set of changes is checked
smallest by brute force with the same search.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

import pytest
from conftest import (
    CORRIDOR,
    Pair,
    corridor_problem,
    ground_steps,
    load_scenario,
    reference_backend,
)

from oeg_ros import api
from oeg_ros.core.features import Change, apply_changes, delta, is_vacuous
from oeg_ros.core.model import Model, State, Step, forced_states, parse_plan
from oeg_ros.core.narration import Narrator
from oeg_ros.core.oracle import Oracle
from oeg_ros.core.question_words import what_next, why_not
from oeg_ros.core.questions import (
    Causality,
    Contrast,
    Link,
    Status,
    Verdict,
    WhyNot,
    applicable_steps,
)
from oeg_ros.core.questions import why as why_of
from oeg_ros.resources import demo_dir


@pytest.fixture(scope="module")
def oracle() -> Oracle:
    return api.make_oracle("symk", 120.0)


def step(text: str) -> Step:
    return parse_plan(text)[0]


def relevant(p: Pair) -> list[Change]:
    return [c for c in delta(p.robot, p.human) if not is_vacuous(c, p.robot, p.human)]


# -- the reference: the definitions read literally ------------------------------------------------


def ref_best_with(model: Model, s: State, first: Step) -> float:
    """c(first) + h*(first(s)) by uniform-cost search; ∞ when first is inapplicable or leads nowhere."""
    g = model.ground(first)
    if not (g.pre <= s) or g.neg_pre & s:
        return math.inf
    res = reference_backend(model, g.apply(s))
    return math.inf if res.cost is None else g.cost + res.cost


def ref_verdict(robot: Model, plan: tuple[Step, ...], t: int, foil: Step) -> tuple[str, float]:
    s = forced_states(robot, plan)[t]
    g = robot.ground(foil)
    if not (g.pre <= s) or g.neg_pre & s:
        return "impossible", math.inf
    rest = sum(robot.ground(a).cost for a in plan[t:])
    cost = ref_best_with(robot, s, foil)
    verdict = "costlier" if cost > rest else "as_good" if cost == rest else "cheaper"
    return verdict, cost


def ref_agrees(robot: Model, human: Model, changes: frozenset[Change], plan: tuple[Step, ...], t: int, foil: Step,
               verdict: str) -> bool:
    """Whether M^H + E + changes agrees with the robot, judged in M^R's state before step t (SEMANTICS.md)."""
    m = apply_changes(human, changes)
    s = forced_states(robot, plan)[t]
    if verdict == "impossible":
        g = m.ground(foil)
        return not (g.pre <= s) or bool(g.neg_pre & s)
    if t == len(plan):  # "report that I am done": free where the goal holds
        mine = 0.0 if m.goal <= s else math.inf
    else:
        mine = ref_best_with(m, s, plan[t])
    return mine < math.inf and ref_best_with(m, s, foil) > mine


def check_against_reference(p: Pair, plan: tuple[Step, ...], t: int, foil: Step, got: WhyNot,
                            told: frozenset[Change] = frozenset()) -> None:
    verdict, cost = ref_verdict(p.robot, plan, t, foil)
    assert got.status is Status.ANSWERED and got.verdict is not None and got.verdict.value == verdict
    assert got.robot_cost == sum(p.robot.ground(a).cost for a in plan[t:])
    assert got.foil_cost == (None if cost == math.inf else cost)
    if verdict not in ("impossible", "costlier"):
        assert got.changes == ()
        return
    rest = [c for c in relevant(p) if c not in told]
    assert set(got.changes) <= set(rest)
    assert ref_agrees(p.robot, p.human, told | set(got.changes), plan, t, foil, verdict)
    for size in range(len(got.changes)):  # nothing smaller makes the person's model agree
        for cs in itertools.combinations(rest, size):
            assert not ref_agrees(p.robot, p.human, told | set(cs), plan, t, foil, verdict), f"smaller: {cs}"


# -- "Why not X?": every verdict ------------------------------------------------------------------------


def test_foil_whose_precondition_fails_is_impossible_and_names_what_the_person_does_not_know(
        scenario: Any, oracle: Oracle) -> None:
    p = scenario("keys")  # the human thinks unlocking needs no key in hand
    assert p.plan is not None
    foil = step("(unlock k1 d1)")
    got = Contrast(p.robot, p.human, p.plan, oracle, relevant(p)).ask(0, foil, frozenset())
    assert got.verdict is Verdict.IMPOSSIBLE and got.unmet == ("(has k1)",) and got.foil_cost is None
    assert [c.to_json() for c in got.changes] == [
        {"kind": "precondition", "action": "unlock", "atom": "(has ?k)", "change": "add"}]
    check_against_reference(p, p.plan, 0, foil, got)
    text = why_not(Narrator(p.robot), p.plan, got, unit=True)
    assert text.startswith("Why not unlock d1 with k1? I cannot do that then, because it is not true that I have k1.")
    assert "You may think I can, but I can only unlock d1 with k1 when I have k1." in text


def test_impossible_foil_the_person_already_knows_is_impossible_needs_no_change(scenario: Any,
                                                                                oracle: Oracle) -> None:
    p = scenario("keys")
    assert p.plan is not None
    unlock_pre = next(c for c in relevant(p) if c.feature.action == "unlock")
    foil = step("(unlock k1 d1)")
    got = Contrast(p.robot, p.human, p.plan, oracle, relevant(p)).ask(0, foil, frozenset({unlock_pre}))
    assert got.verdict is Verdict.IMPOSSIBLE and got.changes == () and got.agrees
    check_against_reference(p, p.plan, 0, foil, got, frozenset({unlock_pre}))


def test_longer_detour_is_costlier_and_the_person_who_knows_the_map_agrees(tmp_path: Path, oracle: Oracle) -> None:
    p = corridor_pair(tmp_path, human_links="(link a b) (link b c) (link a d) (link d e) (link e c)")
    plan = parse_plan("(move a b)\n(move b c)\n")
    foil = step("(move a d)")
    got = Contrast(p.robot, p.human, plan, oracle, relevant(p)).ask(0, foil, frozenset())
    assert got.verdict is Verdict.COSTLIER and (got.robot_cost, got.foil_cost) == (2, 3) and got.changes == ()
    check_against_reference(p, plan, 0, foil, got)
    text = why_not(Narrator(p.robot), plan, got, unit=True)
    assert "takes 3 steps, 1 more than my plan from here (2 steps)" in text and "you would find the same" in text


def test_a_false_belief_in_the_initial_state_alone_is_not_told_by_a_why_not(tmp_path: Path,
                                                                             oracle: Oracle) -> None:
    # The person believes in a link d-c that does not exist, and does not know e-c: via d looks as short to
    # them. The reference semantics judges the person's model in M^R's state before the step, where d-c is
    # absent, so their model already finds the detour dearer and nothing is told (our note reports this
    # reading as a defect of the semantics; we keep to it meanwhile).
    p = corridor_pair(tmp_path, human_links="(link a b) (link b c) (link a d) (link d e) (link d c)")
    plan = parse_plan("(move a b)\n(move b c)\n")
    foil = step("(move a d)")
    got = Contrast(p.robot, p.human, plan, oracle, relevant(p)).ask(0, foil, frozenset())
    assert got.verdict is Verdict.COSTLIER and got.changes == () and got.agrees
    check_against_reference(p, plan, 0, foil, got)


def test_equally_good_foil_is_as_good_with_no_changes(scenario: Any, oracle: Oracle) -> None:
    p = scenario("tie-ab")
    assert p.plan is not None
    foil = step("(get b)")
    got = Contrast(p.robot, p.human, p.plan, oracle, relevant(p)).ask(0, foil, frozenset())
    assert got.verdict is Verdict.AS_GOOD and got.foil_cost == got.robot_cost == 2 and got.changes == ()
    check_against_reference(p, p.plan, 0, foil, got)
    assert "just as good" in why_not(Narrator(p.robot), p.plan, got, unit=True)


def test_foil_of_a_plan_that_is_not_optimal_can_be_cheaper_and_says_so(scenario: Any, oracle: Oracle) -> None:
    p = scenario("detour")  # a -> d -> e -> c costs 3; via b it costs 2
    assert p.plan is not None
    foil = step("(move a b)")
    got = Contrast(p.robot, p.human, p.plan, oracle, relevant(p)).ask(0, foil, frozenset())
    assert got.verdict is Verdict.CHEAPER and (got.robot_cost, got.foil_cost) == (3, 2) and got.changes == ()
    check_against_reference(p, p.plan, 0, foil, got)
    assert "You are right" in why_not(Narrator(p.robot), p.plan, got, unit=True)


def test_foil_at_a_later_step_is_judged_from_the_state_before_that_step(scenario: Any, oracle: Oracle) -> None:
    p = scenario("keys")
    assert p.plan is not None
    contrast = Contrast(p.robot, p.human, p.plan, oracle, relevant(p))
    for t in range(len(p.plan) + 1):
        for foil in ground_steps(p.robot):
            check_against_reference(p, p.plan, t, foil, contrast.ask(t, foil, frozenset()))


@pytest.mark.parametrize("name", ["tie-ba", "travel", "vacuous", "end-goal", "unsolvable", "detour", "shortcut"])
def test_every_foil_at_every_step_matches_the_reference_search(scenario: Any, oracle: Oracle, name: str) -> None:
    p = scenario(name)
    plan = p.plan or reference_backend(p.robot, p.robot.init).plan
    assert plan is not None
    contrast = Contrast(p.robot, p.human, plan, oracle, relevant(p))
    verdicts = set()
    tolds = [frozenset()] + [frozenset({c}) for c in relevant(p)]  # what was explained before: each in turn
    for t in range(len(plan) + 1):
        for foil in ground_steps(p.robot):
            for told in tolds:
                got = contrast.ask(t, foil, told)
                check_against_reference(p, plan, t, foil, got, told)
                verdicts.add(got.verdict)
    assert Verdict.IMPOSSIBLE in verdicts or name == "tie-ba"


def test_question_the_planner_cannot_answer_in_time_is_not_sure_never_a_guess(scenario: Any) -> None:
    from test_ros_support import timeout_backend

    p = scenario("tie-ab")
    assert p.plan is not None
    got = Contrast(p.robot, p.human, p.plan, Oracle(timeout_backend, timeout=1.0), relevant(p)).ask(
        0, step("(get b)"), frozenset())
    assert got.status is Status.NOT_SURE and got.verdict is None and got.foil_cost is None
    assert "I am not sure" in why_not(Narrator(p.robot), p.plan, got, unit=True)
    spent = Contrast(p.robot, p.human, p.plan, Oracle(reference_backend), relevant(p), deadline=0.0).ask(
        0, step("(get b)"), frozenset())
    assert spent.status is Status.NOT_SURE and "budget" in spent.reason


def corridor_pair(tmp_path: Path, human_links: str) -> Pair:
    from conftest import SCENARIOS

    SCENARIOS[f"corridor:{human_links}"] = (CORRIDOR, corridor_problem(), CORRIDOR, corridor_problem(human_links),
                                           None)
    return load_scenario(f"corridor:{human_links}", tmp_path / "corridor")


# -- "Why?": causal links -------------------------------------------------------------------------------


def test_why_links_each_fact_a_step_adds_to_the_step_or_goal_that_needs_it(scenario: Any) -> None:
    p = scenario("keys")  # pick k1, unlock k1 d1, charge, enter d1; goal (open d1) (inside)
    assert p.plan is not None
    c = Causality(p.robot, p.plan)
    assert c.links(0) == (Link(("has", "k1"), 1),)
    assert c.links(1) == (Link(("open", "d1"), 3), Link(("open", "d1"), None))
    assert c.links(2) == (Link(("charged",), 3),)
    assert c.links(3) == (Link(("inside",), None),)
    assert c.chain(0) == (Link(("has", "k1"), 1), Link(("open", "d1"), None))
    assert why_of(p.robot, p.plan, 0).to_json()["enables"] == [{"atom": "(has k1)", "step": 1}]


def test_why_credits_a_later_step_to_the_step_that_re_adds_a_fact_and_the_goal_to_every_adder(tmp_path: Path) -> None:
    text = """
(define (domain lamp) (:requirements :strips)
 (:predicates (lit) (read))
 (:action on :parameters () :precondition (and) :effect (lit))
 (:action off :parameters () :precondition (and) :effect (not (lit)))
 (:action study :parameters () :precondition (lit) :effect (read)))
"""
    (tmp_path / "d.pddl").write_text(text)
    (tmp_path / "p.pddl").write_text("(define (problem l) (:domain lamp) (:init) (:goal (and (read) (lit))))")
    robot, _ = api.load_pair(tmp_path / "d.pddl", tmp_path / "p.pddl")
    c = Causality(robot, parse_plan("(on)\n(off)\n(on)\n(study)\n(on)\n"))
    # A later step relies on the last step before it that adds the fact: study on the second (on), not the first.
    # The goal is credited as SEMANTICS.md words it ("in G and true at the end"), to every step that adds lit,
    # even the last (on), which makes nothing true; the note reports that reading as a defect.
    assert c.links(0) == (Link(("lit",), None),)
    assert c.links(2) == (Link(("lit",), 3), Link(("lit",), None))
    assert c.links(4) == (Link(("lit",), None),)
    assert c.links(3) == (Link(("read",), None),)


def test_every_causal_link_of_the_demo_plan_is_added_by_its_step_and_not_re_added_before_its_use(
        oracle: Oracle) -> None:
    d = demo_dir()
    robot, _ = api.load_pair(d / "demo_robot_domain.pddl", d / "demo_problem.pddl")
    plan, _ = api.robot_plan(oracle, robot, None)
    c = Causality(robot, plan)
    states = forced_states(robot, plan)
    for t in range(len(plan)):
        links = c.links(t)
        assert links, f"step {t} of an optimal plan is for nothing"
        for link in links:
            assert link.atom in robot.ground(plan[t]).add and link.atom not in states[t]
            end = len(plan) if link.step is None else link.step
            assert not any(link.atom in robot.ground(plan[i]).add for i in range(t + 1, end))
            if link.step is None:
                assert link.atom in robot.goal and link.atom in states[-1]
            else:
                assert link.atom in robot.ground(plan[link.step]).pre and link.atom in states[link.step]


# -- the display's menu, and "What next?" ------------------------------------------------------------


def test_applicable_steps_are_exactly_the_ground_steps_whose_conditions_hold(scenario: Any) -> None:
    for name in ("keys", "tie-ab", "detour"):
        p = scenario(name)
        plan = p.plan or ()
        for s in forced_states(p.human, plan):
            want = [g for g in ground_steps(p.human) if p.human.ground(g).applicable(s)]
            assert list(applicable_steps(p.human, s)) == want


def test_what_next_says_the_coming_steps_and_which_will_be_explained(scenario: Any) -> None:
    p = scenario("keys")
    assert p.plan is not None
    text = what_next(Narrator(p.robot), p.plan, [(2, False), (3, True), (4, None)])
    assert text.startswith("What next? I will charge, then enter d1 (I will explain it first), then report")
    assert "1 of them will come with an explanation" in text and "not worked out yet whether 1" in text


# -- oeg ask ---------------------------------------------------------------------------------------------


def ask(p: Pair, capsys: pytest.CaptureFixture[str], *question: str) -> tuple[int, Any]:
    import json

    from oeg_ros.tools.cli import main

    f = p.files
    code = main(["ask", "--robot-domain", str(f["robot_domain"]), "--robot-problem", str(f["robot_problem"]),
                 "--human-domain", str(f["human_domain"]), "--human-problem", str(f["human_problem"]),
                 "--plan", str(f["plan"]), "--quiet", "--json", *question])
    cap = capsys.readouterr()
    return code, json.loads(cap.out) if code == 0 else cap.err


def test_oeg_ask_answers_the_three_questions_as_one_json_object_each(scenario: Any,
                                                                     capsys: pytest.CaptureFixture[str]) -> None:
    p = scenario("keys")  # oeg explains unlock's (has ?k) before step 0 and enter's (charged) before step 2
    code, why = ask(p, capsys, "--step", "1", "--why")
    assert code == 0 and why["kind"] == "why" and len(why["plan"]) == 4 and why["changes"] == []
    assert why["enables"] == [{"atom": "(open d1)", "step": 3}, {"atom": "(open d1)", "goal": True}]
    code, first = ask(p, capsys, "--step", "0", "--why")
    assert [c["atom"] for c in first["changes"]] == ["(has ?k)"] and "Just before it I told you" in first["text"]
    code, why_not = ask(p, capsys, "--step", "0", "--why-not", "(unlock k1 d1)")
    assert code == 0 and why_not["verdict"] == "impossible" and why_not["unmet"] == ["(has k1)"]
    assert why_not["foil"] == {"action": "unlock", "args": ["k1", "d1"]} and why_not["foil_cost"] is None
    assert why_not["changes"] == [] and why_not["robot_cost"] == 4, "e_0 told the person already"
    code, nxt = ask(p, capsys, "--step", "2", "--what-next")
    assert code == 0 and [(s["index"], s["explained"]) for s in nxt["steps"]] == [(2, True), (3, False), (4, False)]
    assert nxt["steps"][0]["text"] == "charge" and nxt["text"].startswith("What next? I will charge (I will explain")
    code, mce = ask(p, capsys, "--step", "0", "--why-not", "(unlock k1 d1)", "--strategy", "mme", "--timeout", "60")
    assert code == 0 and mce["verdict"] == "impossible"


def test_oeg_ask_refuses_a_foil_or_step_the_model_does_not_have(scenario: Any,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    p = scenario("keys")
    assert ask(p, capsys, "--step", "0", "--why-not", "(fly k1)") == (2, "oeg: error: --why-not '(fly k1)': "
                                                                       "unknown action 'fly'\n")
    code, err = ask(p, capsys, "--step", "9", "--why")
    assert code == 2 and "--step 9 is outside the plan: 0..4" in err


def test_why_report_done_says_the_goals_hold(scenario: Any) -> None:
    from oeg_ros.core.question_words import purpose

    p = scenario("keys")
    assert p.plan is not None
    c = Causality(p.robot, p.plan)
    assert c.links(len(p.plan)) == () and purpose(Narrator(p.robot), p.plan, (), (), len(p.plan)) == (
        "Every one of my goals holds now.")
    assert purpose(Narrator(p.robot), p.plan, c.chain(2), c.links(2), 2) == (
        "I do it so that I am charged, which I need to enter d1; after that, I am inside, which is one of my goals.")
