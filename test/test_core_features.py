"""Γ(M), Δ, applying changes and the JSON form of a change (docs/semantics.md, "Models and features")."""

from __future__ import annotations

import copy
import itertools
import json
from pathlib import Path

import pytest
from conftest import show, write

from oeg_ros import api
from oeg_ros.core.errors import MessageError, ModelError
from oeg_ros.core.features import Change, Feature, Kind, apply_changes, delta, gamma, is_vacuous
from oeg_ros.core.model import Model

ROBOT_DOMAIN = """
(define (domain feat)
 (:requirements :strips :typing :negative-preconditions :action-costs)
 (:types loc)
 (:predicates (at ?l - loc) (link ?a - loc ?b - loc) (blocked ?l - loc) (visited ?l - loc))
 (:functions (total-cost) - number)
 (:action move :parameters (?from - loc ?to - loc)
  :precondition (and (at ?from) (link ?from ?to) (not (blocked ?to)))
  :effect (and (not (at ?from)) (at ?to) (visited ?to) (increase (total-cost) 2))))
"""
# The human: move does not need (link ?from ?to) but needs (visited ?from), does
# not delete (at ?from), does not mind (blocked ?to), and costs 3.
HUMAN_DOMAIN = """
(define (domain feat)
 (:requirements :strips :typing :negative-preconditions :action-costs)
 (:types loc)
 (:predicates (at ?l - loc) (link ?a - loc ?b - loc) (blocked ?l - loc) (visited ?l - loc))
 (:functions (total-cost) - number)
 (:action move :parameters (?from - loc ?to - loc)
  :precondition (and (at ?from) (visited ?from))
  :effect (and (at ?to) (visited ?to) (increase (total-cost) 3))))
"""
ROBOT_PROBLEM = """
(define (problem fp) (:domain feat)
 (:objects a b - loc)
 (:init (at a) (link a b) (= (total-cost) 0))
 (:goal (and (visited b)))
 (:metric minimize (total-cost)))
"""
HUMAN_PROBLEM = """
(define (problem fp) (:domain feat)
 (:objects a b - loc)
 (:init (at a) (blocked b) (= (total-cost) 0))
 (:goal (and (visited b) (at b)))
 (:metric minimize (total-cost)))
"""


def F(kind: str, action: str | None, atom: str | None, value: int | None = None) -> Feature:
    return Feature(Kind(kind), action, None if atom is None else tuple(atom[1:-1].split()), value)


@pytest.fixture(scope="module")
def pair(tmp_path_factory: pytest.TempPathFactory) -> tuple[Model, Model]:
    d = tmp_path_factory.mktemp("feat")
    return api.load_pair(
        write(d, "rd.pddl", ROBOT_DOMAIN), write(d, "rp.pddl", ROBOT_PROBLEM),
        write(d, "hd.pddl", HUMAN_DOMAIN), write(d, "hp.pddl", HUMAN_PROBLEM),
    )


def test_gamma_lists_features_of_all_seven_kinds_with_lifted_atoms(pair: tuple[Model, Model]) -> None:
    robot, _ = pair
    assert gamma(robot) == {
        F("precondition", "move", "(at ?from)"),
        F("precondition", "move", "(link ?from ?to)"),
        F("negative_precondition", "move", "(blocked ?to)"),
        F("add_effect", "move", "(at ?to)"),
        F("add_effect", "move", "(visited ?to)"),
        F("delete_effect", "move", "(at ?from)"),
        F("init", None, "(at a)"),
        F("init", None, "(link a b)"),
        F("goal", None, "(visited b)"),
        F("cost", "move", None, 2),
    }
    assert {f.kind for f in gamma(robot)} == set(Kind)


def test_gamma_has_no_cost_features_without_action_costs(tmp_path: Path) -> None:
    dom = ROBOT_DOMAIN.replace(" :action-costs", "").replace(" (:functions (total-cost) - number)\n", "")
    dom = dom.replace(" (increase (total-cost) 2)", "")
    prob = ROBOT_PROBLEM.replace(" (= (total-cost) 0)", "").replace(" (:metric minimize (total-cost))", "")
    robot, _ = api.load_pair(write(tmp_path, "d.pddl", dom), write(tmp_path, "p.pddl", prob))
    kinds = {f.kind for f in gamma(robot)}
    assert Kind.COST not in kinds
    assert len(gamma(robot)) == 9


def test_delta_is_the_symmetric_difference_as_changes_towards_the_robot(pair: tuple[Model, Model]) -> None:
    robot, human = pair
    d = delta(robot, human)
    assert sorted(show(c) for c in d) == sorted([
        "add precondition move (link ?from ?to)",
        "remove precondition move (visited ?from)",
        "add negative_precondition move (blocked ?to)",
        "add delete_effect move (at ?from)",
        "add init - (link a b)",
        "remove init - (blocked b)",
        "remove goal - (at b)",
        "add cost move 2",
    ])
    assert [c.key for c in d] == sorted(c.key for c in d), "Δ is sorted by its JSON text"
    assert delta(robot, robot) == ()


def test_apply_never_mutates_the_input_model(pair: tuple[Model, Model]) -> None:
    robot, human = pair
    before = copy.deepcopy(human)
    gamma_before = gamma(human)
    out = apply_changes(human, delta(robot, human))
    assert human == before
    assert gamma(human) == gamma_before
    assert out is not human
    assert gamma(out) != gamma_before


def test_apply_of_all_of_delta_gives_the_robot_model_and_the_reverse_gives_the_human(pair: tuple[Model, Model]) -> None:
    robot, human = pair
    d = delta(robot, human)
    assert gamma(apply_changes(human, d)) == gamma(robot)
    assert gamma(apply_changes(robot, delta(human, robot))) == gamma(human)
    assert gamma(apply_changes(human, reversed(d))) == gamma(robot)


@pytest.mark.parametrize("index", range(8))
def test_apply_of_one_unit_change_adds_or_removes_exactly_that_feature(pair: tuple[Model, Model], index: int) -> None:
    robot, human = pair
    c = delta(robot, human)[index]
    got = gamma(apply_changes(human, [c]))
    if c.feature.kind is Kind.COST:
        assert c.change == "add"
        assert got == (gamma(human) - {F("cost", "move", None, 3)}) | {c.feature}
        return
    if c.change == "add":
        assert got == gamma(human) | {c.feature}
    else:
        assert got == gamma(human) - {c.feature}


def test_apply_rejects_a_change_to_an_unknown_action(pair: tuple[Model, Model]) -> None:
    _, human = pair
    with pytest.raises(ModelError, match="fly"):
        apply_changes(human, [Change(F("precondition", "fly", "(wings)"), "add")])


def test_change_json_round_trips_for_every_kind(pair: tuple[Model, Model]) -> None:
    robot, human = pair
    for c in delta(robot, human):
        data = c.to_json()
        assert set(data) >= {"kind", "action", "atom", "change"}
        assert Change.from_json(json.loads(json.dumps(data))) == c
    pre = Change(F("precondition", "take_image", "(calibrated ?i ?r)"), "add")
    assert pre.to_json() == {"kind": "precondition", "action": "take_image", "atom": "(calibrated ?i ?r)",
                             "change": "add"}
    init = Change(F("init", None, "(visible waypoint1 waypoint0)"), "remove")
    assert init.to_json() == {"kind": "init", "action": None, "atom": "(visible waypoint1 waypoint0)",
                              "change": "remove"}


def test_change_json_is_normalised_to_lowercase_single_spaced_atoms() -> None:
    c = Change.from_json({"kind": "precondition", "action": "Take_Image", "atom": "(Calibrated   ?I ?R)",
                          "change": "add"})
    assert c.to_json() == {"kind": "precondition", "action": "take_image", "atom": "(calibrated ?i ?r)",
                           "change": "add"}


@pytest.mark.parametrize("data", [
    {"action": "move", "atom": "(at ?x)", "change": "add"},  # no kind
    {"kind": "postcondition", "action": "move", "atom": "(at ?x)", "change": "add"},
    {"kind": "precondition", "action": "move", "atom": "(at ?x)", "change": "modify"},
    {"kind": "precondition", "action": "move", "atom": "(at ?x)"},  # no change
    {"kind": "precondition", "action": "move", "atom": "at ?x", "change": "add"},
    {"kind": "precondition", "action": "move", "atom": "()", "change": "add"},
    {"kind": "precondition", "action": None, "atom": "(at ?x)", "change": "add"},
    {"kind": "init", "action": None, "atom": None, "change": "remove"},
    {"kind": "cost", "action": "move", "atom": None, "change": "add"},
    {"kind": "cost", "action": "move", "atom": None, "change": "add", "value": "two"},
])
def test_malformed_change_json_raises_message_error(data: dict[str, object]) -> None:
    with pytest.raises(MessageError):
        Change.from_json(data)


@pytest.mark.parametrize("text", ['["precondition", "move"]', "null"])
def test_change_payload_that_is_not_a_json_object_raises_message_error(text: str) -> None:
    with pytest.raises(MessageError):
        Change.from_json(json.loads(text))


def test_only_a_delete_effect_that_the_same_action_re_adds_is_vacuous(pair: tuple[Model, Model]) -> None:
    robot, human = pair
    assert not any(is_vacuous(c, robot, human) for c in delta(robot, human))
    readd = Model(robot.domain, robot.problem, robot.types, robot.predicates, robot.objects,
                  tuple(a.__class__(a.name, a.params, a.pre, a.neg_pre, a.add | {("at", "?from")}, a.delete, a.cost)
                        for a in robot.actions), robot.init, robot.goal, robot.has_costs)
    human_readd = apply_changes(readd, [Change(F("delete_effect", "move", "(at ?from)"), "remove")])
    (c,) = delta(readd, human_readd)
    assert show(c) == "add delete_effect move (at ?from)"
    assert is_vacuous(c, readd, human_readd)


def test_names_are_lowercase_whatever_case_the_pddl_uses(tmp_path: Path) -> None:
    from conftest import KEYS_PROBLEM, KEYS_ROBOT

    dom = KEYS_ROBOT.replace(
        "(:action pick :parameters (?k - key) :precondition (and) :effect (has ?k))",
        "(:action Pick :parameters (?K - Key) :precondition (and) :effect (HAS ?K))",
    ).replace("(has ?k - key)", "(HAS ?k - Key)")
    prob = KEYS_PROBLEM.replace("k1 - key", "K1 - KEY").replace("(fits k1 d1)", "(Fits K1 d1)")
    assert dom != KEYS_ROBOT and prob != KEYS_PROBLEM
    robot, _ = api.load_pair(write(tmp_path, "d.pddl", dom), write(tmp_path, "p.pddl", prob))
    assert F("add_effect", "pick", "(has ?k)") in gamma(robot)
    assert F("init", None, "(fits k1 d1)") in gamma(robot)
    assert ("k1", "key") in robot.objects
    for f in gamma(robot):
        text = json.dumps(Change(f, "add").to_json())
        assert text == text.lower()


def test_a_model_is_named_after_its_domain_and_its_problem(tmp_path: Path) -> None:
    dom = ROBOT_DOMAIN.replace("(domain feat)", "(domain Feat-Domain)")
    prob = ROBOT_PROBLEM.replace("(problem fp) (:domain feat)", "(problem FP-1) (:domain Feat-Domain)")
    robot, human = api.load_pair(write(tmp_path, "d.pddl", dom), write(tmp_path, "p.pddl", prob))
    assert (robot.domain, robot.problem) == (human.domain, human.problem) == ("feat-domain", "fp-1")


# --------------------------------------------------------------------------
# Cost differences: one unit per action, whose change sets M^R's cost (docs/semantics.md).


def test_a_cost_difference_is_one_unit_that_sets_the_robot_s_cost(pair: tuple[Model, Model]) -> None:
    robot, human = pair
    costs = [c for c in delta(robot, human) if c.feature.kind is Kind.COST]
    assert [show(c) for c in costs] == ["add cost move 2"]
    assert apply_changes(human, costs).action("move").cost == 2


def test_no_model_between_the_two_carries_a_cost_neither_model_has(pair: tuple[Model, Model]) -> None:
    robot, human = pair
    d = delta(robot, human)
    both = {robot.action("move").cost, human.action("move").cost}
    for k in range(len(d) + 1):
        for sub in itertools.combinations(d, k):
            assert apply_changes(human, sub).action("move").cost in both, [show(c) for c in sub]


def test_no_change_removes_a_cost(pair: tuple[Model, Model]) -> None:
    _, human = pair
    removal = {"kind": "cost", "action": "move", "atom": None, "change": "remove", "value": 3}
    with pytest.raises(MessageError, match="cost"):
        Change.from_json(removal)
    with pytest.raises(ModelError, match="cost"):
        apply_changes(human, [Change(F("cost", "move", None, 3), "remove")])
