"""Shared fixtures and checkers of the core test suite (test_core_*.py).

* Tiny hand-built scenarios (PDDL text) whose answers are worked out by hand
  in the tests that use them.
* :func:`reference_backend`: an independent uniform-cost search over the
  ground model, used as the planner behind the *checking* oracles, so the
  checks do not share the UP translation or the bounds with the code under test.
* :class:`RecordingBackend`: wraps any backend and remembers every query, so
  each strategy run can assert that no (model, state) reached a planner twice.
* :func:`check_result`: the properties of docs/semantics.md, run on every strategy
  result of the suite (online: necessary, sufficient, ⊆ Δ, direction, no
  repeats, oeg monotonic, minimality by brute force; mce/mme: their goal test
  and minimality by brute force).
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from oeg_ros import api
from oeg_ros.core.explicability import Judge, Mode
from oeg_ros.core.features import Change, Kind, apply_changes, delta, gamma
from oeg_ros.core.model import Atom, Model, State, Step
from oeg_ros.core.oracle import Oracle, PlanResult, Status
from oeg_ros.core.strategies import Result
from oeg_ros.resources import rovers_dir

ONLINE = ("oeg", "oeg-minimal")
STRATEGIES = ("mce", "mme", "oeg", "oeg-minimal")
PLANNER = "symk"  # `fd` is exercised once, in test_core_planning.py

# --------------------------------------------------------------------------
# Keep planner litter (output.sas, plan files) out of the work tree.


@pytest.fixture(autouse=True)
def _core_tests_run_in_a_scratch_dir(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory,
                                     monkeypatch: pytest.MonkeyPatch) -> None:
    if request.module.__name__.startswith("test_core_"):
        monkeypatch.chdir(tmp_path_factory.getbasetemp())


# --------------------------------------------------------------------------
# The authors' rover pair, shipped in data/rovers ($OEG_ROVERS_DIR overrides).

ROVER_FILES = ("oeg-robot-domain.pddl", "human-domain-H.pddl", "oeg-p01.pddl", "p02.pddl")


@pytest.fixture(scope="session")
def rovers() -> Path:
    d = rovers_dir()
    missing = [f for f in ROVER_FILES if not (d / f).is_file()]
    assert missing == [], f"rover data missing in {d}: the repository ships it in data/rovers"
    return d


# --------------------------------------------------------------------------
# Tiny scenarios. Each is (robot domain, robot problem, human domain, human problem, plan or None).

KEYS_ROBOT = """
(define (domain keys)
 (:requirements :strips :typing)
 (:types key door)
 (:predicates (has ?k - key) (fits ?k - key ?d - door) (open ?d - door) (charged) (inside))
 (:action pick :parameters (?k - key) :precondition (and) :effect (has ?k))
 (:action unlock :parameters (?k - key ?d - door) :precondition (and (fits ?k ?d) (has ?k)) :effect (open ?d))
 (:action charge :parameters () :precondition (and) :effect (charged))
 (:action enter :parameters (?d - door) :precondition (and (open ?d) (charged)) :effect (inside)))
"""
KEYS_HUMAN = (
    KEYS_ROBOT.replace("(and (fits ?k ?d) (has ?k))", "(and (fits ?k ?d))")
    .replace("(and (open ?d) (charged))", "(and (open ?d))")
)
KEYS_PROBLEM = """
(define (problem keys1) (:domain keys)
 (:objects k1 - key d1 - door)
 (:init (fits k1 d1))
 (:goal (and (open d1) (inside))))
"""
KEYS_PLAN = "(pick k1)\n(unlock k1 d1)\n(charge)\n(enter d1)\n"

SHORTCUT_ROBOT = """
(define (domain shortcut)
 (:requirements :strips)
 (:predicates (m1) (g) (q) (r))
 (:action long1 :parameters () :precondition (and) :effect (m1))
 (:action long2 :parameters () :precondition (m1) :effect (g))
 (:action short :parameters () :precondition (and (q) (r)) :effect (g)))
"""
SHORTCUT_HUMAN = SHORTCUT_ROBOT.replace("(and (q) (r))", "(and)")
SHORTCUT_ROBOT_PROBLEM = "(define (problem sc) (:domain shortcut) (:init (q)) (:goal (g)))"
SHORTCUT_HUMAN_PROBLEM = "(define (problem sc) (:domain shortcut) (:init) (:goal (g)))"

TIE_ROBOT = """
(define (domain tie)
 (:requirements :strips :typing)
 (:types item)
 (:predicates (has ?x - item) (idle))
 (:action get :parameters (?x - item) :precondition (and) :effect (and (has ?x) (not (idle)))))
"""
TIE_HUMAN = TIE_ROBOT.replace("(and (has ?x) (not (idle)))", "(and (has ?x))")
TIE_PROBLEM = """
(define (problem tie2) (:domain tie)
 (:objects a b - item)
 (:init (idle))
 (:goal (and (has a) (has b))))
"""

# beam deletes and re-adds (free ?c), like rovers' communicate_image_data.
VACUOUS_ROBOT = """
(define (domain relay)
 (:requirements :strips :typing)
 (:types channel)
 (:predicates (at_site) (has_data) (free ?c - channel) (sent))
 (:action go :parameters () :precondition (and) :effect (at_site))
 (:action collect :parameters () :precondition (at_site) :effect (has_data))
 (:action beam :parameters (?c - channel) :precondition (and (has_data) (free ?c))
  :effect (and (not (free ?c)) (free ?c) (sent))))
"""
VACUOUS_HUMAN = (
    VACUOUS_ROBOT.replace(":precondition (at_site)", ":precondition (and)")
    .replace("(and (not (free ?c)) (free ?c) (sent))", "(and (free ?c) (sent))")
)
VACUOUS_PROBLEM = """
(define (problem relay1) (:domain relay)
 (:objects c1 - channel)
 (:init (free c1))
 (:goal (sent)))
"""

CORRIDOR = """
(define (domain corridor)
 (:requirements :strips :typing)
 (:types loc)
 (:predicates (at ?l - loc) (link ?a - loc ?b - loc) (flag))
 (:action move :parameters (?from - loc ?to - loc)
  :precondition (and (at ?from) (link ?from ?to))
  :effect (and (not (at ?from)) (at ?to)))
 (:action raise_flag :parameters () :precondition (and) :effect (flag)))
"""
CORRIDOR_LINKS = "(link a b) (link b c) (link a d) (link d e) (link e c)"


def corridor_problem(links: str = CORRIDOR_LINKS, goal: str = "(at c)", objects: str = "a b c d e - loc") -> str:
    return f"""
(define (problem corridor1) (:domain corridor)
 (:objects {objects})
 (:init (at a) {links})
 (:goal (and {goal})))
"""


TRAVEL_ROBOT = """
(define (domain travel)
 (:requirements :strips :action-costs)
 (:predicates (home) (there) (wings))
 (:functions (total-cost) - number)
 (:action walk :parameters () :precondition (home)
  :effect (and (not (home)) (there) (increase (total-cost) 1)))
 (:action fly :parameters () :precondition (and (home) (wings))
  :effect (and (not (home)) (there) (increase (total-cost) 1))))
"""
TRAVEL_HUMAN = (
    TRAVEL_ROBOT.replace("(and (home) (wings))", "(and (home))")
    .replace("(there) (increase (total-cost) 1)))\n (:action fly", "(there) (increase (total-cost) 2)))\n (:action fly")
)
TRAVEL_PROBLEM = """
(define (problem travel1) (:domain travel)
 (:init (home) (= (total-cost) 0))
 (:goal (there))
 (:metric minimize (total-cost)))
"""

SCENARIOS: dict[str, tuple[str, str, str, str, str | None]] = {
    # Two differences, each needed at a different step of a fixed plan.
    "keys": (KEYS_ROBOT, KEYS_PROBLEM, KEYS_HUMAN, KEYS_PROBLEM, KEYS_PLAN),
    # (q) and (r) preconditions of short plus init (q): monotonicity matters.
    "shortcut": (SHORTCUT_ROBOT, SHORTCUT_ROBOT_PROBLEM, SHORTCUT_HUMAN, SHORTCUT_HUMAN_PROBLEM, None),
    "tie-ab": (TIE_ROBOT, TIE_PROBLEM, TIE_HUMAN, TIE_PROBLEM, "(get a)\n(get b)\n"),
    "tie-ba": (TIE_ROBOT, TIE_PROBLEM, TIE_HUMAN, TIE_PROBLEM, "(get b)\n(get a)\n"),
    "vacuous": (VACUOUS_ROBOT, VACUOUS_PROBLEM, VACUOUS_HUMAN, VACUOUS_PROBLEM, None),
    # The human does not know (link b c) nor (link e c): no plan at all.
    "unsolvable": (
        CORRIDOR, corridor_problem(), CORRIDOR, corridor_problem("(link a b) (link a d) (link d e)"), None
    ),
    # The human also expects (flag), which the robot never raises.
    "end-goal": (CORRIDOR, corridor_problem(), CORRIDOR, corridor_problem(goal="(at c) (flag)"), None),
    # Costs: the human thinks walking costs 2 and flying needs no wings.
    "travel": (TRAVEL_ROBOT, TRAVEL_PROBLEM, TRAVEL_HUMAN, TRAVEL_PROBLEM, None),
    # A plan that is not optimal in M^R (a -> d -> e -> c costs 3, via b 2);
    # the human does not know (link b c) and believes in a direct (link a c).
    "detour": (CORRIDOR, corridor_problem(), CORRIDOR,
               corridor_problem("(link a b) (link a d) (link d e) (link e c) (link a c)"),
               "(move a d)\n(move d e)\n(move e c)\n"),
}


@dataclass
class Pair:
    name: str
    robot: Model
    human: Model
    plan: tuple[Step, ...] | None
    files: dict[str, Path] = field(default_factory=dict)


def write(dir_: Path, name: str, text: str) -> Path:
    p = dir_ / name
    p.write_text(text)
    return p


def load_scenario(name: str, dir_: Path) -> Pair:
    from oeg_ros.core.model import parse_plan

    rd, rp, hd, hp, plan = SCENARIOS[name]
    dir_.mkdir(parents=True, exist_ok=True)
    files = {
        "robot_domain": write(dir_, "robot-domain.pddl", rd),
        "robot_problem": write(dir_, "robot-problem.pddl", rp),
        "human_domain": write(dir_, "human-domain.pddl", hd),
        "human_problem": write(dir_, "human-problem.pddl", hp),
    }
    if plan is not None:
        files["plan"] = write(dir_, "robot.plan", plan)
    robot, human = api.load_pair(files["robot_domain"], files["robot_problem"], files["human_domain"],
                                 files["human_problem"])
    return Pair(name, robot, human, parse_plan(plan) if plan is not None else None, files)


@pytest.fixture(scope="session")
def scenario(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """``scenario(name)`` -> :class:`Pair`, loaded once per session from PDDL files."""
    cache: dict[str, Pair] = {}
    base = tmp_path_factory.mktemp("scenarios")

    def get(name: str) -> Pair:
        if name not in cache:
            cache[name] = load_scenario(name, base / name)
        return cache[name]

    return get


# --------------------------------------------------------------------------
# Backends.


def _subtype(t: str, target: str, parents: dict[str, str | None]) -> bool:
    seen = set()
    while t is not None and t not in seen:
        if t == target:
            return True
        seen.add(t)
        t = parents.get(t)  # type: ignore[assignment]
    return target == "object"


def ground_steps(model: Model) -> list[Step]:
    """Every ground step of ``model`` (all type-correct bindings), sorted."""
    parents = dict(model.types)
    out = []
    for a in model.actions:
        domains = [[o for o, t in model.objects if _subtype(t, pt, parents)] for _, pt in a.params]
        for args in itertools.product(*domains):
            out.append(Step(a.name, tuple(args)))
    return sorted(out, key=lambda s: (s.action, s.args))


def _bind(atoms: frozenset[Atom], binding: dict[str, str]) -> frozenset[Atom]:
    return frozenset((at[0], *(binding.get(x, x) for x in at[1:])) for at in atoms)


def reference_backend(model: Model, state: State, timeout: float = 0.0) -> PlanResult:
    """Optimal plan by uniform-cost search: independent of UP, of the bounds and of GroundAction."""
    ground = []
    for step in ground_steps(model):
        a = model.action_map[step.action]
        if a.never:
            continue  # a durative action whose own start rules out its later conditions runs nowhere
        b = {p: x for (p, _), x in zip(a.params, step.args)}
        ground.append((step, _bind(a.pre, b), _bind(a.neg_pre, b), _bind(a.add, b), _bind(a.delete, b), a.cost))
    tie = itertools.count()
    frontier: list[tuple[int, int, State, tuple[Step, ...]]] = [(0, next(tie), state, ())]
    best = {state: 0}
    while frontier:
        cost, _, s, plan = heapq.heappop(frontier)
        if cost > best.get(s, cost):
            continue
        if model.goal <= s:
            return PlanResult(Status.SOLVED, cost, plan)
        for step, pre, neg, add, dele, c in ground:
            if pre <= s and not (neg & s):
                ns = (s - dele) | add
                nc = cost + c
                if nc < best.get(ns, nc + 1):
                    best[ns] = nc
                    heapq.heappush(frontier, (nc, next(tie), ns, (*plan, step)))
    return PlanResult(Status.UNSOLVABLE)


def _forced(model: Model, plan: Sequence[Step]) -> list[State]:
    states = [model.init]
    for step in plan:
        a = model.action_map[step.action]
        b = {p: x for (p, _), x in zip(a.params, step.args)}
        states.append((states[-1] - _bind(a.delete, b)) | _bind(a.add, b))
    return states


def regret_by_definition(model: Model, plan: Sequence[Step], t: int) -> float:
    """regret_M(t) = c(a_t) + h*(s_t+1) - h*(s_t) with the reference search (docs/semantics.md, 0-based t).

    ∞ when a_t is not applicable in s_t, or when h*(s_t+1) = ∞ but h*(s_t) < ∞.
    """
    states = _forced(model, plan)
    a = model.action_map[plan[t].action]
    b = {p: x for (p, _), x in zip(a.params, plan[t].args)}
    if a.never or not (_bind(a.pre, b) <= states[t]) or (_bind(a.neg_pre, b) & states[t]):
        return math.inf
    here, after = reference_backend(model, states[t]), reference_backend(model, states[t + 1])
    h0 = math.inf if here.cost is None else here.cost
    h1 = math.inf if after.cost is None else after.cost
    if h1 == math.inf:
        return math.inf  # (both ∞: no continuation at all; never explicable)
    return a.cost + h1 - h0


def explicable_by_definition(model: Model, plan: Sequence[Step], t: int, robot: Model | None = None) -> bool:
    """docs/semantics.md read literally, with the reference search and nothing of the Judge.

    s_0 = I; s_j = a_j's effects applied to s_{j-1} (no precondition check);
    a_t (0-based here) is explicable iff its preconditions hold in s_t,
    h*(s_t) < ∞ and c(a_t) + h*(s_{t+1}) = h*(s_t); the end (t = n) iff s_n ⊇ G.
    With ``robot`` (a plan that need not be optimal there): iff h*(s_t) < ∞
    and regret_M(t) <= regret_{M^R}(t) along the robot's own states.
    """
    states = _forced(model, plan)
    if t == len(plan):
        return model.goal <= states[t]
    allowed = 0.0 if robot is None else regret_by_definition(robot, plan, t)
    here = reference_backend(model, states[t])
    if here.cost is None:
        return False
    return regret_by_definition(model, plan, t) <= allowed


class RecordingBackend:
    """Wrap a backend; remember every query, tagged by the kind of answer asked for.

    ``h`` queries (h*, any optimal plan) and ``plan`` queries (the planner's
    own plan, paper-faithful mode and the robot's plan) are separate
    questions; asking either twice for the same (actions, goal, state) is a
    wasted planner call.
    """

    def __init__(self, inner: Any, tag: str = "h", log: list[tuple[str, object, object, State]] | None = None) -> None:
        self.inner = inner
        self.tag = tag
        self.queries: list[tuple[str, object, object, State]] = [] if log is None else log
        # Pass the direct path's extras through, so that what the oracle does
        # with them (a known plan as the bound, "anything cheaper?") is what runs here too.
        self.takes_incumbent = getattr(inner, "takes_incumbent", False)
        if hasattr(inner, "below"):
            self.below = self._below

    def __call__(self, model: Model, state: State, timeout: float, known: Any = None) -> PlanResult:
        self.queries.append((self.tag, model.actions, model.goal, state))
        if known is not None and self.takes_incumbent:
            return self.inner(model, state, timeout, known)  # type: ignore[no-any-return]
        return self.inner(model, state, timeout)  # type: ignore[no-any-return]

    def _below(self, model: Model, state: State, timeout: float, bound: int) -> PlanResult:
        self.queries.append((f"below {bound}", model.actions, model.goal, state))
        return self.inner.below(model, state, timeout, bound)  # type: ignore[no-any-return]

    def version(self) -> str:
        return self.inner.version() if hasattr(self.inner, "version") else "recorded"

    def close(self) -> None:
        if hasattr(self.inner, "close"):
            self.inner.close()

    def repeats(self) -> list[tuple[str, object, object, State]]:
        seen: set[tuple[str, object, object, State]] = set()
        dup = []
        for q in self.queries:
            if q in seen:
                dup.append(q)
            seen.add(q)
        return dup


def recorded_oracle(planner: str = PLANNER, timeout: float = 120.0, jobs: int = 1) -> Oracle:
    """A real oracle (``api.make_oracle``) whose backends record every query in one log."""
    oracle = api.make_oracle(planner, timeout, jobs)
    rec = RecordingBackend(oracle.backend, "h")
    oracle.backend = rec
    if getattr(oracle, "plan_backend", None) is not None:
        oracle.plan_backend = RecordingBackend(oracle.plan_backend, "plan", rec.queries)
    return oracle


def close_oracle(oracle: Oracle) -> None:
    for b in (oracle.backend, getattr(oracle, "plan_backend", None)):
        if hasattr(b, "close"):
            b.close()


def assert_no_repeated_queries(oracle: Oracle) -> None:
    rec = oracle.backend
    assert isinstance(rec, RecordingBackend)
    assert rec.repeats() == [], "the same (model, state) was sent to the planner twice"
    assert oracle.stats.planner_calls == len(rec.queries)


def checking_oracle() -> Oracle:
    """A fresh oracle for the checks: reference search, cache on, bounds off."""
    return Oracle(reference_backend, timeout=60.0, use_bounds=False)


# --------------------------------------------------------------------------
# Rendering answers so that tests can state them by hand.


def show(change: Change) -> str:
    """``add precondition take_image (calibrated ?i ?r)``; ``remove goal - (flag)``; ``add cost walk 1``."""
    f = change.feature
    what = f.atom_str() if f.kind is not Kind.COST else str(f.value)
    return f"{change.change} {f.kind.value} {f.action or '-'} {what}"


Parts = Sequence[tuple[int, Sequence[Change]]]


def parts_of(result: Result) -> list[tuple[int, tuple[Change, ...]]]:
    return [(p.step, p.changes) for p in result.parts]


def shown(parts: Parts) -> list[tuple[int, list[str]]]:
    return [(t, [show(c) for c in cs]) for t, cs in parts]


def parts_from_json(data: dict[str, Any]) -> tuple[tuple[Step, ...], list[tuple[int, tuple[Change, ...]]]]:
    plan = tuple(Step(s["action"], tuple(s["args"])) for s in data["plan"])
    parts = [(e["step"], tuple(Change.from_json(f) for f in e["features"])) for e in data["explanations"]]
    return plan, parts


# --------------------------------------------------------------------------
# The properties of docs/semantics.md.


def subsets(pool: Iterable[Change], max_size: int | None = None) -> Iterator[frozenset[Change]]:
    items = sorted(pool, key=lambda c: c.key)
    top = len(items) if max_size is None else min(max_size, len(items))
    for k in range(top + 1):
        for cs in itertools.combinations(items, k):
            yield frozenset(cs)


def vacuous(change: Change, robot: Model, human: Model) -> bool:
    """Independent of the core: a delete effect that the same action adds in both models."""
    f = change.feature
    if f.kind is not Kind.DELETE_EFFECT:
        return False
    return f.atom in robot.action_map[f.action].add and f.atom in human.action_map[f.action].add


def check_changes(robot: Model, human: Model, parts: Parts) -> None:
    """⊆ Δ, each change moves M^H towards M^R, none twice, none vacuous, none empty."""
    d = set(delta(robot, human))
    gr, gh = gamma(robot), gamma(human)
    every = [c for _, cs in parts for c in cs]
    assert len(every) == len(set(every)), f"a change is given twice: {[show(c) for c in every]}"
    for t, cs in parts:
        assert cs, f"empty sub-explanation at step {t}"
    for c in every:
        assert c in d, f"{show(c)} is not in Δ"
        if c.change == "add":
            assert c.feature in gr and c.feature not in gh, f"{show(c)} does not add a feature of M^R"
        else:
            assert c.change == "remove", show(c)
            assert c.feature in gh and c.feature not in gr, f"{show(c)} does not remove a feature of M^H"
        assert not vacuous(c, robot, human), f"vacuous change {show(c)} was explained"


def _keeps(judge: Judge, human: Model, known: frozenset[Change], sub: frozenset[Change], rest: frozenset[Change],
           first: int, last: int) -> bool:
    """Steps first..last explicable in M^H + known + sub + X for every X ⊆ rest \\ sub."""
    return all(
        judge.explicable(apply_changes(human, known | sub | x), s)
        for x in subsets(rest - sub)
        for s in range(first, last + 1)
    )


def check_online(robot: Model, human: Model, plan: Sequence[Step], parts: Parts, strategy: str,
                 oracle: Oracle | None = None, brute: bool = True, mode: Mode = Mode.TIE_ROBUST) -> None:
    """Necessary, sufficient (every step and the end), and for ``brute`` monotonicity and minimality."""
    n = len(plan)
    judge = Judge(oracle or checking_oracle(), plan, mode, robot=robot)
    steps = [t for t, _ in parts]
    assert steps == sorted(set(steps)), f"sub-explanations not in strictly increasing step order: {steps}"
    assert all(0 <= t <= n for t in steps), steps
    check_changes(robot, human, parts)
    d = frozenset(delta(robot, human))
    known: frozenset[Change] = frozenset()
    lo, seg = 0, 0
    for k, (t, cs) in enumerate(parts, 1):
        e = frozenset(cs)
        before = apply_changes(human, known)
        for s in range(lo, t):
            assert judge.explicable(before, s), f"step {s} is not explicable in M^H+E_{k - 1} (not sufficient)"
        assert not judge.explicable(before, t), f"e_{k} given before step {t}, explicable without it (not necessary)"
        assert judge.explicable(apply_changes(human, known | e), t), f"e_{k} does not make step {t} explicable"
        rest = d - known

        def qualifies(sub: frozenset[Change], t: int = t, known: frozenset[Change] = known,
                      rest: frozenset[Change] = rest, seg: int = seg) -> bool:
            if strategy == "oeg-minimal":
                return judge.explicable(apply_changes(human, known | sub), t)
            return _keeps(judge, human, known, sub, rest, seg, t)

        if brute and strategy == "oeg":
            # Monotonic: the whole prefix up to t_k survives any later changes.
            assert _keeps(judge, human, known, e, rest, 0, t), (
                f"e_{k} is not monotonic: some X ⊆ R \\ e_{k} makes a step ≤ {t} inexplicable"
            )
        if brute:
            for s_ in subsets(rest, len(e) - 1):
                assert not qualifies(s_), f"e_{k} is not minimal: {[show(c) for c in s_]} also qualifies"
            if len(e) == 1:
                # Tie-break: changes to a_{t_k}'s own schema first, then the sorted JSON text.
                action = plan[t].action if t < n else None
                order = sorted(rest, key=lambda c: (c.feature.action != action or action is None, c.key))
                first = next(c for c in order if qualifies(frozenset({c})))
                assert e == {first}, f"tie-break: {show(first)} comes before {show(next(iter(e)))}"
        known |= e
        lo, seg = t, t + 1
    after = apply_changes(human, known)
    for s in range(lo, n + 1):
        assert judge.explicable(after, s), f"step {s} is not explicable after all explanations (not sufficient)"


def check_up_front(robot: Model, human: Model, plan: Sequence[Step], parts: Parts, strategy: str,
                   oracle: Oracle | None = None, brute: bool = True, mode: Mode = Mode.TIE_ROBUST) -> None:
    """mce: π* optimal in M^H+E; mme: also in every model between; both smallest (brute force)."""
    check_changes(robot, human, parts)
    assert len(parts) <= 1 and all(t == 0 for t, _ in parts), f"{strategy} is given once, before step 1"
    e = frozenset(c for _, cs in parts for c in cs)
    judge = Judge(oracle or checking_oracle(), plan, mode, robot=robot)
    d = frozenset(delta(robot, human))

    def good(sub: frozenset[Change]) -> bool:
        if strategy == "mce":
            return judge.plan_within_regret(apply_changes(human, sub))
        return all(judge.plan_within_regret(apply_changes(human, sub | x)) for x in subsets(d - sub))

    assert judge.plan_within_regret(apply_changes(human, e)), f"π* is not optimal in M^H + {strategy}"
    if brute:
        assert good(e), f"{strategy} answer fails its own definition"
        for s_ in subsets(d, len(e) - 1):
            assert not good(s_), f"{strategy} is not minimal: {[show(c) for c in s_]} also qualifies"


def check_result(robot: Model, human: Model, strategy: str, plan: Sequence[Step], parts: Parts,
                 oracle: Oracle | None = None, brute: bool = True, mode: Mode = Mode.TIE_ROBUST) -> None:
    """Every property of docs/semantics.md for one result; ``oracle`` defaults to a fresh reference oracle.

    In mode ``plan`` the reference search stands in for "the planner", so
    use it there only where every optimal plan is unique.
    """
    if strategy in ONLINE:
        check_online(robot, human, plan, parts, strategy, oracle, brute, mode)
    else:
        check_up_front(robot, human, plan, parts, strategy, oracle, brute, mode)


def check_run(robot: Model, human: Model, result: Result, oracle: Oracle | None = None, brute: bool = True) -> None:
    """:func:`check_result` on a :class:`Result`."""
    assert result.total_features == sum(len(p.changes) for p in result.parts)
    check_result(robot, human, result.strategy, result.plan, parts_of(result), oracle, brute, result.mode)


def check_json_result(robot: Model, human: Model, data: dict[str, Any], oracle: Oracle | None = None,
                      brute: bool = True) -> None:
    """:func:`check_result` on the JSON of ``oeg explain --json``."""
    plan, parts = parts_from_json(data)
    assert data["total_features"] == sum(len(cs) for _, cs in parts)
    mode = Mode(data.get("explicability", "tie-robust"))
    check_result(robot, human, data["strategy"], plan, parts, oracle, brute, mode)


# --------------------------------------------------------------------------
# Strategy runs on the tiny scenarios: one real oracle per scenario, every
# result checked, every oracle checked for repeated planner queries.


@pytest.fixture(scope="session")
def solve(scenario: Any) -> Any:
    """``solve(name, strategy)`` -> checked :class:`Result` (cached per session)."""
    oracles: dict[str, Oracle] = {}
    results: dict[tuple[str, str], Result] = {}

    def run(name: str, strategy: str) -> Result:
        if (name, strategy) not in results:
            pair = scenario(name)
            oracle = oracles.setdefault(name, recorded_oracle())
            res = api.explain(pair.robot, pair.human, strategy, oracle, pair.plan).result
            assert res.strategy == strategy
            if pair.plan is not None:
                assert res.plan == pair.plan
            check_run(pair.robot, pair.human, res)
            assert_no_repeated_queries(oracle)
            results[(name, strategy)] = res
        return results[(name, strategy)]

    return run
