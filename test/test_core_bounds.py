"""Bounds on h* from what the cache knows must hold for models with negative preconditions too.

Without negation a larger state is never dearer (every plan from s still
runs from s0 ⊇ s), so h*(s0) bounds h*(s) from below. With a ``(not p)``
precondition a larger state can be dearer: the bound may come only from the
same state (docs/semantics.md, section 6, "What a search result proves").
"""

from __future__ import annotations

import random
from typing import Any

from conftest import explicable_by_definition, reference_backend

from oeg_ros.core.explicability import Judge
from oeg_ros.core.model import AT_START, OVER_ALL, ActionSchema, Model, State, Step, durative_action, validate
from oeg_ros.core.oracle import Oracle, PlanResult, Status
from oeg_ros.core.proofs import lower


class Counting:
    """The reference search, counting its calls; with ``below`` so that Oracle.cheaper takes its own path."""

    def __init__(self) -> None:
        self.calls = 0

    def __call__(self, model: Model, state: State, timeout: float) -> PlanResult:
        self.calls += 1
        return reference_backend(model, state)

    def below(self, model: Model, state: State, timeout: float, bound: int) -> PlanResult:
        self.calls += 1
        res = reference_backend(model, state)
        if res.cost is not None and res.cost < bound:
            return res
        return PlanResult(Status.BOUNDED, bounds=lower(bound, "reference"))


def blocked_road() -> Model:
    """``direct`` needs (not blocked) and costs 1; ``detour`` costs 5: (blocked) makes the goal dearer."""
    direct = ActionSchema("direct", (), pre=frozenset({("at_a",)}), neg_pre=frozenset({("blocked",)}),
                          add=frozenset({("at_b",)}), cost=1)
    detour = ActionSchema("detour", (), pre=frozenset({("at_a",)}), add=frozenset({("at_b",)}), cost=5)
    return Model("road", "r", (), (("at_a", ()), ("at_b", ()), ("blocked", ())), (), (direct, detour),
                 frozenset({("at_a",)}), frozenset({("at_b",)}), has_costs=True)


def test_h_star_of_a_larger_state_is_no_lower_bound_under_negation() -> None:
    model, backend = blocked_road(), Counting()
    oracle = Oracle(backend)
    assert oracle.h(model, frozenset({("at_a",), ("blocked",)})).cost == 5
    calls = backend.calls
    got = oracle.h(model, frozenset({("at_a",)}), hints=[(Step("detour", ()),)])
    assert got.cost == 1, "h*({at_a}) is 1: (blocked) made the larger state dearer"
    assert backend.calls == calls + 1


def test_cheaper_is_not_refuted_by_a_larger_state_under_negation() -> None:
    model, backend = blocked_road(), Counting()
    oracle = Oracle(backend)
    assert oracle.h(model, frozenset({("at_a",), ("blocked",)})).cost == 5
    assert oracle.cheaper(model, frozenset({("at_a",)}), 5) is True


def test_an_unsolvable_larger_state_proves_nothing_under_negation() -> None:
    # Only (not blocked) lets the robot reach b.
    model = blocked_road()
    only_direct = Model(model.domain, model.problem, model.types, model.predicates, model.objects,
                        model.actions[:1], model.init, model.goal, has_costs=True)
    oracle = Oracle(Counting())
    assert oracle.h(only_direct, frozenset({("at_a",), ("blocked",)})).status is Status.UNSOLVABLE
    assert oracle.h(only_direct, frozenset({("at_a",)})).cost == 1


def test_an_over_all_negative_condition_counts_as_negation() -> None:
    # The durative `direct` needs (not blocked) over all; its start deletes nothing.
    direct = durative_action("direct", (), {("pre", AT_START, ("at_a",)), ("neg_pre", OVER_ALL, ("blocked",)),
                                            ("add", "at end", ("at_b",))}, cost=1)
    detour = durative_action("detour", (), {("pre", AT_START, ("at_a",)), ("add", "at end", ("at_b",))}, cost=5)
    model = Model("road", "r", (), (("at_a", ()), ("at_b", ()), ("blocked", ())), (), (direct, detour),
                  frozenset({("at_a",)}), frozenset({("at_b",)}), has_costs=True)
    assert model.uses_negation
    oracle = Oracle(Counting())
    assert oracle.h(model, frozenset({("at_a",), ("blocked",)})).cost == 5
    assert oracle.h(model, frozenset({("at_a",)}), hints=[(Step("detour", ()),)]).cost == 1


# --------------------------------------------------------------------------
# A hunt over random small models with negation, against the reference search.

ATOMS = ("p", "q", "r", "s")


def _random_model(rng: random.Random, min_adds: int = 1) -> Model:
    """Nullary atoms, two to four actions; with ``min_adds`` 0 some actions only delete (an unblocking step)."""
    actions = []
    for i in range(rng.randint(2, 4)):
        pick = rng.sample(ATOMS, rng.randint(1, 3))
        pre = {(x,) for x in pick[:1] if rng.random() < 0.5}
        neg = {(x,) for x in pick[1:] if rng.random() < 0.7}
        add = {(x,) for x in rng.sample(ATOMS, rng.randint(min_adds, 2))}
        dele = {(x,) for x in rng.sample(ATOMS, rng.randint(0, 2))}
        actions.append(ActionSchema(f"a{i}", (), frozenset(pre), frozenset(neg), frozenset(add), frozenset(dele),
                                    cost=rng.randint(1, 5)))
    goal = frozenset((x,) for x in rng.sample(ATOMS, rng.randint(1, 2)))
    return Model("rand", "r", (), tuple((x, ()) for x in ATOMS), (), tuple(actions), frozenset(), goal,
                 has_costs=True)


def _states(rng: random.Random, n: int) -> list[State]:
    return [frozenset((x,) for x in ATOMS if rng.random() < 0.5) for _ in range(n)]


def _walk(rng: random.Random, model: Model, state: State) -> list[tuple[Step, ...]]:
    """A random valid plan from ``state`` (often a dear one), or none: an upper bound to hint with."""
    for _ in range(20):
        s, plan = state, []
        for _ in range(6):
            if model.goal <= s:
                return [tuple(plan)]
            steps = [Step(a.name, ()) for a in model.actions if model.ground(Step(a.name, ())).applicable(s)]
            if not steps:
                break
            step = rng.choice(steps)
            plan.append(step)
            s = model.ground(step).apply(s)
        if model.goal <= s:
            return [tuple(plan)]
    return []


def test_random_models_with_negation_get_the_reference_h_star_from_every_state() -> None:
    rng = random.Random(16)
    wrong: list[Any] = []
    tried = 0
    while tried < 150:
        model = _random_model(rng)
        if not model.uses_negation:
            continue
        tried += 1
        oracle = Oracle(Counting())
        states = _states(rng, 8)
        # Larger states first: exactly the order in which a superset bound would be misread.
        for s in sorted(states, key=len, reverse=True):
            want = reference_backend(model, s)
            hint = _walk(rng, model, s)
            if rng.random() < 0.5:
                cost = (want.cost if want.cost is not None else 3) + rng.choice((0, 1))
                if oracle.cheaper(model, s, cost, hints=hint) != (want.cost is not None and want.cost < cost):
                    wrong.append(("cheaper", model.actions, sorted(s), cost, want.cost))
            got = oracle.h(model, s, hints=hint)
            if (got.status, got.cost) != (want.status, want.cost):
                wrong.append(("h", model.actions, sorted(s), got.cost, want.cost))
    assert wrong == []


def test_random_models_with_negation_judge_every_step_as_the_definition_does() -> None:
    # The bounds reach explicability and the whole-plan check: with the
    # larger states a plan passes through, a superset bound would refute
    # (or pass) a step wrongly.
    rng = random.Random(161)
    wrong: list[Any] = []
    tried = 0
    while tried < 200:
        robot = _random_model(rng, min_adds=0)
        plan = reference_backend(robot, robot.init).plan
        if not robot.uses_negation or not plan:
            continue
        human = _random_model(rng, min_adds=0)
        human = Model(human.domain, human.problem, human.types, human.predicates, human.objects,
                      tuple(ActionSchema(a.name, (), a.pre, a.neg_pre, a.add, a.delete, a.cost)
                            for a in human.actions[: len(robot.actions)]), human.init, robot.goal, has_costs=True)
        if len(human.actions) != len(robot.actions):
            continue
        tried += 1
        judge = Judge(Oracle(Counting()), plan)
        for model in (human, robot):
            for t in range(len(plan) + 1):
                if judge.explicable(model, t) != explicable_by_definition(model, plan, t):
                    wrong.append((model.actions, plan, t))
            v = validate(model, plan)
            best = reference_backend(model, model.init)
            optimal = v.valid and best.cost == v.cost
            if judge.plan_within_regret(model) != optimal:
                wrong.append(("whole plan", model.actions, plan))
    assert wrong == []
