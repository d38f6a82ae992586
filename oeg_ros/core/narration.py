"""Plain-English sentences for sub-explanations, for any domain.

The generic narrator needs no phrase file: it words action and predicate
names ("at-robby" reads "at robby"), names the step it precedes with its
objects ("Before I move from rooma to roomb": parameters named after a
preposition keep it), and reads every lifted parameter as a noun taken from
the domain: the parameter's type, else (untyped domains) the static unary
precondition that types it (``(gripper ?g)``: "a gripper"), else its own
name. A parameter of another action than the step's is bound to an object
when that is unambiguous -- every step of that action in the robot's plan
uses the same object there, or (typed domains) the step has exactly one
object of that type -- and otherwise reads "a gripper", then "the gripper".

A YAML phrase file overrides the wording per action and per predicate::

    actions:
      take_image: "take the image of {?o} with {?i}"
    predicates:
      calibrated: "{0} is calibrated for {1}"

Action phrases complete "Before I ..." and name the action's own parameters
(``{?o}``); predicate phrases are statements that take the atom's arguments
by position (``{0}``). Unbound slots read as "a <noun>".
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

from oeg_ros.core.errors import ModelError
from oeg_ros.core.features import Change, Kind
from oeg_ros.core.model import AT_END, AT_START, OVER_ALL, Atom, Model, Step

_SLOT = re.compile(r"\{(\?[\w-]+|\d+)\}")
_ORDINAL = {1: "other", 2: "third", 3: "further"}
_DIRECTION = {"new": "to", "prev": "from", "previous": "from", "old": "from"}  # names of a move's two ends
_PREPOSITIONS = frozenset({"from", "to", "into", "onto", "on", "in", "at", "with", "via", "off", "through", "toward"})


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
            data = yaml.safe_load(p.read_text(encoding="utf-8")) or {}
        except OSError as err:
            raise ModelError(f"cannot read phrase file: {err.strerror}", context=str(p)) from None
        except UnicodeDecodeError as err:
            raise ModelError(f"phrase file is not UTF-8 text (byte {err.start})", context=str(p)) from None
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


def words(name: str) -> str:
    """Return a PDDL name as words: ``at-robby`` -> ``at robby``."""
    return " ".join(t for t in re.split(r"[-_\s]+", name.lstrip("?")) if t)


def _a(noun: str) -> str:
    if noun.startswith("other "):
        return "an" + noun
    return ("an " if noun[:1] in "aeiou" else "a ") + noun


def _listing(items: Sequence[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _preposition(param: str) -> str | None:
    """Return the preposition a parameter is named after (``?loc-from``: "from"; ``?d_new``: "to"), if any."""
    tokens = words(param).split()
    found = [_DIRECTION.get(t, t) for t in tokens if t in _PREPOSITIONS or t in _DIRECTION]
    return found[-1] if found else None


def _verb(action: str, placed: Sequence[str]) -> str:
    """Return the action's words, less a final preposition that a parameter says ("turn to" + "to d1")."""
    parts = words(action).split()
    if len(parts) > 1 and parts[-1] in _PREPOSITIONS and any(p.split()[0] == parts[-1] for p in placed):
        parts = parts[:-1]
    return " ".join(parts)


class Narrator:
    """Turn changes into a sentence said just before a given plan step."""

    def __init__(self, model: Model, phrases: Phrases | None = None) -> None:
        self.model = model
        self.phrases = phrases or Phrases()

    # -- what the domain says about its parameters ---------------------------------
    @cached_property
    def _static_unary(self) -> frozenset[str]:
        changed = {at[0] for a in self.model.actions for at in a.add | a.delete}
        return frozenset(p for p, sig in self.model.predicates if len(sig) == 1 and p not in changed)

    @cached_property
    def _nouns(self) -> dict[tuple[str, str], str]:
        """(action, ?param) -> the noun it reads as; unique within the action."""
        out: dict[tuple[str, str], str] = {}
        for a in self.model.actions:
            for param, typ in a.params:
                out[(a.name, param)] = self._noun(a.name, param, typ)
            seen: dict[str, list[str]] = {}
            for param, _ in a.params:
                seen.setdefault(out[(a.name, param)], []).append(param)
            for noun, params in seen.items():
                # Two locations of one action: "a location" and "another location".
                for i, param in enumerate(params[1:], 1):
                    out[(a.name, param)] = f"{_ORDINAL[min(i, 3)]} {noun}"
        return out

    def _noun(self, action: str, param: str, typ: str) -> str:
        if typ and typ != "object":
            return words(typ)
        typing = sorted(at[0] for at in self.model.action(action).pre
                        if len(at) == 2 and at[1] == param and at[0] in self._static_unary)
        if typing:
            return words(typing[0])
        name = " ".join(t for t in words(param).split() if t not in _PREPOSITIONS) or words(param)
        return name if len(name) >= 3 else f"thing {name}"

    def noun(self, action: str, param: str) -> str:
        return self._nouns.get((action, param), words(param))

    # -- sentences -----------------------------------------------------------------
    def sentence(self, changes: Sequence[Change], step: Step | None, plan: Sequence[Step] = ()) -> str:
        """Return one sentence: the step it precedes, then each change bound to that step.

        ``plan`` is the robot's whole plan (prefix included): parameters of
        other actions are bound to the objects its steps of that action use,
        where they all agree. Conditions are said before effects ("I can
        only ... when ...; after I ..., ..."), which reads as cause and
        consequence; the set itself is unchanged.
        """
        if step is None:
            lead = "Before I report that I am done"
        else:
            lead = f"Before I {self.action_phrase(step)}"
        ordered = sorted(changes, key=lambda c: (_ORDER[c.feature.kind], c.key))
        clauses = [self.clause(c, step, plan) for c in ordered]
        return f"{lead}: " + "; ".join(clauses) + "."

    def action_phrase(self, step: Step) -> str:
        """Name a ground step in words: its phrase, or "move from rooma to roomb"."""
        schema = self.model.action(step.action)
        binding = {p: a for (p, _), a in zip(schema.params, step.args)}
        template = self.phrases.actions.get(step.action)
        if template is not None:
            return _SLOT.sub(lambda m: binding.get(m.group(1), m.group(1)), template)
        direct, placed = [], []
        for param, _ in schema.params:
            prep = _preposition(param)
            (placed.append(f"{prep} {binding[param]}") if prep else direct.append(binding[param]))
        return " ".join([_verb(step.action, placed), *([_listing(direct)] if direct else []), *placed])

    def action_ref(self, action: str, step: Step | None, atom: Atom | None = None, plan: Sequence[Step] = ()) -> str:
        """Name another action than the step's, with the objects (or nouns) the atom is about."""
        schema = self.model.action(action)
        binding = self._binding(action, step, plan)
        about = [p for p, _ in schema.params if atom and p in atom[1:]]

        def np(param: str) -> str:
            return binding.get(param) or _a(self.noun(action, param))

        template = self.phrases.actions.get(action)
        if template is not None:
            keep = {p: binding[p] for p in about if p in binding}
            return _SLOT.sub(lambda m: keep.get(m.group(1)) or _a(self.noun(action, m.group(1))), template)
        if not about:
            return words(action)
        direct = [np(p) for p in about if not _preposition(p)]
        placed = [f"{_preposition(p)} {np(p)}" for p in about if _preposition(p)]
        return " ".join([_verb(action, placed), *([f"with {_listing(direct)}"] if direct else []), *placed])

    def _binding(self, action: str, step: Step | None, plan: Sequence[Step] = ()) -> dict[str, str]:
        schema = self.model.action(action)
        if step is not None and step.action == action:
            return {p: a for (p, _), a in zip(schema.params, step.args)}
        out: dict[str, str] = {}
        uses = [s for s in plan if s.action == action and len(s.args) == len(schema.params)]
        for j, (param, _) in enumerate(schema.params):
            objs = {s.args[j] for s in uses}
            if len(objs) == 1:
                out[param] = next(iter(objs))
        if step is None or uses:
            return out
        # The plan never runs the action: a typed parameter reads as the step's
        # object of its type when there is exactly one ("calibrated(camera0, rover0)").
        by_type: dict[str, set[str]] = {}
        for (_, t), a in zip(self.model.action(step.action).params, step.args):
            by_type.setdefault(t, set()).add(a)
        for p, t in schema.params:
            if t != "object" and len(by_type.get(t, ())) == 1:
                out[p] = next(iter(by_type[t]))
        return out

    def _bind(self, atom: Atom, action: str | None, step: Step | None, plan: Sequence[Step]) -> list[str]:
        if action is None:
            return list(atom[1:])
        binding = self._binding(action, step, plan)
        return [binding.get(x) or f"the {self.noun(action, x)}" if x.startswith("?") else x for x in atom[1:]]

    def statement(self, atom: Atom, action: str | None, step: Step | None, plan: Sequence[Step] = ()) -> str:
        """Say that ``atom`` holds: its phrase, else "left is free", "rooma is a room", "at(r, w)"."""
        args = self._bind(atom, action, step, plan)
        template = self.phrases.predicates.get(atom[0])
        pred = words(atom[0])
        if template is None:
            if not args:
                return f"{pred} holds"
            if len(args) == 1:
                if atom[0] in self._static_unary:
                    return f"{args[0]} is {_a(pred)}"
                # "holding ?x" is what the robot is doing: "I am holding b" (first person, as the lead).
                return f"I am {pred} {args[0]}" if pred.endswith("ing") and " " not in pred else f"{args[0]} is {pred}"
            return f"{pred}({', '.join(args)})"

        def fill(m: re.Match[str]) -> str:
            slot = m.group(1)
            return args[int(slot)] if slot.isdigit() and int(slot) < len(args) else m.group(0)

        return _SLOT.sub(fill, template)

    def clause(self, change: Change, step: Step | None, plan: Sequence[Step] = ()) -> str:
        f, adding = change.feature, change.change == "add"
        own = step is not None and f.action == step.action
        act = "do this" if own or f.action is None else self.action_ref(f.action, step, f.atom, plan)
        if f.kind is Kind.COST:
            return f"to {act} costs {f.value}" if adding else f"to {act} does not cost {f.value}"
        assert f.atom is not None
        stmt = self.statement(f.atom, f.action, step, plan)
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
