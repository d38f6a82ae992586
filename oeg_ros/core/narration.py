"""Plain-English sentences for sub-explanations, for any domain.

Each action and predicate is worded by the lexicon :mod:`oeg_ros.core.lexicon`
infers from the domain ("drive {?t} from {?from} to {?to} with {?d}", "{0}
is driving {1}"); a YAML phrase file overrides any entry::

    actions:
      take_image: "take the image of {?o} with {?i}"
    predicates:
      calibrated: "{0} is calibrated for {1}"

Action phrases complete "Before I ..." and name the action's own parameters
(``{?o}``); predicate phrases are present-tense statements that take the
atom's arguments by position (``{0}``). A statement is turned into the form
a change needs by :func:`oeg_ros.core.grammar.transform` ("is no longer",
"was not", "must be"), so a phrase file's wording gets those too.

A sentence leads with the step it precedes, then one short sentence per
action the changes are about: "Before I drive truck1 from s0 to s1 with
driver1: I can only drive truck1 when driver1 is driving truck1." A
parameter of another action than the step's is bound to an object when that
is unambiguous -- every step of that action in the robot's plan uses the
same object there, or (typed domains) the step has exactly one object of
that type -- and otherwise reads "a camera", then "the camera".
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from oeg_ros.core.errors import ModelError
from oeg_ros.core.features import Change, Feature, Kind
from oeg_ros.core.grammar import PREPOSITIONS, Form, article, gerund, listing, tokens, transform
from oeg_ros.core.lexicon import Lexicon, infer
from oeg_ros.core.model import AT_END, AT_START, OVER_ALL, Atom, Model, Step

_Said = Callable[[Mapping[Kind, "Form | None"]], str]
_PARTICLES = frozenset({"up", "down", "off", "out", "away", "back", "over", "on"})  # "put down {?x}": the verb's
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
    """Return a PDDL name as words: ``at-robby`` -> ``at robby``, ``handempty`` -> ``hand empty``."""
    return " ".join(tokens(name))


def _segments(template: str) -> list[tuple[str, list[str]]]:
    """Split an action template into its lead words and (preposition, slots) parts.

    ``calibrate {?i} on {?t} at {?w}`` -> [("calibrate", ["?i"]), ("on", ["?t"]), ("at", ["?w"])]: the
    first part is the verb with its direct object (if any), each later one names a role.
    """
    out: list[tuple[str, list[str]]] = [("", [])]
    ws = template.split()
    for i, w in enumerate(ws):
        m = _SLOT.fullmatch(w)
        if m:
            out[-1][1].append(m.group(1))
        elif w == "and" and out[-1][1] and i + 1 < len(ws) and _SLOT.fullmatch(ws[i + 1]):
            continue
        elif (w in PREPOSITIONS and i + 1 < len(ws) and _SLOT.fullmatch(ws[i + 1]) and (out[0][0] or out[0][1])
              and not (i == 1 and w in _PARTICLES)):
            out.append((w, []))  # a role: "from {?y}"; a preposition without a slot is the verb's ("go up")
        else:
            lead, slots = out[-1]
            out[-1] = ((lead + " " + w).strip(), slots)
    return out


class Narrator:
    """Turn changes into the words said just before a given plan step."""

    def __init__(self, model: Model, phrases: Phrases | None = None, lexicon: Lexicon | None = None) -> None:
        self.model = model
        self.phrases = phrases or Phrases()
        self.lexicon = lexicon or infer(model)
        self.actions = {**self.lexicon.actions, **self.phrases.actions}
        self.predicates = {**self.lexicon.predicates, **self.phrases.predicates}

    def noun(self, action: str, param: str) -> str:
        return self.lexicon.nouns.get((action, param)) or words(param)

    # -- naming actions ------------------------------------------------------------
    def action_phrase(self, step: Step) -> str:
        """Name a ground step in words: "drive truck1 from s0 to s1 with driver1".

        A step the model does not know (a foreign executor's plan) reads as its name and objects in words.
        """
        schema = self.model.action_map.get(step.action)
        if schema is None or len(schema.params) != len(step.args):
            return " ".join([words(step.action), *step.args])
        binding = {p: a for (p, _), a in zip(schema.params, step.args)}
        template = self.actions.get(step.action) or words(step.action)
        return _SLOT.sub(lambda m: binding.get(m.group(1)) or article(self.noun(step.action, m.group(1))), template)

    def action_ref(self, action: str, step: Step | None, atoms: Sequence[Atom] = (), plan: Sequence[Step] = ()) -> str:
        """Name another action than the step's with the objects (or nouns) the atoms are about.

        The roles no atom mentions are left out ("take image with camera0", not every parameter).
        """
        binding = self._binding(action, step, plan)
        about = {x for at in atoms for x in at[1:]}
        parts = []
        for i, (lead, slots) in enumerate(_segments(self.actions.get(action) or words(action))):
            keep = [p for p in slots if p in about] if i else slots
            if not keep and i:
                continue
            names = [binding.get(p) or article(self.noun(action, p)) for p in keep]
            parts.append(" ".join(x for x in (lead, listing(names) if names else "") if x))
        # A slot inside a word of a hand-written phrase ("{?o}'s image") is filled where it stands.
        return _SLOT.sub(lambda m: binding.get(m.group(1)) or article(self.noun(action, m.group(1))), " ".join(parts))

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
        # object of its type when there is exactly one ("camera0 on rover0").
        by_type: dict[str, set[str]] = {}
        for (_, t), a in zip(self.model.action(step.action).params, step.args):
            by_type.setdefault(t, set()).add(a)
        for p, t in schema.params:
            if t != "object" and len(by_type.get(t, ())) == 1:
                out[p] = next(iter(by_type[t]))
        return out

    # -- statements ----------------------------------------------------------------
    def statement(self, atom: Atom, action: str | None = None, step: Step | None = None,
                  plan: Sequence[Step] = (), form: Form | None = None) -> str:
        """Say ``atom`` (in ``form``: "is no longer", "was not", ...), lifted arguments bound to the step."""
        if action is None:
            args = list(atom[1:])
        else:
            binding = self._binding(action, step, plan)
            args = [binding.get(x) or f"the {self.noun(action, x)}" if x.startswith("?") else x for x in atom[1:]]
        template = self.predicates.get(atom[0]) or self._fallback(atom[0], len(args))
        if form is not None:
            template = transform(template, form)

        def fill(m: re.Match[str]) -> str:
            slot = m.group(1)
            return args[int(slot)] if slot.isdigit() and int(slot) < len(args) else m.group(0)

        return _SLOT.sub(fill, template)

    def _fallback(self, pred: str, n: int) -> str:
        """A predicate the model does not declare (a phrase-less atom of another model)."""
        return f"{{0}} is {words(pred)}" + "".join(f" {{{i}}}" for i in range(1, n)) if n else f"I am {words(pred)}"

    # -- sentences -----------------------------------------------------------------
    def sentence(self, changes: Sequence[Change], step: Step | None, plan: Sequence[Step] = ()) -> str:
        """Return the words for one sub-explanation: the step it precedes, then what makes it sensible.

        ``plan`` is the robot's whole plan (prefix included): parameters of
        other actions are bound to the objects its steps of that action use,
        where they all agree. Changes of one kind about one action share a
        clause ("when A and B"); the clauses about one action make one
        sentence. The set of changes is unchanged: only its wording.
        """
        lead = "Before I report that I am done" if step is None else f"Before I {self.action_phrase(step)}"
        ordered = sorted(changes, key=lambda c: (_ORDER[c.feature.kind], c.change != "add", c.key))
        groups: dict[tuple[str | None, Kind, str, str | None, int | None], list[Change]] = {}
        for c in ordered:
            f = c.feature
            groups.setdefault((f.action, _FAMILY.get(f.kind, f.kind), c.change, f.time, f.value), []).append(c)
        by_action: dict[str | None, list[str]] = {}
        for key, group in groups.items():
            by_action.setdefault(key[0], []).append(self.clause(group, step, plan))
        said = ["; ".join(clauses) for clauses in by_action.values()]
        return f"{lead}: " + ". ".join(s if i == 0 else s[:1].upper() + s[1:] for i, s in enumerate(said)) + "."

    def clause(self, group: Sequence[Change] | Change, step: Step | None, plan: Sequence[Step] = ()) -> str:
        """One clause for changes that share an action, a kind, a direction and a time."""
        changes = [group] if isinstance(group, Change) else list(group)
        f, adding = changes[0].feature, changes[0].change == "add"
        own = step is not None and f.action == step.action
        atoms = [c.feature.atom for c in changes if c.feature.atom is not None]
        act = "do this" if own or f.action is None else self.action_ref(f.action, step, atoms, plan)
        if f.kind is Kind.COST:
            return f"to {act} costs {f.value}" if adding else f"to {act} does not cost {f.value}"

        def said(forms: Mapping[Kind, Form | None]) -> str:
            return listing([self.statement(c.feature.atom, c.feature.action, step, plan, forms[c.feature.kind])
                            for c in changes if c.feature.atom is not None])

        return _CLAUSES[f.kind](self, f, adding, own, act, said)


def _condition(n: Narrator, f: Feature, adding: bool, own: bool, act: str, said: _Said) -> str:
    pre, neg = Kind.PRECONDITION, Kind.NEGATIVE_PRECONDITION
    needed = {pre: None, neg: Form.NOT}  # what the action needs
    spared = {pre: Form.NOT, neg: None}  # what it can do without
    if f.time == OVER_ALL:
        during = "while I do this" if own else f"while I {act}"
        if adding:
            return f"{during}, {said({pre: Form.MUST, neg: Form.MUST_NOT})}"
        return f"I can {'do this' if own else act} even while {said(spared)}"
    if f.time == AT_END:
        finish = "finish this" if own else f"finish {gerund(act)}"
        return f"I can only {finish} when {said(needed)}" if adding else f"I can {finish} even when {said(spared)}"
    return f"I can only {act} when {said(needed)}" if adding else f"I can {act} even when {said(spared)}"


def _effect(n: Narrator, f: Feature, adding: bool, own: bool, act: str, said: _Said) -> str:
    if f.time == AT_START:
        done = "as soon as I start this" if own else f"as soon as I start {gerund(act)}"
    else:
        done = "after this" if own else f"after I {act}"
    if adding:
        return f"{done}, {said({Kind.ADD_EFFECT: None, Kind.DELETE_EFFECT: Form.NO_LONGER})}"
    return f"{done}, {said({Kind.ADD_EFFECT: Form.NOT_NECESSARILY, Kind.DELETE_EFFECT: Form.STILL})}"


def _init(n: Narrator, f: Feature, adding: bool, own: bool, act: str, said: _Said) -> str:
    return f"at the start, {said({Kind.INIT: Form.WAS if adding else Form.WAS_NOT})}"


def _goal(n: Narrator, f: Feature, adding: bool, own: bool, act: str, said: _Said) -> str:
    return f"the mission {'also requires' if adding else 'does not require'} that {said({Kind.GOAL: None})}"


# Conditions (and effects) of one action said together: "when A and B are not", "after it, A and no longer B".
_FAMILY = {Kind.NEGATIVE_PRECONDITION: Kind.PRECONDITION, Kind.DELETE_EFFECT: Kind.ADD_EFFECT}
_CLAUSES = {
    Kind.PRECONDITION: _condition,
    Kind.NEGATIVE_PRECONDITION: _condition,
    Kind.ADD_EFFECT: _effect,
    Kind.DELETE_EFFECT: _effect,
    Kind.INIT: _init,
    Kind.GOAL: _goal,
}
_ORDER = {
    Kind.GOAL: 0,
    Kind.INIT: 1,
    Kind.PRECONDITION: 2,
    Kind.NEGATIVE_PRECONDITION: 3,
    Kind.ADD_EFFECT: 4,
    Kind.DELETE_EFFECT: 5,
    Kind.COST: 6,
}
