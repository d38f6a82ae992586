"""The oracle's parts: model interning under threads, bounds between reordered models, the timeout it reports."""

from __future__ import annotations

import random
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from conftest import RecordingBackend, reference_backend, write

from oeg_ros import api
from oeg_ros.core.bounds import relaxes
from oeg_ros.core.errors import PlannerError
from oeg_ros.core.model import ActionSchema, Model, State, Step, validate
from oeg_ros.core.oracle import Oracle, PlanResult, Status
from oeg_ros.core.parallel import ThreadMap
from oeg_ros.core.proofs import lower, upper

# --------------------------------------------------------------------------
# Interning from many threads.

LOCS = 6
COSTS = 24
IDLE = 40


def chain(goal_at: int, cost: int) -> Model:
    """A corridor l0 - l1 - ... where each step costs ``cost``: h*(I) = goal_at * cost, one model per pair.

    The idle actions change nothing; they make the model's key slow to hash,
    which is where a thread switch lands in the middle of interning.
    """
    move = ActionSchema("move", (("?a", "loc"), ("?b", "loc")), pre=frozenset({("at", "?a"), ("next", "?a", "?b")}),
                        add=frozenset({("at", "?b")}), delete=frozenset({("at", "?a")}), cost=cost)
    idle = tuple(ActionSchema(f"idle{i}", (), pre=frozenset({("at", "l0")}), add=frozenset({("at", "l0")}))
                 for i in range(IDLE))
    locs = tuple((f"l{i}", "loc") for i in range(LOCS))
    init = frozenset({("at", "l0"), *(("next", f"l{i}", f"l{i + 1}") for i in range(LOCS - 1))})
    return Model("chain", f"to-l{goal_at}-by-{cost}", (("loc", None),),
                 (("at", ("loc",)), ("next", ("loc", "loc"))), locs, (move, *idle), init,
                 frozenset({("at", f"l{goal_at}")}), has_costs=True)


@pytest.fixture
def fine_grained_switching() -> Iterator[None]:
    """Let the interpreter switch threads as often as it can, so races show."""
    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    yield
    sys.setswitchinterval(old)


def hammer(oracle: Oracle, models: list[Model], threads: int = 16) -> list[tuple[Model, int, PlanResult]]:
    """Intern ``models`` from ``threads`` threads at once (each in its own order), then query each; return all."""
    start = threading.Barrier(threads)
    rows: list[tuple[Model, int, PlanResult]] = []
    errors: list[BaseException] = []

    def run(t: int) -> None:
        order = models[:]
        random.Random(t).shuffle(order)
        start.wait()
        try:
            ids = [oracle.cache.intern(m) for m in order]
            rows.extend((m, mid, oracle.h(m, m.init)) for m, mid in zip(order, ids))
        except BaseException as err:  # noqa: BLE001 - reported by the caller
            errors.append(err)

    workers = [threading.Thread(target=run, args=(t,)) for t in range(threads)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    assert errors == []
    return rows


def test_models_interned_from_many_threads_get_distinct_ids_and_answers_never_cross(
    fine_grained_switching: None,
) -> None:
    models = [chain(g, c) for g in range(1, LOCS) for c in range(1, COSTS + 1)]
    for _ in range(8):  # a fresh oracle each round: every model is new to it
        ids: dict[tuple[object, object], set[int]] = {}
        for m, mid, res in hammer(Oracle(reference_backend, jobs=8), models):
            ids.setdefault((m.actions, m.goal), set()).add(mid)
            goal_at, cost = (int(x.lstrip("l")) for x in m.problem.split("-")[1::2])
            assert res.status is Status.SOLVED and res.cost == goal_at * cost, f"{m.problem} got another's answer"
            assert res.plan is not None and validate(m, res.plan).valid, f"{m.problem} got another model's plan"
        assert all(len(v) == 1 for v in ids.values()), "one model got several ids"
        every = [next(iter(v)) for v in ids.values()]
        assert len(set(every)) == len(every) == len(models), "two models share an id"


def test_the_default_parallel_map_keeps_the_order_of_its_items() -> None:
    items = list(range(40))
    assert ThreadMap(jobs=4).map(lambda x: x * x, items) == [x * x for x in items]
    assert Oracle(reference_backend, jobs=3).map(str, items) == [str(x) for x in items]


# --------------------------------------------------------------------------
# relaxes() pairs actions by name.

# The robot's `look` needs (lit); its `grab` needs nothing. The human lists
# grab first and believes the opposite: grab needs (lit), look needs nothing.
# Nothing ever makes (lit) true, so only the robot can reach (seen).
PAIRED_ROBOT = """
(define (domain paired) (:requirements :strips :typing)
 (:types thing spot)
 (:predicates (lit) (seen))
 (:action look :parameters (?x - thing) :precondition (and (lit)) :effect (seen))
 (:action grab :parameters (?y - spot) :precondition (and) :effect (seen)))
"""
PAIRED_HUMAN = """
(define (domain paired) (:requirements :strips :typing)
 (:types thing spot)
 (:predicates (lit) (seen))
 (:action grab :parameters (?y - spot) :precondition (and (lit)) :effect (seen))
 (:action look :parameters (?x - thing) :precondition (and) :effect (seen)))
"""
# Only a spot exists: only grab can be grounded.
PAIRED_PROBLEM = """
(define (problem paired1) (:domain paired)
 (:objects s1 - spot)
 (:init)
 (:goal (seen)))
"""
# The same human model with only grab's precondition gone, actions still in the other order.
PAIRED_LOOSE = PAIRED_HUMAN.replace("(?y - spot) :precondition (and (lit))", "(?y - spot) :precondition (and)")


def paired(tmp_path: Path, human: str) -> tuple[Model, Model]:
    return api.load_pair(write(tmp_path, "robot.pddl", PAIRED_ROBOT), write(tmp_path, "problem.pddl", PAIRED_PROBLEM),
                         write(tmp_path, "human.pddl", human))


def test_relaxation_pairs_the_actions_of_a_reordered_human_domain_by_name(tmp_path: Path) -> None:
    robot, human = paired(tmp_path, PAIRED_HUMAN)
    assert [a.name for a in robot.actions] == ["look", "grab"] and [a.name for a in human.actions] == ["grab", "look"]
    assert not relaxes(human, robot), "the human's grab needs (lit): it does not relax the robot's model"
    assert not relaxes(robot, human), "the robot's look needs (lit): it does not relax the human's model"
    _, loose = paired(tmp_path, PAIRED_LOOSE)
    assert relaxes(loose, robot) and relaxes(loose, human)
    assert not relaxes(robot, loose)


def test_an_unsolvable_reordered_human_model_lends_no_bound_to_the_robot_model(tmp_path: Path) -> None:
    robot, human = paired(tmp_path, PAIRED_HUMAN)
    oracle = Oracle(RecordingBackend(reference_backend))
    assert oracle.h(human, human.init).status is Status.UNSOLVABLE
    got = oracle.h(robot, robot.init)
    want = reference_backend(robot, robot.init)
    assert (got.status, got.cost) == (want.status, want.cost) == (Status.SOLVED, 1)
    assert oracle.stats.planner_calls == 2


def test_a_reordered_relaxed_model_bounds_the_stricter_one_without_a_call(tmp_path: Path) -> None:
    robot, _ = paired(tmp_path, PAIRED_HUMAN)
    _, loose = paired(tmp_path, PAIRED_LOOSE)
    rec = RecordingBackend(reference_backend)
    oracle = Oracle(rec)
    assert oracle.h(loose, loose.init).cost == 1
    # The robot's rest of plan costs 1 and the relaxed model needs 1: no call.
    got = oracle.h(robot, robot.init, hints=[oracle.h(loose, loose.init).plan or ()])
    assert (got.cost, got.derived, len(rec.queries)) == (1, True, 1)


# --------------------------------------------------------------------------
# The timeout a failure reports.


def test_timeout_message_names_the_budget_the_call_had_not_the_configured_timeout() -> None:
    model = chain(2, 1)
    given: list[float] = []

    def silent_timeout(m: Model, s: State, budget: float) -> PlanResult:
        given.append(budget)
        return PlanResult(Status.TIMEOUT)

    oracle = Oracle(silent_timeout, timeout=600.0, deadline=time.monotonic() + 2.0)
    with pytest.raises(PlannerError) as info:
        oracle.h(model, model.init)
    assert info.value.timeout is True
    assert len(given) == 1 and 1.0 < given[0] <= 2.0
    assert f"after {given[0]:.1f} s" in str(info.value) and "600" not in str(info.value)


# --------------------------------------------------------------------------
# What the oracle hands a call, and what it is told.


class BoundedBackend:
    """A backend that takes the cheapest known plan (as the direct portfolio does) and records it."""

    takes_incumbent = True

    def __init__(self) -> None:
        self.known: list[object] = []

    def __call__(self, model: Model, state: State, timeout: float, known: object = None) -> PlanResult:
        self.known.append(known)
        return reference_backend(model, state, timeout)


def test_a_bounded_backend_is_handed_the_cheapest_known_plan_and_a_plain_one_is_not() -> None:
    model = chain(3, 2)
    plan = reference_backend(model, model.init).plan
    assert plan is not None
    bounded = BoundedBackend()
    got = Oracle(bounded).h(model, model.init, hints=[plan])
    assert got.cost == 6 and bounded.known == [(6, plan)]
    # Without a hint nothing is known, and a plain three-argument backend never gets the plan.
    assert Oracle(bounded).h(model, model.init).cost == 6 and bounded.known[-1] is None
    plain = RecordingBackend(reference_backend)
    assert Oracle(plain).h(model, model.init, hints=[plan]).cost == 6 and len(plain.queries) == 1


def test_an_answer_learned_from_the_robot_planner_costs_no_call_here_or_along_its_plan() -> None:
    model = chain(3, 1)
    want = reference_backend(model, model.init)
    assert want.plan is not None
    rec = RecordingBackend(reference_backend)
    oracle = Oracle(rec)
    oracle.record_optimal(model, model.init, want)
    assert oracle.h(model, model.init).cost == 3
    after = model.ground(want.plan[0]).apply(model.init)
    assert oracle.h(model, after).cost == 2
    assert rec.queries == [] and oracle.stats.planner_calls == 0


class BelowBackend(BoundedBackend):
    """Answers below() with the first plan it knows under the bound, like the greedy scout: not an optimal one."""

    def __init__(self, detour: tuple[object, ...] = ()) -> None:
        super().__init__()
        self.detour = detour
        self.asked: list[int] = []

    def below(self, model: Model, state: State, timeout: float, bound: int) -> PlanResult:
        self.asked.append(bound)
        if self.detour:
            v = validate(model, self.detour, state)  # type: ignore[arg-type]
            if v.valid and v.cost < bound:
                return PlanResult(Status.BOUNDED, bounds=upper(v.cost, self.detour))  # type: ignore[arg-type]
        best = reference_backend(model, state, timeout)
        if best.cost is not None and best.cost < bound:
            return best
        return PlanResult(Status.BOUNDED, bounds=lower(bound, "test"))


def test_cheaper_keeps_a_plan_that_is_not_optimal_as_an_upper_bound_only() -> None:
    model = chain(3, 1)
    best = reference_backend(model, model.init).plan
    assert best is not None
    detour = (Step("idle0", ()), *best)  # idles once at l0 first: valid, one dearer
    backend = BelowBackend(detour)
    oracle = Oracle(backend)
    assert oracle.cheaper(model, model.init, 5) is True  # the detour costs 4 < 5
    assert oracle.peek(model, model.init) is None  # 4 is not known optimal
    assert oracle.cheaper(model, model.init, 5) is True and len(backend.asked) == 1  # the plan is remembered
    assert oracle.h(model, model.init).cost == 3  # h* itself is still asked for, and right


def test_cheaper_no_proves_a_lower_bound_and_a_known_plan_of_that_cost_is_optimal() -> None:
    model = chain(3, 2)
    plan = reference_backend(model, model.init).plan
    assert plan is not None
    backend = BelowBackend()
    oracle = Oracle(backend)
    assert oracle.cheaper(model, model.init, 6, hints=[plan]) is False
    assert oracle.peek(model, model.init).cost == 6  # type: ignore[union-attr]
    assert oracle.cheaper(model, model.init, 5) is False and backend.asked == [6]  # from the cache


def test_cheaper_yes_at_the_proved_lower_bound_is_the_exact_answer() -> None:
    model = chain(3, 1)
    backend = BelowBackend()
    oracle = Oracle(backend)
    assert oracle.cheaper(model, model.init, 4, lower=3) is True
    assert oracle.peek(model, model.init).cost == 3  # type: ignore[union-attr]


def test_without_below_cheaper_asks_for_h_star() -> None:
    model = chain(2, 1)
    rec = RecordingBackend(reference_backend)
    oracle = Oracle(rec)
    assert oracle.cheaper(model, model.init, 3) is True and oracle.cheaper(model, model.init, 2) is False
    assert len(rec.queries) == 1
