"""The one module that talks to unified-planning: reading PDDL and running planners.

Models are converted at the border into the frozen structures of
:mod:`oeg_ros.core.model`; the rest of the package never sees a UP object.
"""

from __future__ import annotations

import os
import re
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

from oeg_ros.core.comments import predicate_comments
from oeg_ros.core.errors import ModelError, UsageError
from oeg_ros.core.model import (
    AT_END,
    AT_START,
    OVER_ALL,
    ActionSchema,
    Atom,
    Model,
    State,
    Step,
    durative_action,
    planner_actions,
)
from oeg_ros.core.oracle import PlanResult, Status
from oeg_ros.core.pool import Pool
from oeg_ros.core.proofs import Proof, from_search

ENGINES = {"symk": "symk-opt", "fd": "fast-downward-opt"}
PLANNERS = tuple(ENGINES)  # the planner names every option and parameter accepts
# SymK's default bidirectional search picks directions by measured time, so
# among optimal plans it returns a different one from run to run. Forward
# search is deterministic but much slower on hard tasks, so it gets a budget
# and bidirectional search takes over when it runs out: a longer budget keeps
# plans reproducible on harder tasks, a shorter one answers sooner
# (docs/bench/tuning.md). A*/LM-cut (fd) is deterministic already.
DETERMINISTIC = {"symk": {"symk_search_config": "sym_fw()"}, "fd": {}}
DETERMINISTIC_BUDGET_S = 20.0


def _up() -> Any:
    # Imported lazily: loading unified-planning is slow, and the
    # message-only paths of the nodes never need it.
    import unified_planning.shortcuts as shortcuts

    shortcuts.get_environment().credits_stream = None
    return shortcuts


def load_model(domain: str | os.PathLike[str], problem: str | os.PathLike[str]) -> Model:
    """Read a PDDL domain and problem into a :class:`Model`, naming the file on any error."""
    from unified_planning.io import PDDLReader

    _up()
    dpath, ppath = Path(domain), Path(problem)
    for path, what in ((dpath, "domain"), (ppath, "problem")):
        if not path.is_file():
            raise ModelError(f"{what} file not found", context=str(path))
    domain_text, problem_text = _read_text(dpath), _read_text(ppath)
    _reject_unsupported(domain_text, dpath)
    try:
        # The domain alone first, so its errors name the domain file; the
        # domain's name survives only here (the problem's name replaces it).
        domain_name = PDDLReader().parse_problem_string(domain_text, None).name
    except Exception as err:  # noqa: BLE001 - the reader raises many kinds
        raise ModelError(f"cannot parse PDDL domain: {_one_line(err)}", context=str(dpath)) from err
    try:
        up_problem = PDDLReader().parse_problem_string(domain_text, problem_text)
    except Exception as err:  # noqa: BLE001
        raise ModelError(f"cannot parse PDDL problem: {_one_line(err)}", context=str(ppath)) from err
    try:
        model = _from_up(up_problem, source=f"{dpath} + {ppath}", domain=domain_name)
    except ModelError as err:
        raise err.with_context(f"{dpath} + {ppath}") from None
    return replace(model, comments=tuple(sorted(predicate_comments(domain_text).items())))


def load_domain(domain: str | os.PathLike[str]) -> Model:
    """Read a PDDL domain alone (no objects, no init): enough for its lexicon (``oeg phrases``)."""
    from unified_planning.io import PDDLReader

    _up()
    dpath = Path(domain)
    if not dpath.is_file():
        raise ModelError("domain file not found", context=str(dpath))
    text = _read_text(dpath)
    _reject_unsupported(text, dpath)
    try:
        up_problem = PDDLReader().parse_problem_string(text, None)
        model = _from_up(up_problem, source=str(dpath), domain=up_problem.name)
    except ModelError as err:
        raise err.with_context(str(dpath)) from None
    except Exception as err:  # noqa: BLE001 - the reader raises many kinds
        raise ModelError(f"cannot parse PDDL domain: {_one_line(err)}", context=str(dpath)) from err
    return replace(model, comments=tuple(sorted(predicate_comments(text).items())))


# PlanSys2's domains declare an empty ``(:functions )`` section, which the UP
# reader rejects; an empty section declares nothing, so it is dropped.
_EMPTY_FUNCTIONS = re.compile(r"\(\s*:functions(?:\s|;[^\n]*(?:\n|$))*\)", re.IGNORECASE)
_DERIVED = re.compile(r"\(\s*:derived\b", re.IGNORECASE)


def _read_text(path: Path) -> str:
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise ModelError(f"cannot read PDDL file: {_one_line(err)}", context=str(path)) from None
    return _EMPTY_FUNCTIONS.sub(" ", text)


def _reject_unsupported(domain_text: str, path: Path) -> None:
    """Name constructs the reading of docs/semantics.md does not cover before the parser gets them."""
    body = "\n".join(line.split(";", 1)[0] for line in domain_text.splitlines())
    if _DERIVED.search(body):
        raise ModelError("derived predicates (:derived) are not supported", context=str(path))


def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split()) or type(err).__name__
    return text[:300]


def _atom(exp: Any, where: str) -> Atom:
    if not exp.is_fluent_exp():
        raise ModelError(f"{where}: unsupported expression {exp} (only STRIPS atoms are supported)")
    if not exp.fluent().type.is_bool_type():
        raise ModelError(f"{where}: numeric fluent {exp.fluent().name} is used; only durations may use one")
    args: list[str] = []
    for arg in exp.args:
        if arg.is_parameter_exp():
            args.append("?" + arg.parameter().name.lower())
        elif arg.is_object_exp():
            args.append(arg.object().name.lower())
        else:
            raise ModelError(f"{where}: unsupported argument {arg}")
    return (exp.fluent().name.lower(), *args)


def _conjuncts(exp: Any) -> list[Any]:
    return [a for c in exp.args for a in _conjuncts(c)] if exp.is_and() else [exp]


def _from_up(p: Any, source: str, domain: str) -> Model:
    types = tuple(
        (t.name.lower(), t.father.name.lower() if t.father is not None else None) for t in p.user_types
    )
    preds = []
    # A temporal domain may compute durations from numeric fluents ((= ?duration (distance ?a ?b))):
    # durations are ignored, so such fluents are too; any other use of them is rejected where it occurs.
    temporal = any(hasattr(a, "duration") for a in p.actions)
    for f in p.fluents:
        if not f.type.is_bool_type():
            if temporal:
                continue
            raise ModelError(
                f"numeric fluent {f.name} is not supported (only :action-costs' total-cost and durations)"
            )
        preds.append((f.name.lower(), tuple(par.type.name.lower() for par in f.signature)))
    costs: dict[str, int] = {}
    has_costs = False
    for metric in p.quality_metrics:
        if not metric.is_minimize_action_costs():
            raise ModelError(f"unsupported metric {metric}")
        has_costs = True
        for action in p.actions:
            c = metric.get_action_cost(action)
            if c is None or not c.is_int_constant():
                raise ModelError(f"action {action.name}: cost must be a constant integer")
            costs[action.name.lower()] = int(c.constant_value())
    actions = []
    for a in p.actions:
        name = a.name.lower()
        where = f"action {name}"
        params = tuple(("?" + par.name.lower(), par.type.name.lower()) for par in a.parameters)
        if hasattr(a, "duration"):
            actions.append(durative_action(name, params, _timed_parts(a, where), costs.get(name, 1)))
            continue
        if not hasattr(a, "effects") or not hasattr(a, "preconditions"):
            raise ModelError(f"{where}: only instantaneous and durative actions are supported")
        pre: set[Atom] = set()
        neg: set[Atom] = set()
        for cond in (c for top in a.preconditions for c in _conjuncts(top)):
            if cond.is_not():
                neg.add(_atom(cond.arg(0), where))
            elif cond.is_true():
                continue
            else:
                pre.add(_atom(cond, where))
        add: set[Atom] = set()
        dele: set[Atom] = set()
        for eff in a.effects:
            _check_effect(eff, where)
            target = add if eff.value.is_true() else dele
            target.add(_atom(eff.fluent, where))
        actions.append(
            ActionSchema(
                name, params, frozenset(pre), frozenset(neg), frozenset(add), frozenset(dele), costs.get(name, 1)
            )
        )
    init = set()
    # Durations are read and ignored (docs/semantics.md); they are not fluents.
    for fexp, val in p.explicit_initial_values.items():
        if fexp.is_fluent_exp() and not fexp.fluent().type.is_bool_type() and temporal:
            continue  # a value only durations use
        if val.is_true():
            init.add(_atom(fexp, "init"))
        elif not val.is_false():
            raise ModelError(f"init: unsupported value {val} for {fexp}")
    goal = set()
    for g in (c for top in p.goals for c in _conjuncts(top)):
        if g.is_not():
            raise ModelError("goal: negative goals are not supported")
        goal.add(_atom(g, "goal"))
    objects = tuple((o.name.lower(), o.type.name.lower()) for o in p.all_objects)
    return Model(
        domain=(domain or "").lower(),
        problem=(getattr(p, "name", "") or "").lower(),
        types=types,
        predicates=tuple(sorted(preds)),
        objects=objects,
        actions=tuple(actions),
        init=frozenset(init),
        goal=frozenset(goal),
        has_costs=has_costs,
        source=source,
    )


def _check_effect(eff: Any, where: str) -> None:
    if eff.is_conditional():
        raise ModelError(f"{where}: conditional effects (when) are not supported")
    if eff.is_forall():
        raise ModelError(f"{where}: universal effects (forall) are not supported")
    if not eff.is_assignment() or not eff.fluent.type.is_bool_type():
        raise ModelError(f"{where}: numeric effects are not supported")


def _interval_time(interval: Any, where: str) -> str:
    lo, hi = interval.lower, interval.upper
    if lo.delay != 0 or hi.delay != 0:
        raise ModelError(f"{where}: timed conditions with a delay are not supported")
    if lo.is_from_start() and hi.is_from_start():
        return AT_START
    if lo.is_from_end() and hi.is_from_end():
        return AT_END
    if lo.is_from_start() and hi.is_from_end():
        return OVER_ALL
    raise ModelError(f"{where}: unsupported condition interval {interval}")


def _timed_parts(a: Any, where: str) -> list[tuple[str, str, Atom]]:
    """Return a durative action's (field, time, atom) parts; its duration is ignored."""
    parts: list[tuple[str, str, Atom]] = []
    for interval, conds in a.conditions.items():
        time_ = _interval_time(interval, where)
        for cond in (c for top in conds for c in _conjuncts(top)):
            if cond.is_true():
                continue
            if cond.is_not():
                parts.append(("neg_pre", time_, _atom(cond.arg(0), f"{where} ({time_})")))
            else:
                parts.append(("pre", time_, _atom(cond, f"{where} ({time_})")))
    for timing, effects in a.effects.items():
        if timing.delay != 0 or not (timing.is_from_start() or timing.is_from_end()):
            raise ModelError(f"{where}: effects at {timing} are not supported (only at start, at end)")
        time_ = AT_START if timing.is_from_start() else AT_END
        for eff in effects:
            _check_effect(eff, f"{where} ({time_})")
            parts.append(("add" if eff.value.is_true() else "delete", time_, _atom(eff.fluent, f"{where} ({time_})")))
    if getattr(a, "simulated_effects", None):
        raise ModelError(f"{where}: simulated effects are not supported")
    return parts


class UPBackend:
    """Solve (model, state) with a UP optimal engine.

    UP's expression manager is process-global and not thread-safe (and
    up-fast-downward builds expressions in the global environment), so
    parallel calls run in worker *processes*, one call at a time each;
    with ``jobs == 1`` calls run in this process under a lock. ``pool``
    says where the worker processes are (:mod:`oeg_ros.planners.pools`: a
    Dask cluster, say); by default this backend starts ``jobs`` local ones.
    """

    def __init__(
        self, planner: str = "symk", jobs: int = 1, deterministic: bool = False, pool: Pool | None = None
    ) -> None:
        if planner not in ENGINES:
            raise UsageError(f"unknown planner {planner!r}; choose one of {', '.join(ENGINES)}")
        self.planner = planner
        self.engine_name = ENGINES[planner]
        self.jobs = max(1, jobs)
        self.deterministic = deterministic
        self.params: dict[str, str] = dict(DETERMINISTIC[planner]) if deterministic else {}
        self._lock = threading.Lock()
        self._pool: Pool | None = pool
        self._own_pool = pool is None

    def version(self) -> str:
        from importlib.metadata import PackageNotFoundError, version

        dist = {"symk": "up-symk", "fd": "up-fast-downward"}[self.planner]
        try:
            extra = (
                f", {self.params['symk_search_config']} for up to {DETERMINISTIC_BUDGET_S:g} s" if self.params else ""
            )
            return f"{self.engine_name} ({dist} {version(dist)}{extra})"
        except PackageNotFoundError:
            return self.engine_name

    def __call__(self, model: Model, state: State, timeout: float) -> PlanResult:
        if self.params:
            budget = min(timeout, DETERMINISTIC_BUDGET_S)
            res = self._run(model, state, budget, self.params)
            if res.status is not Status.TIMEOUT or timeout <= budget:
                return res
            return self._run(model, state, timeout - budget, {})
        return self._run(model, state, timeout, {})

    def _run(self, model: Model, state: State, timeout: float, params: dict[str, str]) -> PlanResult:
        if self.jobs == 1 and self._pool is None:
            with self._lock:
                return solve(self.engine_name, model, state, timeout, params)
        with self._lock:
            if self._pool is None:
                from oeg_ros.planners.pools import ProcessPool

                self._pool = ProcessPool(self.jobs)
        try:
            result: PlanResult = self._pool.submit(solve, self.engine_name, model, state, timeout, params).result()
        except Exception as err:  # noqa: BLE001 - a dead worker becomes a status
            return PlanResult(Status.ERROR, message=f"{self.engine_name} worker failed: {_one_line(err)}")
        return result

    def close(self) -> None:
        if self._pool is not None and self._own_pool:
            self._pool.close()
            self._pool = None


_ENGINES: dict[str, Any] = {}
# One call at a time per process, whoever calls: a Dask worker with several
# threads, or two backends of one process (UP is not thread-safe).
_SOLVE_LOCK = threading.Lock()


def solve(
    engine_name: str, model: Model, state: State, timeout: float, params: dict[str, str] | None = None
) -> PlanResult:
    """Run one planner call in this process (UP writes its files to a fresh temporary directory)."""
    with _SOLVE_LOCK:
        return _solve(engine_name, model, state, timeout, params)


def _solve(engine_name: str, model: Model, state: State, timeout: float, params: dict[str, str] | None) -> PlanResult:
    start = time.monotonic()
    key = engine_name + repr(sorted((params or {}).items()))
    try:
        shortcuts = _up()
        engine = _ENGINES.get(key)
        if engine is None:
            engine = shortcuts.OneshotPlanner(name=engine_name, params=dict(params or {}))
            _keep_files_in_tempdir(engine)
            _ENGINES[key] = engine
        problem = to_up_problem(model, state, shortcuts.get_environment())
        res = engine.solve(problem, timeout=timeout)
    except Exception as err:  # noqa: BLE001 - a crashing engine becomes a status
        return PlanResult(Status.ERROR, message=f"{engine_name} failed: {_one_line(err)}")
    return _convert(res, model, time.monotonic() - start, timeout, engine_name)


def stop_planners() -> int:
    """End the planner processes running in this process's calls; return how many were running.

    UP starts each planner in its own session, so a signal to this process
    does not reach it, and a call interrupted by an exception would leave it
    running and its temporary folder behind. Ended first, the interrupted
    call returns and UP removes the folder as usual.
    """
    import signal

    ended = 0
    for engine in list(_ENGINES.values()):
        proc = getattr(engine, "_process", None)
        if proc is None or proc.poll() is not None:
            continue
        try:
            os.killpg(os.getpgid(proc.pid), signal.SIGTERM)
            ended += 1
        except (ProcessLookupError, PermissionError):
            pass
    return ended


def _keep_files_in_tempdir(engine: Any) -> None:
    """Make the planner write its translator output next to its plan file.

    UP runs each call in a fresh temporary directory, but the Fast Downward
    driver (SymK's too) writes ``output.sas`` into the *process's* working
    directory, so parallel calls (threads, or two oeg processes in one
    folder) would overwrite each other's tasks. ``--sas-file`` is a driver
    option; it goes right after ``--plan-file <path>``.
    """
    original = engine._get_cmd

    def get_cmd(domain_filename: str, problem_filename: str, plan_filename: str) -> list[str]:
        cmd = list(original(domain_filename, problem_filename, plan_filename))
        at = cmd.index(plan_filename) + 1
        sas = os.path.join(os.path.dirname(plan_filename), "output.sas")
        return [*cmd[:at], "--sas-file", sas, *cmd[at:]]

    engine._get_cmd = get_cmd


def _convert(res: Any, model: Model, elapsed: float, timeout: float, engine: str) -> PlanResult:
    from unified_planning.engines import PlanGenerationResultStatus as S

    # Every engine of ENGINES runs an optimal, complete search, so what its
    # answer proves is decided as for any complete search (UP calls Fast
    # Downward's "ended without a plan" UNSOLVABLE_INCOMPLETELY whatever the search).
    proved: Proof | None = None
    if res.status in (S.SOLVED_SATISFICING, S.SOLVED_OPTIMALLY):
        steps = tuple(
            Step(ai.action.name.lower(), tuple(str(x.object().name).lower() for x in ai.actual_parameters))
            for ai in res.plan.actions
        )
        proved = from_search(engine, True, None, steps, sum(model.action(s.action).cost for s in steps))
    elif res.status in (S.UNSOLVABLE_PROVEN, S.UNSOLVABLE_INCOMPLETELY):
        proved = from_search(engine, True, None)
    answer = None if proved is None else proved.answer()
    if answer is not None:
        return answer
    if res.status == S.TIMEOUT:
        return PlanResult(Status.TIMEOUT, message=f"{engine} timed out after {timeout:g} s")
    logs = " ".join(" ".join(str(m.message).split()[-30:]) for m in (res.log_messages or []))[-300:]
    return PlanResult(Status.ERROR, message=f"{engine} returned {res.status.name} after {elapsed:.1f} s {logs}".strip())


def to_up_problem(model: Model, state: State, env: Any) -> Any:
    """Build a UP problem for ``model`` with initial state ``state``."""
    from unified_planning.model import (
        Fluent,
        InstantaneousAction,
        MinimizeActionCosts,
        MinimizeSequentialPlanLength,
        Object,
        Problem,
    )

    tm, em = env.type_manager, env.expression_manager
    parents = dict(model.types)
    utypes: dict[str, Any] = {}

    def utype(name: str) -> Any:
        if name not in utypes:
            par = parents.get(name)
            utypes[name] = tm.UserType(name, utype(par) if par and par != "object" else None)
        return utypes[name]

    prob = Problem(model.problem or "p", environment=env)
    fluents = {}
    for name, sig in model.predicates:
        fl = Fluent(name, tm.BoolType(), environment=env, **{f"a{i}": utype(t) for i, t in enumerate(sig)})
        fluents[name] = fl
        prob.add_fluent(fl, default_initial_value=False)
    objects = {n: Object(n, utype(t), env) for n, t in model.objects}
    prob.add_objects(objects.values())

    def ground_exp(atom: Atom, scope: Callable[[str], Any]) -> Any:
        return em.FluentExp(fluents[atom[0]], [scope(x) for x in atom[1:]])

    up_actions = {}
    # Never-applicable actions are left out, deletes that are also adds are not written (planner_actions).
    for a in planner_actions(model):
        # A durative action goes to the planner as its instantaneous reading.
        act = InstantaneousAction(a.name, _env=env, **{p[1:]: utype(t) for p, t in a.params})

        def scope(x: str, act: Any = act) -> Any:
            return act.parameter(x[1:]) if x.startswith("?") else objects[x]

        for at in sorted(a.pre):
            act.add_precondition(ground_exp(at, scope))
        for at in sorted(a.neg_pre):
            act.add_precondition(em.Not(ground_exp(at, scope)))
        for at in sorted(a.delete):
            act.add_effect(ground_exp(at, scope), False)
        for at in sorted(a.add):
            act.add_effect(ground_exp(at, scope), True)
        prob.add_action(act)
        up_actions[a.name] = act

    def obj(x: str) -> Any:
        return objects[x]

    for at in sorted(state):
        prob.set_initial_value(ground_exp(at, obj), True)
    for at in sorted(model.goal):
        prob.add_goal(ground_exp(at, obj))
    if model.has_costs:
        prob.add_quality_metric(
            MinimizeActionCosts({act: em.Int(model.action(n).cost) for n, act in up_actions.items()}, environment=env)
        )
    else:
        prob.add_quality_metric(MinimizeSequentialPlanLength(environment=env))
    return prob
