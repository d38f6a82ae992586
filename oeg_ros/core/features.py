"""Features Γ(M), differences Δ and unit changes (docs/semantics.md, "Models and features").

A :class:`Change` is a frozen value: usable in sets, as a cache key, and
round-tripped through the JSON form that travels on ``/explanation``.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from enum import Enum
from typing import Any

from oeg_ros.core.errors import MessageError, ModelError
from oeg_ros.core.model import TIMES, ActionSchema, Atom, Model, atom_text, durative_action, parse_atom


class Kind(str, Enum):
    PRECONDITION = "precondition"
    NEGATIVE_PRECONDITION = "negative_precondition"
    ADD_EFFECT = "add_effect"
    DELETE_EFFECT = "delete_effect"
    INIT = "init"
    GOAL = "goal"
    COST = "cost"


_ACTION_KINDS = {Kind.PRECONDITION, Kind.NEGATIVE_PRECONDITION, Kind.ADD_EFFECT, Kind.DELETE_EFFECT}
_FIELD = {
    Kind.PRECONDITION: "pre",
    Kind.NEGATIVE_PRECONDITION: "neg_pre",
    Kind.ADD_EFFECT: "add",
    Kind.DELETE_EFFECT: "delete",
}


@dataclass(frozen=True)
class Feature:
    """One unit fact about a model; ``value`` is used only by ``cost``.

    ``time`` is the time specifier of a durative action's condition or
    effect ("at start", "over all", "at end"); None for everything else. Two
    features that differ only in it are different features.
    """

    kind: Kind
    action: str | None
    atom: Atom | None
    value: int | None = None
    time: str | None = None

    def atom_str(self) -> str | None:
        return None if self.atom is None else atom_text(self.atom)


@dataclass(frozen=True)
class Change:
    """Add a feature of M^R to M^H, or remove a feature of M^H that M^R lacks."""

    feature: Feature
    change: str  # "add" | "remove"

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "kind": self.feature.kind.value,
            "action": self.feature.action,
            "atom": self.feature.atom_str(),
            "change": self.change,
        }
        if self.feature.kind is Kind.COST:
            out["value"] = self.feature.value
        if self.feature.time is not None:
            out["time"] = self.feature.time
        return out

    @property
    def key(self) -> str:
        """Sorted JSON text: the deterministic tie-breaker of docs/semantics.md."""
        return json.dumps(self.to_json(), sort_keys=True)

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Change:
        if not isinstance(data, Mapping):
            raise MessageError(f"a change must be a JSON object, not {type(data).__name__}: {data!r}")
        try:
            kind = Kind(data["kind"])
            change = data["change"]
            if change not in ("add", "remove"):
                raise ValueError(f"change must be 'add' or 'remove', not {change!r}")
            action = data.get("action")
            atom_s = data.get("atom")
            atom = None if atom_s is None else parse_atom(str(atom_s))
            value = data.get("value")
            if kind in _ACTION_KINDS | {Kind.COST} and not action:
                raise ValueError(f"{kind.value} change needs an action")
            if kind is not Kind.COST and atom is None:
                raise ValueError(f"{kind.value} change needs an atom")
            if kind is Kind.COST and not isinstance(value, int):
                raise ValueError("cost change needs an integer value")
            if kind is Kind.COST and change != "add":
                raise ValueError("a cost change sets a cost ('add'); no change removes one")
            time = data.get("time")
            if time is not None and (kind not in _ACTION_KINDS or time not in TIMES):
                raise ValueError(f"time must be one of {', '.join(TIMES)} on a condition or effect, not {time!r}")
        except (KeyError, ValueError, TypeError, AttributeError) as err:
            raise MessageError(f"malformed change {data!r}: {err}") from None
        feat = Feature(kind, str(action).lower() if action else None, atom, value if kind is Kind.COST else None, time)
        return cls(feat, change)


def gamma(model: Model) -> frozenset[Feature]:
    """Return Γ(M), the set of unit features of ``model``."""
    out: set[Feature] = set()
    kind_of = {attr: kind for kind, attr in _FIELD.items()}
    for a in model.actions:
        if a.timed is not None:
            out.update(Feature(kind_of[f], a.name, at, time=t) for f, t, at in a.timed)
        else:
            for kind, attr in _FIELD.items():
                out.update(Feature(kind, a.name, at) for at in getattr(a, attr))
        if model.has_costs:
            out.add(Feature(Kind.COST, a.name, None, a.cost))
    out.update(Feature(Kind.INIT, None, at) for at in model.init)
    out.update(Feature(Kind.GOAL, None, at) for at in model.goal)
    return frozenset(out)


def delta(robot: Model, human: Model) -> tuple[Change, ...]:
    """Return Δ as changes to apply to M^H, sorted by their JSON text.

    Every action has exactly one cost in every model, so a cost difference
    is one unit per action whose change sets M^R's cost (docs/semantics.md):
    removing the human's cost alone would leave the action with a cost
    neither model gives it.
    """
    gr, gh = gamma(robot), gamma(human)
    changes = [Change(f, "add") for f in gr - gh]
    changes += [Change(f, "remove") for f in gh - gr if f.kind is not Kind.COST]
    return tuple(sorted(changes, key=lambda c: c.key))


def check_vocabulary(model: Model, change: Change) -> None:
    """Raise ModelError unless ``change`` uses only ``model``'s predicates, actions, parameters and objects.

    A change from outside (a message) that names an undeclared predicate
    would make every later planner call on the changed model fail; it is
    refused where it enters instead.
    """
    f = change.feature
    if f.action is not None and f.action not in model.action_map:
        raise ModelError(f"change names unknown action {f.action!r}")
    if f.atom is None:
        return
    arity = model.predicate_arity
    name, args = f.atom[0], f.atom[1:]
    if name not in arity:
        raise ModelError(f"change names undeclared predicate {name!r}")
    if len(args) != arity[name]:
        raise ModelError(f"change uses predicate {name} with {len(args)} arguments; it takes {arity[name]}")
    params = {p for p, _ in model.action_map[f.action].params} if f.action is not None else set()
    unknown = [a for a in args if a not in params and a not in model.object_names]
    if unknown:
        raise ModelError(f"change names unknown {'parameter' if unknown[0].startswith('?') else 'object'} "
                         f"{unknown[0]!r} in {f.atom_str()}")


def apply_changes(model: Model, changes: Iterable[Change]) -> Model:
    """Return ``model`` + changes as a new model; ``model`` is not mutated.

    A cost change sets the action's cost; there is no change that removes a
    cost (every action has one in every model).
    """
    ordered = sorted(changes, key=lambda c: c.change != "remove")
    if not ordered:
        return model
    for ch in ordered:
        check_vocabulary(model, ch)
    actions = {a.name: a for a in model.actions}
    init, goal = set(model.init), set(model.goal)
    has_costs = model.has_costs
    for ch in ordered:
        f, adding = ch.feature, ch.change == "add"
        if f.kind in _ACTION_KINDS or f.kind is Kind.COST:
            if f.action not in actions:
                raise ModelError(f"change names unknown action {f.action!r}")
            a = actions[f.action]
            if f.kind is Kind.COST:
                assert f.value is not None
                if not adding:
                    raise ModelError(f"change {ch.key}: a cost change sets a cost; no change removes one")
                actions[a.name] = replace(a, cost=f.value)
                has_costs = True
                continue
            assert f.atom is not None
            attr = _FIELD[f.kind]
            if (f.time is None) != (a.timed is None):
                what = "durative" if a.timed is not None else "instantaneous"
                raise ModelError(f"change {ch.key} does not fit the {what} action {a.name}")
            if a.timed is not None:
                assert f.time is not None
                part = (attr, f.time, f.atom)
                actions[a.name] = a.with_timed(a.timed | {part} if adding else a.timed - {part})
                continue
            cur: frozenset[Atom] = getattr(a, attr)
            new = cur | {f.atom} if adding else cur - {f.atom}
            actions[a.name] = replace(a, **{attr: new})  # type: ignore[arg-type]
        else:
            assert f.atom is not None
            target = init if f.kind is Kind.INIT else goal
            (target.add if adding else target.discard)(f.atom)
    return replace(
        model,
        actions=tuple(actions[a.name] for a in model.actions),
        init=frozenset(init),
        goal=frozenset(goal),
        has_costs=has_costs,
    )


def is_vacuous(change: Change, robot: Model, human: Model) -> bool:
    """Tell whether a change alters no transition in any model between M^H and M^R.

    A delete effect of an atom that the same action adds in both models is
    undone by that add (deletes first, then adds), so stating it never helps.
    """
    f = change.feature
    if f.kind is not Kind.DELETE_EFFECT or f.action is None:
        return False
    ra: ActionSchema = robot.action_map[f.action]
    ha: ActionSchema = human.action_map[f.action]
    if f.time is not None:
        # Undone by an add at the same time; a start delete undone only at
        # the end still matters to the over-all and at-end conditions.
        assert ra.timed is not None and ha.timed is not None
        return ("add", f.time, f.atom) in ra.timed and ("add", f.time, f.atom) in ha.timed
    return f.atom in ra.add and f.atom in ha.add


def mentions(change: Change, action: str | None) -> bool:
    return action is not None and change.feature.action == action


def check_pair(robot: Model, human: Model) -> tuple[Model, Model]:
    """Check the robot/human pair agrees on objects and action signatures.

    Return both models with the union of predicate declarations and a common
    cost setting, so that any model between them can be written out as PDDL.
    """
    ro, ho = dict(robot.objects), dict(human.objects)
    if ro != ho:
        only_r = sorted(set(ro) - set(ho))
        only_h = sorted(set(ho) - set(ro))
        typed = sorted(o for o in set(ro) & set(ho) if ro[o] != ho[o])
        parts = []
        if only_r:
            parts.append(f"only the robot model has objects {', '.join(only_r)}")
        if only_h:
            parts.append(f"only the human model has objects {', '.join(only_h)}")
        if typed:
            parts.append(f"objects typed differently: {', '.join(typed)}")
        raise ModelError("robot and human models have different objects: " + "; ".join(parts))
    ra = {a.name: a.params for a in robot.actions}
    ha = {a.name: a.params for a in human.actions}
    if set(ra) != set(ha):
        raise ModelError(
            "robot and human models have different actions: "
            f"robot only {sorted(set(ra) - set(ha))}, human only {sorted(set(ha) - set(ra))}"
        )
    for name in sorted(ra):
        if ra[name] != ha[name]:
            raise ModelError(
                f"action {name} has different parameters: robot {_params(ra[name])}, human {_params(ha[name])}"
            )
        r_act, h_act = robot.action_map[name], human.action_map[name]
        if r_act.durative != h_act.durative:
            raise ModelError(f"action {name} is durative in one model and instantaneous in the other")
        if r_act.timed is not None and h_act.timed is not None:
            # Every model between the two must have an exact instantaneous reading.
            try:
                durative_action(name, r_act.params, r_act.timed | h_act.timed)
            except ModelError as err:
                raise ModelError(f"{err} (in the union of the two models, which explanations move between)") from None
    if dict(robot.types) != dict(human.types):
        raise ModelError("robot and human models declare different types")
    preds = dict(robot.predicates)
    for name, sig in human.predicates:
        if name in preds and preds[name] != sig:
            raise ModelError(f"predicate {name} has different arguments in the two models")
        preds.setdefault(name, sig)
    merged = tuple(sorted(preds.items()))
    costs = robot.has_costs or human.has_costs
    return (
        replace(robot, predicates=merged, has_costs=costs),
        replace(human, predicates=merged, has_costs=costs),
    )


def _params(params: tuple[tuple[str, str], ...]) -> str:
    return "(" + " ".join(f"{p} - {t}" for p, t in params) + ")"
