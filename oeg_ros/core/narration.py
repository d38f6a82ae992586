"""Plain-English sentences for sub-explanations.

A generic template works for any domain. A YAML phrase file can make it
read naturally::

    actions:
      take_image: "take the image of {?o} with {?i}"
    predicates:
      calibrated: "{0} is calibrated for {1}"

Action phrases name the action's own parameters (``{?o}``); predicate
phrases take the atom's arguments by position (``{0}``). Arguments of the
action the explanation precedes are bound to the objects it is executed
with; others read as "a <type>".
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from oeg_ros.core.errors import ModelError
from oeg_ros.core.features import Change, Kind
from oeg_ros.core.model import AT_END, AT_START, OVER_ALL, Atom, Model, Step

_SLOT = re.compile(r"\{(\?[\w-]+|\d+)\}")


@dataclass(frozen=True)
class Phrases:
    actions: Mapping[str, str] = field(default_factory=dict)
    predicates: Mapping[str, str] = field(default_factory=dict)

    @classmethod
    def load(cls, path: str | os.PathLike[str] | None) -> Phrases:
        """Read a phrase file; ``None`` or an empty path gives the generic templates."""
        if not path:
            return cls()
        import yaml

        p = Path(path)
        try:
            data = yaml.safe_load(p.read_text()) or {}
        except OSError as err:
            raise ModelError(f"cannot read phrase file: {err.strerror}", context=str(p)) from None
        except yaml.YAMLError as err:
            raise ModelError(f"phrase file is not valid YAML: {err}", context=str(p)) from None
        if not isinstance(data, dict):
            raise ModelError("phrase file must map 'actions' and 'predicates' to phrases", context=str(p))
        acts, preds = data.get("actions") or {}, data.get("predicates") or {}
        if not isinstance(acts, dict) or not isinstance(preds, dict):
            raise ModelError("'actions' and 'predicates' must be mappings", context=str(p))
        return cls(
            {str(k).lower(): str(v) for k, v in acts.items()},
            {str(k).lower(): str(v) for k, v in preds.items()},
        )


class Narrator:
    """Turn changes into a sentence said just before a given plan step."""

    def __init__(self, model: Model, phrases: Phrases | None = None) -> None:
        self.model = model
        self.phrases = phrases or Phrases()

    def sentence(self, changes: Sequence[Change], step: Step | None) -> str:
        """Return one sentence: the step it precedes, then each change bound to that step.

        Conditions are said before effects ("I can only ... when ...; after
        I ..., ..."), which reads as cause and consequence; the set itself is
        unchanged.
        """
        if step is None:
            lead = "Before I report that I am done"
        else:
            lead = f"Before I {self.action_phrase(step)}"
        ordered = sorted(changes, key=lambda c: (_ORDER[c.feature.kind], c.key))
        clauses = [self.clause(c, step) for c in ordered]
        return f"{lead}: " + "; ".join(clauses) + "."

    def action_phrase(self, step: Step) -> str:
        schema = self.model.action(step.action)
        binding = {p: a for (p, _), a in zip(schema.params, step.args)}
        template = self.phrases.actions.get(step.action)
        if template is None:
            return f"{step.action.replace('_', ' ')} ({', '.join(step.args)})" if step.args else step.action
        return _SLOT.sub(lambda m: binding.get(m.group(1), m.group(1)), template)

    def action_ref(self, action: str, step: Step | None, atom: Atom | None = None) -> str:
        """Name another action than the step's: its phrase, binding only the objects the atom is about."""
        template = self.phrases.actions.get(action)
        if template is None:
            return action.replace("_", " ")
        schema = self.model.action(action)
        about = set(atom[1:]) if atom else set()
        binding = {p: a for p, a in self._binding(action, step).items() if p in about}
        types = dict(schema.params)
        return _SLOT.sub(lambda m: binding.get(m.group(1), _a(types.get(m.group(1), "thing"))), template)

    def _binding(self, action: str, step: Step | None) -> dict[str, str]:
        schema = self.model.action(action)
        if step is None:
            return {}
        if step.action == action:
            return {p: a for (p, _), a in zip(schema.params, step.args)}
        # Another action's parameter reads as the step's object of the same
        # type when there is exactly one ("calibrated(camera0, rover0)").
        own = self.model.action(step.action).params
        by_type: dict[str, set[str]] = {}
        for (_, t), a in zip(own, step.args):
            by_type.setdefault(t, set()).add(a)
        return {p: next(iter(by_type[t])) for p, t in schema.params if len(by_type.get(t, ())) == 1}

    def _bind(self, atom: Atom, action: str | None, step: Step | None) -> list[str]:
        if action is None:
            return list(atom[1:])
        types = dict(self.model.action(action).params)
        binding = self._binding(action, step)
        return [binding.get(x, _a(types.get(x, "thing")) if x.startswith("?") else x) for x in atom[1:]]

    def statement(self, atom: Atom, action: str | None, step: Step | None) -> str:
        args = self._bind(atom, action, step)
        template = self.phrases.predicates.get(atom[0])
        if template is None:
            return f"{atom[0].replace('_', ' ')}({', '.join(args)})" if args else atom[0].replace("_", " ")

        def fill(m: re.Match[str]) -> str:
            slot = m.group(1)
            return args[int(slot)] if slot.isdigit() and int(slot) < len(args) else m.group(0)

        return _SLOT.sub(fill, template)

    def clause(self, change: Change, step: Step | None) -> str:
        f, adding = change.feature, change.change == "add"
        own = step is not None and f.action == step.action
        act = "do this" if own else self.action_ref(f.action or "", step, f.atom)
        if f.kind is Kind.COST:
            return f"to {act} costs {f.value}" if adding else f"to {act} does not cost {f.value}"
        assert f.atom is not None
        stmt = self.statement(f.atom, f.action, step)
        # A durative action's condition says when it must hold: at the start
        # ("when"), throughout ("while"), or for the action to end.
        when = "while" if f.time == OVER_ALL else "when"
        can = f"complete {'this' if own else act}" if f.time == AT_END else act
        if f.kind is Kind.PRECONDITION:
            not_stmt = f"it is not true that {stmt}"
            return f"I can only {can} {when} {stmt}" if adding else f"I can {can} even {when} {not_stmt}"
        if f.kind is Kind.NEGATIVE_PRECONDITION:
            not_stmt = f"it is not true that {stmt}"
            return f"I can only {can} {when} {not_stmt}" if adding else f"I can {can} even {when} {stmt}"
        if f.time == AT_START:
            done = "as soon as I start this" if own else f"as soon as I start to {act}"
        else:
            done = "after this" if own else f"after I {act}"
        if f.kind is Kind.ADD_EFFECT:
            return f"{done}, {stmt}" if adding else f"{done}, it is not necessarily true that {stmt}"
        if f.kind is Kind.DELETE_EFFECT:
            return f"{done}, it is no longer true that {stmt}" if adding else f"{done}, it is still true that {stmt}"
        if f.kind is Kind.INIT:
            return f"at the start, {stmt}" if adding else f"at the start, it was not true that {stmt}"
        return f"the mission also requires that {stmt}" if adding else f"the mission does not require that {stmt}"


_ORDER = {
    Kind.GOAL: 0,
    Kind.INIT: 1,
    Kind.PRECONDITION: 2,
    Kind.NEGATIVE_PRECONDITION: 3,
    Kind.ADD_EFFECT: 4,
    Kind.DELETE_EFFECT: 5,
    Kind.COST: 6,
}


def _a(noun: str) -> str:
    return ("an " if noun[:1] in "aeiou" else "a ") + noun
