"""Pure STRIPS model: lifted action schemas, ground steps and progression.

Atoms are tuples ``(predicate, arg, ...)``; lifted arguments start with ``?``.
Everything here is frozen and hashable so that models, states and plans can be
cache keys. No planner and no PDDL parser is imported: those live in
:mod:`oeg_ros.planners.pddl_io`.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

from oeg_ros.core.errors import ModelError, PlanError

Atom = tuple[str, ...]
State = frozenset[Atom]


def atom_text(atom: Atom) -> str:
    """Render an atom as PDDL text with single spaces, e.g. ``(at rover0 wp1)``."""
    return "(" + " ".join(atom) + ")"


def parse_atom(text: str) -> Atom:
    """Parse ``(pred a b)`` into an atom tuple; names are lowercased."""
    body = text.strip()
    if not (body.startswith("(") and body.endswith(")")):
        raise ValueError(f"not an atom: {text!r}")
    parts = body[1:-1].split()
    if not parts:
        raise ValueError(f"empty atom: {text!r}")
    return tuple(p.lower() for p in parts)


AT_START, OVER_ALL, AT_END = "at start", "over all", "at end"
TIMES = (AT_START, OVER_ALL, AT_END)
# (field, time, atom): one condition or effect of a durative action, field
# being pre / neg_pre / add / delete as in ActionSchema.
TimedPart = tuple[str, str, Atom]
_TIMED_FIELDS = {"pre": TIMES, "neg_pre": TIMES, "add": (AT_START, AT_END), "delete": (AT_START, AT_END)}


@dataclass(frozen=True)
class ActionSchema:
    """A lifted action: parameter names carry their ``?`` prefix.

    A durative action (``timed`` is not None) keeps its conditions and
    effects by time specifier in ``timed``; ``pre``/``neg_pre``/``add``/
    ``delete`` are then its instantaneous reading (docs/semantics.md, "Temporal
    domains"), which is all that planning and progression ever look at.
    ``never``: an over-all or at-end condition contradicts the action's own
    start effects, so it is applicable nowhere.
    """

    name: str
    params: tuple[tuple[str, str], ...]  # (?name, type)
    pre: frozenset[Atom] = frozenset()
    neg_pre: frozenset[Atom] = frozenset()
    add: frozenset[Atom] = frozenset()
    delete: frozenset[Atom] = frozenset()
    cost: int = 1
    timed: frozenset[TimedPart] | None = None
    never: bool = False

    @property
    def signature(self) -> tuple[str, tuple[str, ...]]:
        return self.name, tuple(t for _, t in self.params)

    @property
    def durative(self) -> bool:
        return self.timed is not None

    def part(self, field_: str, time: str) -> frozenset[Atom]:
        assert self.timed is not None
        return frozenset(at for f, t, at in self.timed if f == field_ and t == time)

    def with_timed(self, timed: Iterable[TimedPart]) -> ActionSchema:
        """Return this durative action with other timed parts, its instantaneous reading recomputed."""
        return durative_action(self.name, self.params, timed, self.cost)


def durative_action(
    name: str, params: tuple[tuple[str, str], ...], timed: Iterable[TimedPart], cost: int = 1
) -> ActionSchema:
    """Read a durative action as one instantaneous action in two phases (docs/semantics.md).

    Its at-start conditions hold in s; its at-start effects give s_mid; its
    over-all and at-end conditions hold in s_mid; its at-end effects give
    the next state. Written as one STRIPS action with the atoms as lifted
    terms, which is exact unless two different atoms of one predicate could
    name the same ground atom: such actions are rejected (ModelError).
    """
    parts = frozenset(timed)
    for f, t, _ in parts:
        if t not in _TIMED_FIELDS.get(f, ()):
            raise ModelError(f"durative action {name}: no {f} at {t!r}")
    a = ActionSchema(name, params, timed=parts)
    pre_s, pre_a, pre_e = (a.part("pre", t) for t in TIMES)
    neg_s, neg_a, neg_e = (a.part("neg_pre", t) for t in TIMES)
    add_s, add_e = a.part("add", AT_START), a.part("add", AT_END)
    del_s, del_e = a.part("delete", AT_START), a.part("delete", AT_END)
    later_pre, later_neg = pre_a | pre_e, neg_a | neg_e
    _check_coincidence(name, later_pre | later_neg, add_s | del_s)
    _check_coincidence(name, add_s, del_e)
    gone = del_s - add_s  # false in s_mid whatever s was
    never = bool(later_pre & gone) or bool(later_neg & add_s)
    return ActionSchema(
        name,
        params,
        pre=pre_s | (later_pre - add_s),
        neg_pre=neg_s | (later_neg - gone),
        # Atoms set at start and not undone at end, plus the end effects:
        # with deletes applied first, this is s_mid's update followed by the end's.
        add=(add_s - del_e) | add_e,
        delete=del_s | del_e,
        cost=cost,
        timed=parts,
        never=never,
    )


def _check_coincidence(name: str, first: frozenset[Atom], second: frozenset[Atom]) -> None:
    for x in first:
        for y in second:
            if x != y and _may_coincide(x, y):
                raise ModelError(
                    f"durative action {name}: {atom_text(x)} and {atom_text(y)} may name the same fact "
                    "for some arguments; such actions are not supported"
                )


def _may_coincide(x: Atom, y: Atom) -> bool:
    if x[0] != y[0] or len(x) != len(y):
        return False
    return all(a == b or a.startswith("?") or b.startswith("?") for a, b in zip(x[1:], y[1:]))


@dataclass(frozen=True)
class Step:
    """One ground action of a plan, as the robot executes it."""

    action: str
    args: tuple[str, ...]

    def text(self) -> str:
        return atom_text((self.action, *self.args))

    def to_json(self, index: int) -> dict[str, object]:
        return {"index": index, "action": self.action, "args": list(self.args)}


@dataclass(frozen=True)
class GroundAction:
    """One action with its arguments bound: the ground semantics every planner encoding must keep.

    Validation, progression and the SAS+ grounder all read actions through
    this class (:meth:`Model.ground`), and the lifted writers through
    :func:`planner_actions`, so that no encoding allows more than the model.
    """

    pre: frozenset[Atom]
    neg_pre: frozenset[Atom]
    add: frozenset[Atom]
    delete: frozenset[Atom]
    cost: int

    never: bool = False

    @property
    def possible(self) -> bool:
        """Tell whether some state allows this action: not ``never``, and no atom needed both true and false."""
        return not self.never and not (self.pre & self.neg_pre)

    def applicable(self, state: State) -> bool:
        return self.possible and self.pre <= state and not (self.neg_pre & state)

    def apply(self, state: State) -> State:
        # PDDL semantics: deletes first, then adds.
        return (state - self.delete) | self.add


@dataclass(frozen=True)
class Model:
    """A planning model M = (F, A, I, G): one domain plus one problem."""

    domain: str
    problem: str
    types: tuple[tuple[str, str | None], ...]
    predicates: tuple[tuple[str, tuple[str, ...]], ...]  # name, argument types
    objects: tuple[tuple[str, str], ...]
    actions: tuple[ActionSchema, ...]
    init: State
    goal: frozenset[Atom]
    has_costs: bool = False
    source: str = field(default="", compare=False)
    # (predicate, template) from the comments the domain writes beside its predicates (core/lexicon.py)
    comments: tuple[tuple[str, str], ...] = field(default=(), compare=False)

    @cached_property
    def action_map(self) -> dict[str, ActionSchema]:
        return {a.name: a for a in self.actions}

    @cached_property
    def predicate_arity(self) -> dict[str, int]:
        return {name: len(sig) for name, sig in self.predicates}

    @cached_property
    def object_names(self) -> frozenset[str]:
        return frozenset(o for o, _ in self.objects)

    @cached_property
    def uses_negation(self) -> bool:
        """Tell whether some action needs a ``(not p)``, in its instantaneous reading or at any time.

        Then a larger state can be dearer, and no bound crosses states
        (:mod:`oeg_ros.core.bounds`).
        """
        return any(a.neg_pre or (a.timed is not None and any(f == "neg_pre" for f, _, _ in a.timed))
                   for a in self.actions)

    def action(self, name: str) -> ActionSchema:
        try:
            return self.action_map[name]
        except KeyError:
            raise PlanError(f"unknown action {name!r}") from None

    def ground(self, step: Step) -> GroundAction:
        return _ground(self, step)

    def with_init(self, state: Iterable[Atom]) -> Model:
        return replace(self, init=frozenset(state))


def _ground(model: Model, step: Step) -> GroundAction:
    schema = model.action(step.action)
    if len(schema.params) != len(step.args):
        raise PlanError(
            f"{step.text()}: {step.action} takes {len(schema.params)} arguments, got {len(step.args)}"
        )
    binding = {p: a for (p, _), a in zip(schema.params, step.args)}

    def sub(atoms: frozenset[Atom]) -> frozenset[Atom]:
        return frozenset((at[0], *(binding.get(x, x) for x in at[1:])) for at in atoms)

    return GroundAction(
        sub(schema.pre), sub(schema.neg_pre), sub(schema.add), sub(schema.delete), schema.cost, schema.never
    )


def planner_actions(model: Model) -> tuple[ActionSchema, ...]:
    """Return the action schemas as a lifted planner encoding (PDDL, unified-planning) must state them.

    A ``never`` action is left out (nothing allows it), and an atom that an
    action deletes and adds is written as added only (deletes first, then
    adds), so that a planner's own grounding gives exactly the
    :class:`GroundAction` of every binding: a binding that needs p and
    (not p) is inapplicable in PDDL as here.
    """
    return tuple(replace(a, delete=a.delete - a.add) for a in model.actions if not a.never)


def forced_states(model: Model, plan: Sequence[Step]) -> list[State]:
    """Return s_0..s_n: the plan's effects in ``model`` applied without checking preconditions.

    The human has *seen* the prefix happen, so its preconditions are not
    checked (docs/semantics.md, "prefix forced").
    """
    states = [model.init]
    for step in plan:
        states.append(model.ground(step).apply(states[-1]))
    return states


@dataclass(frozen=True)
class Validation:
    """Outcome of simulating a plan: valid iff ``failed_step`` is None and the goal holds."""

    cost: int
    failed_step: int | None
    missing: frozenset[Atom]
    goal_reached: bool

    @property
    def valid(self) -> bool:
        return self.failed_step is None and self.goal_reached


def validate(model: Model, plan: Sequence[Step], start: State | None = None) -> Validation:
    """Simulate ``plan`` in ``model`` from ``start`` (default I) with preconditions checked."""
    state = model.init if start is None else start
    cost = 0
    for i, step in enumerate(plan):
        ga = model.ground(step)
        if not ga.applicable(state):
            return Validation(cost, i, (ga.pre - state) | (ga.neg_pre & state), False)
        state = ga.apply(state)
        cost += ga.cost
    return Validation(cost, None, frozenset(), model.goal <= state)


def check_steps(model: Model, plan: Sequence[Step]) -> None:
    """Raise PlanError unless every step names a known action, arity and objects."""
    typ_of = dict(model.objects)
    objects = set(typ_of)
    for i, step in enumerate(plan):
        try:
            schema = model.action(step.action)
        except PlanError as err:
            raise err.with_context(f"plan step {i}") from None
        if len(schema.params) != len(step.args):
            raise PlanError(
                f"plan step {i} {step.text()}: {step.action} takes {len(schema.params)} arguments"
            )
        unknown = [a for a in step.args if a not in objects]
        if unknown:
            raise PlanError(f"plan step {i} {step.text()}: unknown object(s) {', '.join(unknown)}")
        for (param, typ), arg in zip(schema.params, step.args):
            if not is_subtype(model, typ_of[arg], typ):
                raise PlanError(f"plan step {i} {step.text()}: {arg} is a {typ_of[arg]}, {param} must be a {typ}")


def objects_of_type(model: Model, typ: str) -> tuple[str, ...]:
    """Return the objects of ``model`` whose type is ``typ`` or a subtype of it, in declaration order."""
    return tuple(o for o, t in model.objects if is_subtype(model, t, typ))


def is_subtype(model: Model, sub: str, sup: str) -> bool:
    """Tell whether type ``sub`` is ``sup`` or below it in the model's type hierarchy (everything is an object)."""
    parents = dict(model.types)
    seen: str | None = sub
    while seen is not None:
        if seen == sup:
            return True
        seen = parents.get(seen)
    return sup == "object"


def parse_plan(text: str, source: str = "<plan>") -> tuple[Step, ...]:
    """Parse the IPC plan format: one ``(action arg ...)`` per line, ``;`` comments."""
    steps = []
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.split(";", 1)[0].strip()
        if not line:
            continue
        # Some planners prefix "0: " time stamps or suffix "[1]" durations.
        if ":" in line and line.split(":", 1)[0].replace(".", "").strip().isdigit():
            line = line.split(":", 1)[1].strip()
        if "[" in line:
            line = line.split("[", 1)[0].strip()
        try:
            atom = parse_atom(line)
        except ValueError:
            msg = f"line {lineno}: expected '(action arg ...)', got {raw.strip()!r}"
            raise PlanError(msg, context=source) from None
        steps.append(Step(atom[0], atom[1:]))
    return tuple(steps)


def read_plan(path: str) -> tuple[Step, ...]:
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except OSError as err:
        raise PlanError(f"cannot read plan file: {err.strerror}", context=path) from None
    except UnicodeDecodeError as err:
        raise PlanError(f"plan file is not UTF-8 text (byte {err.start})", context=path) from None
    return parse_plan(text, path)


def repair(model: Model, plan: Sequence[Step], start: State, limit: int = 2000) -> tuple[Step, ...] | None:
    """Return ``plan`` made valid in ``model`` by regrounding steps without changing any state, or None.

    A step that fails in ``model`` may be replaced by another grounding of
    the same action whose ground effects are the same and which is
    applicable: the states (and the cost) stay exactly those of ``plan``.
    This turns a plan found for a more permissive model (e.g. a drop with
    an arbitrary rover, when the human thinks drop needs no rover) into an
    upper bound for a stricter one, with no planner call.
    """
    import itertools

    state = start
    out: list[Step] = []
    objects_of: dict[str, list[str]] = {}
    for step in plan:
        ga = model.ground(step)
        if not ga.applicable(state):
            schema = model.action(step.action)
            fixed = {x for at in schema.add | schema.delete for x in at[1:] if x.startswith("?")}
            free = [j for j, (p, _) in enumerate(schema.params) if p not in fixed]
            if not free:
                return None
            domains = []
            for j in free:
                typ = schema.params[j][1]
                if typ not in objects_of:
                    objects_of[typ] = [o for o, t in model.objects if is_subtype(model, t, typ)]
                domains.append(objects_of[typ])
            found = None
            for n, combo in enumerate(itertools.product(*domains)):
                if n >= limit:
                    return None
                args = list(step.args)
                for j, obj in zip(free, combo):
                    args[j] = obj
                cand = Step(step.action, tuple(args))
                cga = model.ground(cand)
                if cga.applicable(state) and cga.add == ga.add and cga.delete == ga.delete:
                    found = (cand, cga)
                    break
            if found is None:
                return None
            step, ga = found
        out.append(step)
        state = ga.apply(state)
    return tuple(out) if model.goal <= state else None
