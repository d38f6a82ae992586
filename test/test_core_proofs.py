"""What a search result proves (docs/semantics.md, section 6): one typed value, decided in one place.

Only a complete search proves: a greedy search that ends without a plan
proves nothing, a search that took no bound proves nothing about a bound,
and a plan counts only when it is valid in the model and costs what the
search says it costs.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest
from conftest import reference_backend

from oeg_ros.core.errors import PlannerError
from oeg_ros.core.model import ActionSchema, Model, State, Step
from oeg_ros.core.proofs import NOTHING, Claim, PlanResult, Proof, Status, after_step, from_search, lower, upper
from oeg_ros.planners.engines import DirectBackend
from oeg_ros.planners.portfolio import PORTFOLIO, SCOUT, Search, run_portfolio, search_bin_dir
from oeg_ros.planners.sas import ground_task, to_sas

BIN = search_bin_dir()
needs_bin = pytest.mark.skipif(BIN is None, reason="up-symk's search binary is not installed")
PLAN = (Step("a3", ()), Step("a2", ()))


def trap() -> Model:
    """Goal {p, s}; the optimum is a3, a2 (cost 2), but enforced hill-climbing with pruning gets stuck."""
    def act(name: str, pre: set[str], neg: set[str], add: set[str], dele: set[str], cost: int) -> ActionSchema:
        return ActionSchema(name, (), frozenset((x,) for x in pre), frozenset((x,) for x in neg),
                            frozenset((x,) for x in add), frozenset((x,) for x in dele), cost)

    actions = (act("a0", {"q"}, set(), {"r", "s"}, {"r", "s"}, 2), act("a1", {"p"}, set(), {"r", "s"}, {"r", "s"}, 4),
               act("a2", set(), {"r"}, {"p", "r"}, {"r", "p"}, 1), act("a3", set(), {"q"}, {"s"}, {"p", "s"}, 1))
    return Model("trap", "t", (), tuple((x, ()) for x in "pqrs"), (), actions, frozenset(),
                 frozenset({("p",), ("s",)}), has_costs=True)


class Fallback:
    """The reference search as the direct path's fallback, counting how often it is asked."""

    def __init__(self) -> None:
        self.calls = 0

    def __call__(self, model: Model, state: State, timeout: float) -> PlanResult:
        self.calls += 1
        return reference_backend(model, state)


EHC = Search("ehc-ff", "let(h, ff(), ehc(h, preferred=[h], preferred_usage=PRUNE_BY_PREFERRED))", complete=False)


def test_every_search_configuration_says_whether_it_is_complete() -> None:
    assert all(s.complete for s in PORTFOLIO)
    assert not SCOUT.complete


def test_only_a_complete_search_proves_and_only_about_the_bound_it_took() -> None:
    assert from_search("greedy", False, 5) is NOTHING
    assert from_search("greedy", False, 5, PLAN, 2) == upper(2, PLAN)
    assert from_search("sym", True, 5) == lower(5, "sym")
    assert from_search("astar", True, None) == lower(math.inf, "astar")  # no bound taken: no plan at all
    assert from_search("astar", True, None, PLAN, 2).claim is Claim.EXACT
    astar = next(s for s in PORTFOLIO if s.name == "astar-lmcut-ss")
    assert astar.took(5) is None and next(s for s in PORTFOLIO if s.name == "sym-bd").took(5) == 5


def test_proofs_meet_into_an_exact_answer_and_refuse_a_contradiction() -> None:
    met = lower(2, "sym") & upper(2, PLAN)
    assert met.claim is Claim.EXACT and met.answer() == PlanResult(Status.SOLVED, 2, PLAN)
    assert (lower(1, "sym") & upper(2, PLAN)).claim is Claim.BOUNDS
    assert lower(math.inf, "astar").answer() == PlanResult(Status.UNSOLVABLE)
    assert NOTHING.answer() is None and NOTHING.claim is Claim.NOTHING
    with pytest.raises(PlannerError, match="contradictory"):
        Proof(low=3, high=2, plan=PLAN)


def test_a_step_from_a_known_state_bounds_the_next_state_from_below_only() -> None:
    # h*(s) <= c(a) + h*(a(s)): an exact 5 before a step of cost 2 proves at least 3 after it.
    assert after_step(Proof(5, 5, PLAN[:1] * 5, "sym"), 2) == lower(3, "sym")
    assert after_step(lower(2, "sym"), 2) is NOTHING


@needs_bin
def test_an_incomplete_search_that_ends_without_a_plan_proves_nothing() -> None:
    model = trap()
    assert reference_backend(model, model.init).cost == 2
    assert BIN is not None
    out = run_portfolio(to_sas(ground_task(model, model.init)), None, (EHC,), 60, BIN)
    assert out.proof.claim is Claim.NOTHING, "exit 12 of a greedy search is no proof of unsolvability"
    fallback = Fallback()
    res = DirectBackend(fallback, searches=(EHC,), scout=False)(model, model.init, 60)
    assert (res.status, res.cost, fallback.calls) == (Status.SOLVED, 2, 1)


FAKE = """#!{python}
import sys
args = sys.argv[1:]
out, config = args[args.index("--internal-plan-file") + 1], args[args.index("--search") + 1]
sys.stdin.read()
if config.startswith("exit"):
    sys.exit(int(config[4:]))
_, cost, steps = config.split("|")
with open(out, "w") as fh:
    fh.write("".join("(" + s + ")\\n" for s in steps.split(",")) + "; cost = " + cost + " (general cost)\\n")
"""


@pytest.fixture
def fake_bin(tmp_path: Path) -> Path:
    """A stand-in for the search binary: a config ``exitN`` exits N, ``plan|COST|a,b`` writes that plan."""
    (tmp_path / "downward").write_text(FAKE.format(python=sys.executable))
    (tmp_path / "downward").chmod(0o755)
    return tmp_path


def test_a_search_that_takes_no_bound_proves_no_bound_when_it_ends(fake_bin: Path) -> None:
    # The scout finds a plan of cost 2 below the caller's 6; A* (which takes no bound) then ends
    # without a plan. That says "no plan at all" (which contradicts the scout), never "nothing below 2 or 6".
    astar = Search("astar", "exit12", complete=True)
    scout = Search("scout", "plan|2|a3,a2", complete=False, bounded_config="plan|2|a3,a2")
    model = trap()
    out = run_portfolio(to_sas(ground_task(model, model.init)), None, (astar,), 30, fake_bin, bound=6, scout=scout)
    assert (out.proof.low, out.proof.by) == (math.inf, "astar")
    direct = DirectBackend(Fallback(), searches=(astar,), scout=False)
    direct.bin_dir = fake_bin
    res = direct(model, model.init, 30, (6, (*PLAN, Step("a1", ()))))
    assert direct.fallbacks == 1 and (res.status, res.cost) == (Status.SOLVED, 2)


def test_a_plan_that_costs_other_than_its_search_says_is_no_answer(fake_bin: Path) -> None:
    model = trap()
    liar = Search("liar", "plan|1|a3,a2", complete=True)  # a valid plan, but it costs 2
    direct = DirectBackend(Fallback(), searches=(liar,), scout=False)
    direct.bin_dir = fake_bin
    res = direct(model, model.init, 30)
    assert direct.fallbacks == 1 and (res.status, res.cost) == (Status.SOLVED, 2)
