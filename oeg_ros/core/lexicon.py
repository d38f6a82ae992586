"""A lexicon inferred from a domain: a verb phrase per action, a statement per predicate.

The narrator says what a domain nobody wrote phrases for means from what
the domain itself shows: its names split into words and classed by
lemminflect (``fuel-level``: two nouns; ``calibrated``: a participle;
``driving``: a gerund), the argument types (typed domains) or the static
unary predicates that type a parameter (untyped ones), the arity, which
atoms an action adds and deletes, and a comment the domain writes beside a
predicate when it names every parameter (``;; ?floor2 is located above of
?floor1``). The rules, in docs/lexicon.md, give for instance:

- ``(at truck1 s0)``: "truck1 is at s0"; ``(fuel-level plane1 fl1)``: "the
  fuel level of plane1 is fl1"; ``(handempty)``: "my hand is empty";
  ``(calibrated camera0 rover0)``: "camera0 on rover0 is calibrated" (a
  static ``on_board`` links the two);
- ``fly ?a ?c1 ?c2 ?l1 ?l2``: "fly {?a} from {?c1} to {?c2}" -- ``at`` moves
  from ?c1 to ?c2, the fuel levels are bookkeeping and left out.

The templates use the phrase file's format (actions: ``{?param}`` slots,
predicates: ``{0}`` slots), so ``oeg phrases`` prints them as that file
for a person to correct, and a phrase file overrides any entry.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property

from oeg_ros.core.comments import predicate_comments
from oeg_ros.core.grammar import (
    PREPOSITIONS,
    Word,
    article,
    can_be_adjective,
    inflect_verb,
    is_noun,
    lemma,
    singular,
    tokens,
    word_class,
)
from oeg_ros.core.model import ActionSchema, Model

__all__ = ["Lexicon", "infer", "predicate_comments"]

ROLE_ORDER = ("of", "from", "to", "into", "onto", "on", "in", "with", "at")
"""The order a verb phrase names its parameters in, after its direct object."""
_PARAM_DIRECTION = {"new": "to", "prev": "from", "previous": "from", "old": "from", "src": "from", "dest": "to",
                    "source": "from", "target": "to"}
_ON_BOARD = ("on", "in", "aboard")


@dataclass(frozen=True)
class Lexicon:
    """Templates per action and per predicate, and the noun each action parameter reads as."""

    actions: Mapping[str, str] = field(default_factory=dict)
    predicates: Mapping[str, str] = field(default_factory=dict)
    nouns: Mapping[tuple[str, str], str] = field(default_factory=dict)

    def to_yaml(self, domain: str = "") -> str:
        """The lexicon as a phrase file (config/demo_phrases.yaml's format)."""
        import yaml

        head = (f"# Narration phrases inferred from {domain or 'the domain'} (oeg phrases); correct any line.\n"
                "# actions complete \"Before I ...\" with {?param} slots; predicates are statements with the\n"
                "# atom's arguments as {0}, {1}, ... (docs/lexicon.md).\n")
        body = yaml.safe_dump({"actions": dict(self.actions), "predicates": dict(self.predicates)},
                              sort_keys=False, allow_unicode=True, width=1000)
        return head + body


def infer(model: Model) -> Lexicon:
    """Return the lexicon of ``model``'s domain (the problem is not used)."""
    return _Inference(model).lexicon()


class _Inference:
    def __init__(self, model: Model) -> None:
        self.model = model

    def lexicon(self) -> Lexicon:
        preds = {name: self.predicate(name, len(sig)) for name, sig in self.model.predicates}
        self.templates = preds
        acts = {a.name: self.action(a) for a in self.model.actions}
        nouns = {(a.name, p): n for a in self.model.actions for p, n in self.param_nouns(a).items()}
        return Lexicon(acts, preds, nouns)

    # -- what the domain says about names -------------------------------------------
    @cached_property
    def static(self) -> frozenset[str]:
        changed = {at[0] for a in self.model.actions for at in a.add | a.delete}
        return frozenset(p for p, _ in self.model.predicates if p not in changed)

    @cached_property
    def typing(self) -> frozenset[str]:
        """Static unary predicates whose name is a noun: they type a parameter (``(gripper ?g)``)."""
        return frozenset(p for p, sig in self.model.predicates
                         if len(sig) == 1 and p in self.static and all(is_noun(t) for t in tokens(p)))

    def type_noun(self, typ: str) -> str | None:
        if not typ or typ == "object":
            return None
        return " ".join(t for t in re.split(r"[-_]+", typ) if t)  # a type's name is kept whole: "waypoint"

    def param_type(self, action: ActionSchema, param: str) -> str | None:
        """The noun a parameter's type reads as: its type, else its typing predicate."""
        typ = dict(action.params).get(param, "")
        noun = self.type_noun(typ)
        if noun:
            return noun
        found = sorted(at[0] for at in action.pre if len(at) == 2 and at[1] == param and at[0] in self.typing)
        return " ".join(tokens(found[0])) if found else None

    def param_nouns(self, action: ActionSchema) -> dict[str, str]:
        out = {}
        for param, _ in action.params:
            noun = self.param_type(action, param)
            if noun is None:
                name = " ".join(t for t in tokens(param) if t not in PREPOSITIONS and t not in _PARAM_DIRECTION)
                noun = name if len(name) >= 3 and word_class(name.split()[-1]) is not Word.UNKNOWN else None
            if noun is None:
                domain = tokens(self.model.domain)
                noun = singular(domain[-1]) if domain and is_noun(domain[-1]) else "one"
            out[param] = noun
        seen: dict[str, list[str]] = {}
        for param, _ in action.params:
            seen.setdefault(out[param], []).append(param)
        for noun, params in seen.items():
            for i, param in enumerate(params[1:], 1):
                out[param] = f"{('other', 'third', 'further')[min(i, 3) - 1]} {noun}"
        return out

    @cached_property
    def arg_nouns(self) -> dict[str, list[set[str]]]:
        """For each predicate, the nouns of the parameters its atoms take, by position."""
        out: dict[str, list[set[str]]] = {p: [set() for _ in sig] for p, sig in self.model.predicates}
        for p, sig in self.model.predicates:
            for j, t in enumerate(sig):
                noun = self.type_noun(t)
                if noun:
                    out[p][j].add(noun)
        for a in self.model.actions:
            for at in a.pre | a.add | a.delete | a.neg_pre:
                for j, x in enumerate(at[1:]):
                    noun = self.param_type(a, x) if x.startswith("?") else None
                    if noun and at[0] in out and j < len(out[at[0]]):
                        out[at[0]][j].add(noun)
        return out

    # -- predicates -----------------------------------------------------------------
    def predicate(self, name: str, n: int) -> str:
        comment = self.model_comments.get(name)
        if comment and all(f"{{{i}}}" in comment for i in range(n)):
            return comment
        words = list(tokens(name)) or [name]
        classes = [word_class(w) for w in words]
        if n == 0:
            return self._nullary(words, classes)
        if n == 1:
            return self._unary(name, words, classes)
        return self._relation(name, words, classes, n)

    @cached_property
    def model_comments(self) -> dict[str, str]:
        return dict(self.model.comments)

    def _nullary(self, words: list[str], classes: list[Word]) -> str:
        state = [w for w, c in zip(words, classes) if c in (Word.ADJECTIVE, Word.PARTICIPLE) or w == "not"]
        nouns = [w for w in words if w not in state]
        if state and nouns:
            # (handempty): my hand is empty; (empty-ferry) in the ferry domain: the robot is the ferry.
            own = "the" if set(nouns) & set(tokens(self.model.domain)) else "my"
            return f"{own} {' '.join(nouns)} is {' '.join(state)}"
        return f"I am {' '.join(words)}"  # (done): I am done

    def _unary(self, name: str, words: list[str], classes: list[Word]) -> str:
        text = " ".join(words)
        if name in self.typing:
            return f"{{0}} is {article(text)}"  # (ball ?b): b1 is a ball
        head = classes[0]
        if head is Word.GERUND and not (len(words) > 1 and classes[-1] is Word.PREP):
            return f"I am {text} {{0}}"  # (holding ?x): I am holding b1
        if head is Word.VERB and len(words) == 1 and lemma(text) != text:
            return f"I {lemma(text)} {{0}}"  # (has ?k): I have k1
        if head is Word.PREP:
            rest = " ".join(words[1:])
            if not rest:
                return "{0} is on board" if words[0] in _ON_BOARD else f"I am {words[0]} {{0}}"
            if words[0] == "at":  # (at-robby ?r): robby is at rooma
                return f"{self._the(rest)} is at {{0}}"
            return f"{{0}} is {words[0]} the {rest}"  # (ontable ?x): b1 is on the table
        if classes[-1] is Word.PREP and len(words) > 1:
            noun = " ".join(words[:-1])
            if words[-1] in ("on", "off"):
                return f"the {noun} of {{0}} is {words[-1]}"  # (power_on ?i)
            return f"{self._the(noun)} is {words[-1]} {{0}}"  # (lift-at ?f): the lift is at f1
        if len(words) > 1 and head is Word.NOUN and can_be_adjective(words[-1]):
            return f"the {' '.join(words[:-1])} of {{0}} is {words[-1]}"  # (channel_free ?l): the channel of l is free
        if head in (Word.PARTICIPLE, Word.ADJECTIVE) and len(words) > 1 and classes[1] is not Word.PREP:
            return f"the {' '.join(words[1:])} of {{0}} is {words[0]}"  # communicated soil data
        if head is Word.NOUN and len(words) > 1 and all(c is Word.NOUN for c in classes):
            return f"{{0}} has {text}"
        return f"{{0}} is {text}"  # calibrated, equipped for soil analysis, clear

    def _the(self, noun: str) -> str:
        return noun if word_class(noun.split()[-1]) is Word.UNKNOWN else f"the {noun}"

    def _relation(self, name: str, words: list[str], classes: list[Word], n: int) -> str:
        nouns = self.arg_nouns.get(name, [set() for _ in range(n)])
        slots = [f"{{{i}}}" for i in range(n)]
        typed = [w for w in words if not any(w in ns for ns in nouns)]
        if typed and typed != words and typed[0] in PREPOSITIONS and typed[0] != "of":
            words, classes = typed, [word_class(w) for w in typed]  # (robot_at ?r ?w): the type names the argument
        if words[0] == "can" and len(words) > 1:
            return f"{{0}} can {' '.join(words[1:])} " + self._objects(slots[1:], nouns[1:])
        head = classes[0]
        if head is Word.PREP or (words[0] == "not" and len(words) > 1):
            # (at_lander ?l ?w), (in-city ?l ?c): the type word names the argument itself.
            kept = [w for w in words if not any(w in ns for ns in nouns) or w in PREPOSITIONS]
            return f"{{0}} is {' '.join(kept or words)} " + " and ".join(slots[1:])
        if head is Word.GERUND:
            return f"{{0}} is {' '.join(words)} " + self._objects(slots[1:], nouns[1:])
        if words[0] in ("have", "has") and len(words) > 1:
            return f"{{0}} has the {' '.join(words[1:])} of {slots[1]}" + "".join(f" in {s}" for s in slots[2:])
        if head in (Word.PARTICIPLE, Word.ADJECTIVE):
            if len(words) > 1 and all(c is Word.NOUN for c in classes[1:]):
                rest = " and ".join(slots[:1]) + "".join(f" in {s}" for s in slots[1:])
                return f"the {' '.join(words[1:])} of {rest} is {words[0]}"  # communicated_image_data
            if len(words) > 1 and classes[-1] is Word.PREP:
                return f"{{0}} is {' '.join(words)} " + " and ".join(slots[1:])  # visible_from
            link = self._link(name)
            if link and n == 2:
                return f"{{0}} {link} {{1}} is {' '.join(words)}"  # camera0 on rover0 is calibrated
            return f"{{0}} is {' '.join(words)} to " + " and ".join(slots[1:])
        if classes[-1] is Word.PREP and len(words) > 1:
            return f"{{0}} is the {' '.join(words[:-1])} {words[-1]} " + " and ".join(slots[1:])  # store_of
        if len(words) == 1 and head is Word.NOUN and words[0].endswith("s") and _is_verb(words[0]):
            return f"{{0}} {words[0]} " + " and ".join(slots[1:])  # (supports ?i ?m)
        if n == 2 and nouns[0] and nouns[0] == nouns[1]:
            return f"there is {article(' '.join(words))} from {{0}} to {{1}}"  # (link ?x ?y)
        if (head is Word.VERB or _is_verb(words[0])) and len(words) == 1 and n == 2 and self._carried(nouns):
            return f"{{0}} is {inflect_verb(words[0], 'VBN')} by {{1}}"  # (carry ?ball ?gripper): carried by
        if head is Word.VERB and len(words) == 1:
            return f"{{0}} {_third(words[0])} " + " and ".join(slots[1:])
        owners = " and ".join(slots[:-1])
        return f"the {' '.join(words)} of {owners} is {slots[-1]}"  # (fuel-level ?a ?l)

    def _carried(self, nouns: list[set[str]]) -> bool:
        """Whether the first argument is a thing that is somewhere ("at") and the second never is."""
        located = set().union(*(ns[0] for p, ns in self.arg_nouns.items() if tokens(p) == ("at",) and ns))
        return bool(nouns[0] & located) and not nouns[1] & located

    def _objects(self, slots: list[str], nouns: list[set[str]]) -> str:
        if len(slots) == 2 and nouns[0] and nouns[0] == nouns[1]:
            return f"from {slots[0]} to {slots[1]}"
        return " and ".join(slots)

    def _link(self, name: str) -> str | None:
        """A preposition a static relation of the same two arguments says ("on" from on_board)."""
        for a in self.model.actions:
            for at in a.pre | a.add | a.delete:
                if at[0] != name or len(at) != 3:
                    continue
                for other in a.pre:
                    if other[0] in self.static and other[1:] == at[1:3] and other[0] != name:
                        w = tokens(other[0])
                        if w and w[0] in PREPOSITIONS:
                            return w[0]
        return None

    # -- actions --------------------------------------------------------------------
    def _locative(self, pred: str) -> bool:
        t = self.templates.get(pred, "")
        return bool(re.search(r"\bis (at|in|on)\b", t)) or bool(re.search(r"is at \{0\}$", t))

    def _at_like(self, pred: str) -> bool:
        """Says where a thing is: "{0} is at {1}", "the lift is at {0}"."""
        t = self.templates.get(pred, "")
        return bool(re.search(r"^\{0\} is at \{1\}$", t)) or bool(re.search(r" is at \{0\}$", t))

    def action(self, a: ActionSchema) -> str:
        words = list(tokens(a.name)) or [a.name]
        params = [p for p, _ in a.params]
        nouns = {p: self.param_type(a, p) for p in params}
        role: dict[str, str] = {}
        for p in params:
            prep = _param_preposition(p)
            if prep:
                role[p] = prep
        changed = a.add | a.delete
        # Two ends of a change: (at ?x ?y) deleted, (at ?x ?z) added. A place moves from ?y to ?z;
        # anything else that changes that way (a fuel level) is the action's bookkeeping.
        for old in a.pre & a.delete:
            for new in a.add:
                if new[0] != old[0] or len(new) != len(old) or (len(old) < 3 and not self._at_like(old[0])):
                    continue
                diff = [j for j in range(1, len(old)) if old[j] != new[j]]
                if len(diff) != 1:
                    continue
                p, q = old[diff[0]], new[diff[0]]
                if not (p.startswith("?") and q.startswith("?")):
                    continue
                if self._locative(old[0]) or old[0] in ("at",):
                    role.setdefault(p, "from")
                    role.setdefault(q, "to")
                else:
                    role.setdefault(p, "omit")
                    role.setdefault(q, "omit")
        kept_words = [w for i, w in enumerate(words) if i == 0 or not any(w == (nouns[p] or "") for p in params)]
        named = [p for p in params if nouns[p] and nouns[p] in words[1:]]
        obj: str | None = None
        if named and named[0] not in role:
            obj = named[0]
            # (load-truck ?obj ?truck): what goes into the named container is the object.
            for at in sorted(changed):
                if len(at) == 3 and at[2] == obj and at[1] in params and self._locative(at[0]) and at[1] not in role:
                    obj = at[1]
                    break
        rest = [w for w in kept_words[1:] if w not in PREPOSITIONS]
        if obj is None and not rest:
            obj = self._direct_object(a, role)
        if obj:
            role[obj] = "object"
        self._other_roles(a, role, obj, rest)
        for p in params:
            role.setdefault(p, "with")
        verb = kept_words[0]
        if word_class(verb) is Word.PREP:  # (up ?f1 ?f2): go up
            kept_words = ["go", *kept_words]
        used = {role[p] for p in params}
        phrase = [w for i, w in enumerate(kept_words) if not (i == len(kept_words) - 1 and i > 0 and w in used)]
        parts = [" ".join(phrase)]
        if obj:
            parts.append(f"{{{obj}}}")
        for r in ROLE_ORDER:
            ps = [f"{{{p}}}" for p in params if role[p] == r]
            if ps:
                parts.append(f"{r} " + " and ".join(ps))
        return " ".join(parts)

    def _direct_object(self, a: ActionSchema, role: dict[str, str]) -> str | None:
        free = [p for p, _ in a.params if p not in role]
        for atoms in (a.add | a.delete,):
            for at in sorted(atoms):
                if len(at) >= 2 and self._locative(at[0]) and at[1] in free:
                    return at[1]  # what is put somewhere: (on ?x ?y) added
        for at in sorted(a.add) + sorted(a.delete):
            if len(at) >= 2 and at[1] in free:
                return at[1]
        return free[0] if free else None

    def _other_roles(self, a: ActionSchema, role: dict[str, str], obj: str | None, rest: list[str]) -> None:
        located = {at[1] for at in a.pre if len(at) == 3 and self._at_like(at[0])}
        order = [p for p, _ in a.params]
        # The place the action happens at: where the object (else its first located parameter) stays.
        stays = sorted((at for at in a.pre - a.delete if self._at_like(at[0]) and at[-1].startswith("?")),
                       key=lambda at: (at[1] != obj, order.index(at[1]) if at[1] in order else -1))
        places = list(dict.fromkeys(at[-1] for at in stays if at[-1] not in role))
        for i, place in enumerate(places):
            role[place] = "at" if i == 0 else "omit"
        if obj:
            for at in sorted(a.add | a.delete):
                if len(at) == 3 and at[1] == obj and at[2] not in role and self._locative(at[0]):
                    prep = self.templates[at[0]].split(" is ", 1)[1].split()[0]
                    added = at in a.add
                    role[at[2]] = {"in": "into", "on": "onto"}.get(prep, prep) if added else "from"
            for at in sorted(a.pre):
                if at[0] in self.static and len(at) == 3 and at[1] == obj and at[2] not in role:
                    # The object's holder (on_board) is implied by it; its target is what it works "on";
                    # "{0} is the store of {1}" keeps its own preposition.
                    m = re.match(r"^\{0\} is the [\w ]+ (\w+) \{1\}$", self.templates.get(at[0], ""))
                    role[at[2]] = m.group(1) if m and m.group(1) in PREPOSITIONS else (
                        "omit" if self._locative(at[0]) else "on")
        for at in sorted(a.pre):
            if at[0] in self.static and len(at) == 3 and at[2] not in role and at[1] in role:
                t = self.templates.get(at[0], "")
                if self._locative(at[0]) and role[at[1]] != "omit":
                    role[at[2]] = "omit" if role[at[1]] in ("from", "to") else t.split(" is ", 1)[1].split()[0]
        if rest:
            noun = set(rest)
            for at in sorted(a.add):
                if noun & set(tokens(at[0])):
                    args = [x for x in at[1:] if x not in role]
                    owners = [x for x in args if x in located]
                    others = [x for x in args if x not in located]
                    for x, r in zip(others, ("of", "in", "in")):
                        role[x] = r
                    for x in owners:
                        role[x] = "with"
        # A parameter only static facts about bookkeeping mention (zoom's middle fuel level) is left out.
        omitted = {p for p, r in role.items() if r == "omit"}
        for p, _ in a.params:
            if p in role:
                continue
            mentions = [at for at in a.pre | a.add | a.delete | a.neg_pre if p in at[1:] and at[0] not in self.typing]
            if mentions and all(at[0] in self.static and set(at[1:]) - {p} <= omitted for at in mentions):
                role[p] = "omit"


def _param_preposition(param: str) -> str | None:
    """The preposition a parameter is named after (``?loc-from``: from; ``?d_new``: to), if any."""
    found = [_PARAM_DIRECTION.get(t, t) for t in tokens(param) if t in ("from", "to", "into", "onto", "via")
             or t in _PARAM_DIRECTION]
    return found[-1] if found else None


def _is_verb(word: str) -> bool:
    import lemminflect

    return "VERB" in lemminflect.getAllLemmas(word)


def _third(verb: str) -> str:
    return inflect_verb(verb, "VBZ")
