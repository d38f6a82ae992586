"""Ground a :class:`Model` from a state and write the SAS+ task the search binary reads.

Why: every planner call through unified-planning writes PDDL, starts the
Fast Downward driver and runs its Python translator again, although the
oracle asks about many states of one model. The model is already in Python,
so grounding it here (relaxed reachability from the state, then relevance)
costs milliseconds, and the search binary can read the task on its stdin.

Every fact becomes a binary variable (value 0 = the atom holds): no
invariant synthesis, so the task is ready in milliseconds and makes no
assumption about which states are reachable (the oracle's states are forced,
docs/semantics.md). That suits A*/LM-cut. Symbolic search needs the
translator's multi-valued variables and mutexes, so :func:`to_pddl` writes
the same model and state for the translator, which checks its invariants
against that state itself (see :mod:`oeg_ros.planners.engines`).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable
from dataclasses import dataclass

from oeg_ros.core.model import ActionSchema, Atom, Model, State, Step, planner_actions


class TooLarge(Exception):
    """The ground task exceeds the limit: the caller falls back to the translator path."""


@dataclass(frozen=True)
class Operator:
    step: Step
    pre: frozenset[Atom]
    neg_pre: frozenset[Atom]
    add: frozenset[Atom]
    delete: frozenset[Atom]  # deletes that are not also adds (PDDL: adds win)
    cost: int


@dataclass(frozen=True)
class Task:
    """A ground task: ``unsolvable`` when relaxed reachability already proves no plan exists."""

    facts: tuple[Atom, ...]
    operators: tuple[Operator, ...]
    init: frozenset[Atom]
    goal: frozenset[Atom]
    use_costs: bool
    unsolvable: bool = False


def _objects_by_type(model: Model) -> dict[str, list[str]]:
    parents = dict(model.types)
    out: dict[str, list[str]] = defaultdict(list)
    for obj, typ in model.objects:
        seen: str | None = typ
        while seen is not None and seen != "object":
            out[seen].append(obj)
            seen = parents.get(seen)
        out["object"].append(obj)
    return out


def _bindings(
    schema: ActionSchema, index: dict[str, set[Atom]], objects: dict[str, list[str]], limit: int
) -> Iterable[dict[str, str]]:
    """Yield the parameter bindings whose positive preconditions are all in ``index``."""
    types = dict(schema.params)
    allowed = {p: set(objects.get(t, ())) for p, t in schema.params}
    # Join the most selective (smallest) precondition relations first.
    pres = sorted(schema.pre, key=lambda at: len(index.get(at[0], ())))
    count = 0

    def extend(i: int, binding: dict[str, str]) -> Iterable[dict[str, str]]:
        nonlocal count
        if i == len(pres):
            free = [p for p in types if p not in binding]
            yield from _free(free, 0, binding)
            return
        atom = pres[i]
        for fact in index.get(atom[0], ()):
            if len(fact) != len(atom):
                continue
            new = dict(binding)
            ok = True
            for x, v in zip(atom[1:], fact[1:]):
                if x.startswith("?"):
                    if new.setdefault(x, v) != v or v not in allowed.get(x, ()):
                        ok = False
                        break
                elif x != v:
                    ok = False
                    break
            if ok:
                yield from extend(i + 1, new)

    def _free(free: list[str], j: int, binding: dict[str, str]) -> Iterable[dict[str, str]]:
        nonlocal count
        if j == len(free):
            count += 1
            if count > limit:
                raise TooLarge(f"{schema.name}: more than {limit} ground actions")
            yield binding
            return
        for obj in sorted(allowed[free[j]]):
            yield from _free(free, j + 1, {**binding, free[j]: obj})

    yield from extend(0, {})


def ground_task(model: Model, state: State, limit: int = 200_000) -> Task:
    """Return the ground task of ``model`` from ``state`` (reachable, relevant, duplicates merged)."""
    objects = _objects_by_type(model)
    reached: set[Atom] = set(state)
    index: dict[str, set[Atom]] = defaultdict(set)
    for at in state:
        index[at[0]].add(at)
    ops: dict[Step, Operator] = {}
    impossible: set[Step] = set()
    changed = True
    # Relaxed reachability: negative preconditions and deletes are ignored,
    # so every operator of a reachable state is found (a superset is fine).
    while changed:
        changed = False
        for schema in model.actions:
            if schema.never:
                continue  # nothing allows it (GroundAction.possible)
            for binding in list(_bindings(schema, index, objects, limit)):
                step = Step(schema.name, tuple(binding[p] for p, _ in schema.params))
                if step in ops or step in impossible:
                    continue
                # The model's own ground semantics, so that the task allows no more than the model.
                ga = model.ground(step)
                if not ga.possible:
                    impossible.add(step)  # needs an atom both true and false
                    continue
                add = ga.add
                ops[step] = Operator(step, ga.pre, ga.neg_pre, add, ga.delete - add, ga.cost)
                for at in add - reached:
                    reached.add(at)
                    index[at[0]].add(at)
                    changed = True
        if len(ops) > limit:
            raise TooLarge(f"more than {limit} ground actions")
    use_costs = model.has_costs
    if not model.goal <= reached:
        return Task((), (), frozenset(), model.goal, use_costs, unsolvable=True)
    return _simplify(list(ops.values()), frozenset(state), model.goal, reached, use_costs)


def _simplify(ops: list[Operator], init: State, goal: frozenset[Atom], reached: set[Atom], use_costs: bool) -> Task:
    changing = {at for op in ops for at in op.add | op.delete}
    # A fact no operator changes is a constant: drop it from conditions
    # (operators whose conditions fail on a constant can never run).
    kept = []
    for op in ops:
        if any(at not in changing and at not in init for at in op.pre):
            continue
        if any(at not in changing and at in init for at in op.neg_pre):
            continue
        kept.append(Operator(op.step, frozenset(at for at in op.pre if at in changing),
                             frozenset(at for at in op.neg_pre if at in changing and at in reached),
                             op.add, op.delete, op.cost))
    # Relevance: a fact matters if it is a goal or a condition of an
    # operator that changes a fact that matters.
    relevant = {at for at in goal if at in changing}
    grew = True
    while grew:
        grew = False
        for op in kept:
            if (op.add | op.delete) & relevant:
                new = (op.pre | op.neg_pre) - relevant
                if new:
                    relevant |= new
                    grew = True
    final: dict[tuple[object, ...], Operator] = {}
    for op in kept:
        # An add of a precondition (or a delete of a negative one) changes nothing.
        add, dele = (op.add & relevant) - op.pre, (op.delete & relevant) - op.neg_pre
        if not add and not dele:
            continue
        slim = Operator(op.step, op.pre, op.neg_pre, add, dele, op.cost)
        # Operators with equal conditions and effects are one transition:
        # keep the cheapest, first by name (drop in the human rovers domain
        # has a free rover argument and would otherwise appear once per rover).
        key = (slim.pre, slim.neg_pre, slim.add, slim.delete)
        best = final.get(key)
        if best is None or (slim.cost, slim.step.text()) < (best.cost, best.step.text()):
            final[key] = slim
    operators = tuple(sorted(final.values(), key=lambda o: o.step.text()))
    facts = tuple(sorted(relevant))
    return Task(facts, operators, frozenset(at for at in init if at in relevant), frozenset(goal & relevant),
                use_costs)


def to_sas(task: Task) -> str:
    """Render ``task`` in the translator's output format (version 3)."""
    var = {at: i for i, at in enumerate(task.facts)}
    out = ["begin_version", "3", "end_version", "begin_metric", "1" if task.use_costs else "0", "end_metric",
           str(len(task.facts))]
    for i, at in enumerate(task.facts):
        text = f"{at[0]}({', '.join(at[1:])})"
        out += ["begin_variable", f"var{i}", "-1", "2", f"Atom {text}", f"NegatedAtom {text}", "end_variable"]
    out.append("0")  # no mutex groups
    out.append("begin_state")
    out += ["0" if at in task.init else "1" for at in task.facts]
    out += ["end_state", "begin_goal", str(len(task.goal))]
    out += [f"{var[at]} 0" for at in sorted(task.goal)]
    out += ["end_goal", str(len(task.operators))]
    for op in task.operators:
        # ground_task() keeps no operator that needs an atom both true and false, so no value is overwritten here.
        assert not op.pre & op.neg_pre, op.step.text()
        cond = {var[at]: 0 for at in op.pre} | {var[at]: 1 for at in op.neg_pre}
        eff = {var[at]: 0 for at in op.add} | {var[at]: 1 for at in op.delete}
        prevail = sorted((v, x) for v, x in cond.items() if v not in eff)
        out += ["begin_operator", " ".join((op.step.action, *op.step.args)), str(len(prevail))]
        out += [f"{v} {x}" for v, x in prevail]
        out.append(str(len(eff)))
        out += [f"0 {v} {cond.get(v, -1)} {x}" for v, x in sorted(eff.items())]
        out += [str(op.cost if task.use_costs else 1), "end_operator"]
    out.append("0")  # no axioms
    return "\n".join(out) + "\n"


def to_pddl(model: Model, state: State) -> tuple[str, str]:
    """Render ``model`` with initial state ``state`` as PDDL (domain, problem) text for the translator."""
    reqs = [":strips", ":typing", *[":negative-preconditions"] * model.uses_negation,
            *[":action-costs"] * model.has_costs]
    types = " ".join(f"{t} - {p or 'object'}" for t, p in model.types if t != "object")
    preds = " ".join(
        "(" + " ".join([name, *(f"?a{i} - {t}" for i, t in enumerate(sig))]) + ")" for name, sig in model.predicates
    )

    def lit(at: Atom) -> str:
        return "(" + " ".join(at) + ")"

    dom = [f"(define (domain {model.domain or 'd'}) (:requirements {' '.join(reqs)})", f"(:types {types})",
           f"(:predicates {preds})"]
    if model.has_costs:
        dom.append("(:functions (total-cost) - number)")
    for a in planner_actions(model):
        pre = [lit(at) for at in sorted(a.pre)] + [f"(not {lit(at)})" for at in sorted(a.neg_pre)]
        eff = [f"(not {lit(at)})" for at in sorted(a.delete)] + [lit(at) for at in sorted(a.add)]
        if model.has_costs:
            eff.append(f"(increase (total-cost) {a.cost})")
        params = " ".join(f"{p} - {t}" for p, t in a.params)
        dom.append(f"(:action {a.name} :parameters ({params}) :precondition (and {' '.join(pre)}) "
                   f":effect (and {' '.join(eff)}))")
    dom.append(")")
    objs = " ".join(f"{o} - {t}" for o, t in model.objects)
    init = [lit(at) for at in sorted(state)] + ["(= (total-cost) 0)"] * model.has_costs
    prob = [f"(define (problem p) (:domain {model.domain or 'd'}) (:objects {objs})", f"(:init {' '.join(init)})",
            f"(:goal (and {' '.join(lit(at) for at in sorted(model.goal))}))"]
    if model.has_costs:
        prob.append("(:metric minimize (total-cost))")
    prob.append(")")
    return "\n".join(dom) + "\n", "\n".join(prob) + "\n"


def applicable(model: Model, state: State, limit: int = 200_000) -> tuple[Step, ...]:
    """Return the ground actions of ``model`` applicable in ``state``, sorted (the study's answer choices)."""
    objects = _objects_by_type(model)
    index: dict[str, set[Atom]] = defaultdict(set)
    for at in state:
        index[at[0]].add(at)
    out = set()
    for schema in model.actions:
        for binding in _bindings(schema, index, objects, limit):
            step = Step(schema.name, tuple(binding[p] for p, _ in schema.params))
            if model.ground(step).applicable(state):
                out.add(step)
    return tuple(sorted(out, key=lambda s: (s.action, s.args)))
