"""The direct planner path: Python grounding, SAS+ on stdin, a portfolio of searches, UP as the fallback.

Every answer is compared with an independent planner (the suite's uniform
cost search, or the unified-planning engine on rover problems); timeouts,
failures and unsolvable tasks must come back as statuses, with no search
process or temporary folder left behind.
"""

from __future__ import annotations

import os
import random
import tempfile
from pathlib import Path
from typing import Any

import pytest
from conftest import SCENARIOS, reference_backend, write

from oeg_ros import api
from oeg_ros.core.model import (
    AT_END,
    AT_START,
    OVER_ALL,
    ActionSchema,
    Model,
    Step,
    durative_action,
    forced_states,
    validate,
)
from oeg_ros.core.oracle import PlanResult, Status
from oeg_ros.core.proofs import Claim
from oeg_ros.planners.engines import DirectBackend
from oeg_ros.planners.pddl_io import UPBackend
from oeg_ros.planners.portfolio import PORTFOLIO, SCOUT, Search, run_portfolio, search_bin_dir
from oeg_ros.planners.sas import ground_task, to_pddl, to_sas

BIN = search_bin_dir()


def _never(model: Model, state: Any, timeout: float) -> PlanResult:
    raise AssertionError("the direct path fell back to unified-planning")


def _states(pair: Any) -> list[tuple[Model, Any]]:
    """Initial states and the forced states along the robot's plan, in both models."""
    plan = pair.plan or reference_backend(pair.robot, pair.robot.init).plan or ()
    out = []
    for model in (pair.robot, pair.human):
        for s in forced_states(model, plan):
            out.append((model, s))
    return out


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_direct_portfolio_costs_equal_the_reference_search_on_every_forced_state(scenario: Any, name: str) -> None:
    pair = scenario(name)
    direct = DirectBackend(_never)
    for model, state in _states(pair):
        want = reference_backend(model, state)
        got = direct(model, state, 60)
        assert got.status is want.status, (name, sorted(state))
        if want.status is Status.SOLVED:
            assert got.cost == want.cost
            assert got.plan is not None
            v = validate(model, got.plan, state)
            assert v.valid and v.cost == want.cost
    assert direct.fallbacks == 0


@pytest.mark.parametrize("search", PORTFOLIO, ids=lambda s: s.name)
def test_every_portfolio_search_alone_finds_the_optimal_cost(scenario: Any, search: Search) -> None:
    pair = scenario("travel")
    direct = DirectBackend(_never, searches=(search,))
    for model, state in _states(pair):
        want = reference_backend(model, state)
        got = direct(model, state, 60)
        assert (got.status, got.cost) == (want.status, want.cost)


def test_direct_and_unified_planning_agree_on_rover_problems(rovers: Path) -> None:
    up = UPBackend("symk")
    direct = DirectBackend(_never)
    for prob in ("oeg-p01.pddl", "p02.pddl"):
        robot, human = api.load_pair(rovers / "oeg-robot-domain.pddl", rovers / prob,
                                     rovers / "human-domain-H.pddl", rovers / prob)
        plan = up(robot, robot.init, 120).plan
        assert plan is not None
        for model in (robot, human):
            for state in forced_states(model, plan)[::3]:
                want, got = up(model, state, 120), direct(model, state, 120)
                assert (got.status, got.cost) == (want.status, want.cost), (prob, model is robot)
    assert direct.fallbacks == 0


@pytest.mark.parametrize("search", [s for s in PORTFOLIO if s.bounded_config], ids=lambda s: s.name)
def test_a_bounded_search_returns_the_known_plan_when_nothing_is_cheaper(scenario: Any, search: Search) -> None:
    direct = DirectBackend(_never, searches=(search,), scout=False)
    checked = 0
    for name in sorted(SCENARIOS):
        for model, state in _states(scenario(name)):
            want = reference_backend(model, state)
            if want.status is not Status.SOLVED or not want.plan:
                continue
            assert want.cost is not None
            got = direct(model, state, 60, (want.cost, want.plan))
            assert (got.status, got.cost, got.plan) == (Status.SOLVED, want.cost, want.plan), name
            assert f"(bound {want.cost})" in got.message
            checked += 1
    assert checked >= 5


@pytest.mark.parametrize("search", [s for s in PORTFOLIO if s.bounded_config], ids=lambda s: s.name)
def test_a_bounded_search_finds_the_optimum_below_a_dearer_known_plan(scenario: Any, search: Search) -> None:
    # The robot's plan in the human's model is a valid plan there, and often
    # a dearer one: exactly the upper bound the oracle hands to a call.
    direct = DirectBackend(_never, searches=(search,))
    cheaper = 0
    for name in sorted(SCENARIOS):
        pair = scenario(name)
        plan = pair.plan or reference_backend(pair.robot, pair.robot.init).plan or ()
        v = validate(pair.human, plan, pair.human.init)
        want = reference_backend(pair.human, pair.human.init)
        if not v.valid or want.cost is None or want.cost >= v.cost:
            continue
        got = direct(pair.human, pair.human.init, 60, (v.cost, tuple(plan)))
        assert (got.status, got.cost) == (Status.SOLVED, want.cost), name
        assert got.plan is not None and validate(pair.human, got.plan, pair.human.init).cost == want.cost
        cheaper += 1
    assert cheaper >= 1


def test_the_bound_goes_to_symbolic_searches_only() -> None:
    by_name = {s.name: s for s in PORTFOLIO}
    assert by_name["sym-bd"].command(26) == "sym_bd(bound=26)"
    assert SCOUT.command(26) == "let(h, ff(), lazy_greedy([h], preferred=[h], bound=26))"
    assert by_name["sym-fw"].command(None) == "sym_fw()"
    # Fast Downward's A* bounds g, not f: given a bound it would search every state below it.
    astar = by_name["astar-lmcut-ss"]
    assert astar.command(26) == astar.config


def test_relaxed_unreachable_goal_is_unsolvable_without_a_search(scenario: Any) -> None:
    pair = scenario("unsolvable")
    model = pair.human if not reference_backend(pair.human, pair.human.init).solvable else pair.robot
    task = ground_task(model, model.init)
    assert reference_backend(model, model.init).status is Status.UNSOLVABLE
    assert task.unsolvable or DirectBackend(_never)(model, model.init, 60).status is Status.UNSOLVABLE


LOCK_DOMAIN = """
(define (domain lock)
 (:requirements :strips :negative-preconditions)
 (:predicates (locked) (open) (done))
 (:action unlock :parameters () :precondition (and (not (open))) :effect (and (not (locked))))
 (:action pass :parameters () :precondition (and (not (locked))) :effect (and (done))))
"""
# (open) holds and nothing deletes it: unlock never runs, but relaxed
# reachability (which ignores negative preconditions) reaches (done).
LOCK_PROBLEM = "(define (problem l) (:domain lock) (:init (locked) (open)) (:goal (done)))"


def test_search_proves_unsolvable_what_relaxed_reachability_cannot(tmp_path: Path) -> None:
    model = api.load_pair(write(tmp_path, "d.pddl", LOCK_DOMAIN), write(tmp_path, "p.pddl", LOCK_PROBLEM))[0]
    assert reference_backend(model, model.init).status is Status.UNSOLVABLE
    for search in PORTFOLIO:
        assert DirectBackend(_never, searches=(search,))(model, model.init, 60).status is Status.UNSOLVABLE


def counter_model(bits: int) -> Model:
    """A binary counter from 0 to 2^bits - 1: a plan of 2^bits - 1 steps, hard for every search here.

    Incrementing sets the lowest off bit and clears every bit below it: one
    STRIPS action per bit. Built directly: the PDDL reader takes seconds on it.
    """
    names = [f"b{i}" for i in range(bits)]
    actions = tuple(
        ActionSchema(f"inc{i}", (), pre=frozenset((x,) for x in names[:i]), neg_pre=frozenset({(b,)}),
                     add=frozenset({(b,)}), delete=frozenset((x,) for x in names[:i]))
        for i, b in enumerate(names)
    )
    return Model("counter", "c", (), tuple((b, ()) for b in names), (), actions, frozenset(),
                 frozenset((b,) for b in names))


def _searches_in(scratch: Path) -> list[str]:
    """Command lines of the search processes (of anyone) working in ``scratch``."""
    out = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            text = cmdline.read_bytes().decode(errors="replace")
        except OSError:
            continue
        if str(scratch) in text and "downward" in text:
            out.append(text)
    return out


def _search_processes() -> list[str]:
    """Processes of ours still running a search, the translator or the preprocessor."""
    me = str(os.getpid())
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            cmd = (stat.parent / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if fields[1] == me and ("downward" in cmd or "translate" in cmd or "preprocess" in cmd):
            out.append(cmd)
    return out


def test_timeout_becomes_a_status_and_leaves_no_process_or_folder(tmp_path: Path,
                                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    model = counter_model(22)
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    res = DirectBackend(_never)(model, model.init, 0.5)
    assert res.status is Status.TIMEOUT and "timed out" in res.message
    assert _search_processes() == []
    assert list(scratch.iterdir()) == []


def test_first_proof_wins_and_the_slower_searches_are_stopped(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    model = counter_model(4)
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    assert BIN is not None
    task = ground_task(model, model.init)
    # A* answers in milliseconds, while the symbolic searches still wait
    # for the translator (a Python process): those are the ones stopped.
    out = run_portfolio(to_sas(task), to_pddl(model, model.init), PORTFOLIO, 60, BIN)
    assert (out.proof.claim, out.winner) == (Claim.EXACT, "astar-lmcut-ss")
    assert out.proof.plan is not None and len(out.proof.plan) == 15
    assert _search_processes() == []
    assert list(scratch.iterdir()) == []


def test_a_failing_search_does_not_stop_the_others_and_all_failing_falls_back() -> None:
    pytest.importorskip("up_symk")
    bad = Search("bad", "no_such_search()", complete=True)
    good = PORTFOLIO[0]
    calls: list[int] = []

    def fallback(model: Model, state: Any, timeout: float) -> PlanResult:
        calls.append(1)
        return reference_backend(model, state, timeout)

    from conftest import load_scenario

    pair = load_scenario("keys", Path(tempfile.mkdtemp(prefix="oeg-test-")))
    want = reference_backend(pair.robot, pair.robot.init)
    mixed = DirectBackend(fallback, searches=(bad, good))(pair.robot, pair.robot.init, 60)
    assert (mixed.status, mixed.cost, calls) == (Status.SOLVED, want.cost, [])
    broken = DirectBackend(fallback, searches=(bad,))
    res = broken(pair.robot, pair.robot.init, 60)
    assert (res.status, res.cost, calls, broken.fallbacks) == (Status.SOLVED, want.cost, [1], 1)


def test_duplicate_transitions_are_merged_and_irrelevant_facts_dropped(rovers: Path) -> None:
    _, human = api.load_pair(rovers / "oeg-robot-domain.pddl", rovers / "oeg-p01.pddl",
                             rovers / "human-domain-H.pddl", rovers / "oeg-p01.pddl")
    task = ground_task(human, human.init)
    drops = [op for op in task.operators if op.step.action == "drop"]
    stores = {o for o, t in human.objects if t == "store"}
    # The human's drop names a rover it does not use: one transition per store.
    assert len(drops) == len(stores)
    assert all(at[0] not in ("visible", "can_traverse") for at in task.facts)  # static: never a variable
    assert Step("drop", drops[0].step.args) == drops[0].step


def test_after_a_hard_call_the_winning_search_starts_alone_on_that_model() -> None:
    direct = DirectBackend(_never)
    key = ("model",)
    default = ({"sym-fw": 2.0}, {"astar-lmcut-ss": 2.0})  # A* hands its core to forward search
    assert direct._schedule(key) == default  # first call: the default portfolio
    direct._learn(key, "sym-fw", 1.0)
    assert direct._schedule(key) == default  # a cheap call teaches nothing
    direct._learn(key, "sym-fw", 40.0)
    assert direct._schedule(key) == ({"astar-lmcut-ss": 40.0, "sym-bd": 40.0, "sym-fw": 0.0}, {})
    assert direct._schedule(("other",)) == default
    assert direct.wins == {"sym-fw": 2}


def test_searches_die_with_the_process_that_started_them(tmp_path: Path) -> None:
    # A caller killed outright (no finally runs) must not leave searches behind.
    import subprocess
    import sys
    import time

    scratch = tmp_path / "tmp"
    scratch.mkdir()
    code = (
        "import sys, threading; sys.path.insert(0, sys.argv[1]);"
        "from test_core_direct import counter_model, _never;"
        "from oeg_ros.planners.engines import DirectBackend;"
        "m = counter_model(24);"
        "threading.Thread(target=DirectBackend(_never), args=(m, m.init, 600)).start()"
    )
    env = {**os.environ, "TMPDIR": str(scratch)}
    caller = subprocess.Popen([sys.executable, "-c", code, str(Path(__file__).parent)], env=env)

    def searches() -> list[str]:
        return _searches_in(scratch)

    for _ in range(200):  # wait for the searches to run (bounded)
        if searches():
            break
        time.sleep(0.05)
    assert searches(), "the searches never started"
    caller.kill()
    caller.wait()
    for _ in range(100):
        if not searches():
            break
        time.sleep(0.05)
    assert searches() == []


def test_a_search_with_a_stop_time_gives_its_core_to_the_others_but_never_stops_last(tmp_path: Path) -> None:
    import threading
    import time

    assert BIN is not None
    model = counter_model(24)  # hard for every search: nothing answers within these budgets
    task = ground_task(model, model.init)
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    # Both read the direct task: no translator wait.
    astar, fw = PORTFOLIO[0], Search("fw-direct", "sym_fw()", complete=True)
    seen: list[set[str]] = []

    def running() -> set[str]:
        return {"astar" if "astar(" in text else "fw" for text in _searches_in(scratch)}

    def watch() -> None:
        end = time.monotonic() + 2.0  # the portfolio runs 2.5 s
        while time.monotonic() < end:
            seen.append(running())
            time.sleep(0.05)

    old = tempfile.tempdir
    tempfile.tempdir = str(scratch)
    try:
        watcher = threading.Thread(target=watch)
        watcher.start()
        status = run_portfolio(to_sas(task), None, (astar, fw), 2.5, BIN, stops={astar.name: 0.5}).failure
        watcher.join()
        # Alone, a search with a stop time runs to the end of its budget.
        alone = run_portfolio(to_sas(task), None, (astar,), 1.0, BIN, stops={astar.name: 0.2}).failure
    finally:
        tempfile.tempdir = old
    assert status is Status.TIMEOUT and alone is Status.TIMEOUT
    assert {"astar", "fw"} in seen  # both ran at first
    assert seen[-1] == {"fw"}  # A* stopped after 0.5 s, forward search went on


def test_the_scout_tightens_the_bound_and_a_bounded_search_proves_its_plan_optimal(scenario: Any) -> None:
    bd = next(s for s in PORTFOLIO if s.name == "sym-bd")
    direct = DirectBackend(_never, searches=(bd,))  # with the scout
    proved = 0
    for name in sorted(SCENARIOS):
        for model, state in _states(scenario(name)):
            want = reference_backend(model, state)
            got = direct(model, state, 60)
            assert (got.status, got.cost) == (want.status, want.cost), name
            if got.plan:
                assert validate(model, got.plan, state).cost == want.cost
            proved += "(bound" in got.message
    assert proved >= 3  # the scout's plan came back, proved optimal by the bounded search


def test_below_answers_whether_anything_is_cheaper_than_a_bound(scenario: Any) -> None:
    direct = DirectBackend(_never)
    checked = 0
    for name in sorted(SCENARIOS):
        for model, state in _states(scenario(name)):
            want = reference_backend(model, state)
            if want.cost is None or want.cost == 0:
                continue
            yes = direct.below(model, state, 60, want.cost + 1).proof
            assert yes.plan is not None and yes.high < want.cost + 1, name
            assert validate(model, yes.plan, state).cost == yes.high == want.cost
            assert direct.below(model, state, 60, want.cost).proof.low >= want.cost, name
            checked += 1
    assert checked >= 5 and direct.fallbacks == 0


# --------------------------------------------------------------------------
# The encodings allow exactly what the model allows (one ground semantics: GroundAction).


def never_model() -> Model:
    """Only ``jump`` reaches the goal, and it never runs: its start deletes (ready), which it needs over all."""
    jump = durative_action("jump", (), {("delete", AT_START, ("ready",)), ("pre", OVER_ALL, ("ready",)),
                                        ("add", AT_END, ("goal",))})
    assert jump.never
    return Model("never", "n", (), (("ready", ()), ("goal", ())), (), (jump,), frozenset({("ready",)}),
                 frozenset({("goal",)}))


def contradiction_model() -> Model:
    """flip(?x ?y) needs (p ?x) and (not (p ?y)): flip(a, a) needs p(a) both true and false, and is the only way."""
    flip = ActionSchema("flip", (("?x", "obj"), ("?y", "obj")), pre=frozenset({("p", "?x")}),
                        neg_pre=frozenset({("p", "?y")}), add=frozenset({("goal",)}))
    setp = ActionSchema("set", (("?x", "obj"),), add=frozenset({("p", "?x")}))
    return Model("flip", "f", (("obj", None),), (("p", ("obj",)), ("goal", ())), (("a", "obj"),), (flip, setp),
                 frozenset(), frozenset({("goal",)}))


@pytest.mark.parametrize("make", [never_model, contradiction_model], ids=["never", "p-and-not-p"])
def test_the_direct_encodings_allow_no_action_the_model_forbids(make: Any) -> None:
    model = make()
    assert reference_backend(model, model.init).status is Status.UNSOLVABLE
    task = ground_task(model, model.init)
    assert all(model.ground(op.step).possible for op in task.operators)
    # Every search, on the SAS+ task or on the PDDL the translator reads, proves it without the fallback.
    for search in PORTFOLIO:
        assert DirectBackend(_never, searches=(search,))(model, model.init, 60).status is Status.UNSOLVABLE


def test_the_pddl_written_for_the_translator_leaves_out_an_action_that_never_runs() -> None:
    domain, _ = to_pddl(never_model(), never_model().init)
    assert "jump" not in domain


def _random_lifted(rng: random.Random) -> Model:
    """Two objects, a unary and a nullary predicate, actions over (?x ?y): p(?x) and (not p(?y)) meet at x = y."""
    terms = [("p", "?x"), ("p", "?y"), ("q", "?x"), ("r",)]
    actions = []
    for i in range(3):
        pick = rng.sample(terms, 3)
        actions.append(ActionSchema(
            f"a{i}", (("?x", "obj"), ("?y", "obj")), pre=frozenset(pick[:1]), neg_pre=frozenset(pick[1:2]),
            add=frozenset(rng.sample(terms, 2)), delete=frozenset(rng.sample(terms, 1)), cost=rng.randint(1, 3)))
    init = frozenset(at for at in [("p", "a"), ("q", "b"), ("r",)] if rng.random() < 0.5)
    goal = frozenset(rng.sample([("p", "b"), ("q", "a"), ("r",)], 2))
    return Model("lifted", "l", (("obj", None),), (("p", ("obj",)), ("q", ("obj",)), ("r", ())),
                 (("a", "obj"), ("b", "obj")), tuple(actions), init, goal, has_costs=True)


def test_random_lifted_models_get_the_reference_cost_from_every_encoding_without_a_fallback() -> None:
    rng = random.Random(3)
    by_name = {s.name: s for s in PORTFOLIO}
    on_sas = DirectBackend(_never, searches=(by_name["astar-lmcut-ss"],), scout=False)
    on_pddl = DirectBackend(_never, searches=(by_name["sym-bd"],), scout=False)
    up = UPBackend("symk")  # the unified-planning problem: written from the same planner_actions()
    for i in range(12):
        model = _random_lifted(rng)
        want = reference_backend(model, model.init)
        for direct in (on_sas, on_pddl, *[up] * (i % 3 == 0)):
            got = direct(model, model.init, 60)
            assert (got.status, got.cost) == (want.status, want.cost), model.actions
