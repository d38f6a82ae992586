"""English grammar for generated sentences: word classes, articles, verb forms, negation.

Word classes come from lemminflect's lexicon (which forms of which lemma
a word can be) and articles and plurals from inflect, so nothing here is a
hand-made word table except the closed classes English itself keeps small
(prepositions, the verbs "be", "have" and the modals).

A *statement* is a present-tense clause such as "{0} is at {1}" or "{0}
supports {1}"; :func:`transform` turns it into the other forms a narration
needs ("is no longer", "was not", "must be", ...) by finding its finite verb.
"""

from __future__ import annotations

import re
from enum import Enum
from functools import lru_cache
from typing import Any

PREPOSITIONS = frozenset({
    "about", "above", "across", "after", "against", "along", "among", "around", "at", "before", "behind", "below",
    "beneath", "beside", "between", "by", "down", "for", "from", "in", "inside", "into", "near", "of", "off", "on",
    "onto", "out", "outside", "over", "through", "to", "toward", "towards", "under", "up", "upon", "via", "with",
    "within", "aboard",
})
"""English prepositions (a closed class), as they appear in PDDL names."""

_MODALS = frozenset({"can", "could", "may", "might", "must", "shall", "should", "will", "would"})
_BE = {"is": ("was", "are"), "am": ("was", "am"), "are": ("were", "are")}


def _lemmas(word: str) -> dict[str, tuple[str, ...]]:
    import lemminflect

    return dict(lemminflect.getAllLemmas(word))


@lru_cache(maxsize=4096)
def known(word: str) -> bool:
    """Whether English has the word (lemminflect's lexicon, or a preposition)."""
    return word in PREPOSITIONS or bool(_lemmas(word))


@lru_cache(maxsize=4096)
def split_compound(word: str) -> tuple[str, ...]:
    """Split a run-together PDDL word into known words: ``handempty`` -> ``hand empty``."""
    if len(word) < 7 or known(word) or not word.isalpha():
        return (word,)
    for i in range(len(word) - 2, 1, -1):
        head, tail = word[:i], word[i:]
        # "locatable" is one word: a suffix is not a word of its own unless a preposition leads.
        suffixed = re.search(r"(able|ible)$", word) and head not in PREPOSITIONS
        if known(head) and known(tail) and not suffixed:
            return (head, tail)
    return (word,)


ABBREVIATIONS = {"eq": ("equal", "to"), "neq": ("not", "equal", "to")}
"""Abbreviations PDDL names use for relations that have words (``not-eq``: not equal to)."""


def tokens(name: str) -> tuple[str, ...]:
    """Return a PDDL name as lowercase words: ``at-robby`` -> (at, robby), ``handempty`` -> (hand, empty)."""
    out: list[str] = []
    for t in re.split(r"[-_\s]+", name.lstrip("?").lower()):
        if t:
            out.extend(ABBREVIATIONS.get(t) or split_compound(t))
    return tuple(out)


def can_be_adjective(word: str) -> bool:
    return word_class(word) in (Word.ADJECTIVE, Word.PARTICIPLE) or "ADJ" in _lemmas(word)


class Word(str, Enum):
    PREP = "preposition"
    GERUND = "gerund"  # driving
    PARTICIPLE = "participle"  # calibrated, equipped
    VERB = "verb"  # supports, take
    ADJECTIVE = "adjective"  # empty, visible
    NOUN = "noun"
    UNKNOWN = "unknown"  # a name: robby, p1


@lru_cache(maxsize=4096)
def word_class(word: str) -> Word:
    """The likeliest class of a word standing alone in a PDDL name."""
    if word in PREPOSITIONS:
        return Word.PREP
    lem = _lemmas(word)
    if not lem:
        if re.search(r"(ible|able|ful|ous|ive)$", word):
            return Word.ADJECTIVE
        return Word.UNKNOWN
    verb = lem.get("VERB", ())
    if verb and word.endswith("ing") and word not in verb:
        return Word.GERUND
    if verb and word not in verb and re.search(r"(ed|en|wn|t)$", word):
        return Word.PARTICIPLE
    if "ADJ" in lem and "NOUN" not in lem:
        return Word.ADJECTIVE
    if re.search(r"(ible|able)$", word):
        return Word.ADJECTIVE
    if "NOUN" in lem:
        return Word.NOUN
    if verb or "AUX" in lem:
        return Word.VERB
    return Word.ADJECTIVE if "ADJ" in lem else Word.UNKNOWN


def is_noun(word: str) -> bool:
    return word_class(word) in (Word.NOUN, Word.UNKNOWN)


def article(noun: str) -> str:
    """``image`` -> ``an image``; ``other place`` -> ``another place``."""
    if noun.startswith("other "):
        return "an" + noun
    return str(_engine().a(noun))


@lru_cache(maxsize=1)
def _engine() -> Any:
    import inflect  # imported on first use: it takes a while and most callers never need it

    return inflect.engine()


def singular(noun: str) -> str:
    """``blocks`` -> ``block``; a singular noun is returned as it is."""
    found = _engine().singular_noun(noun)
    return str(found) if found else noun


def inflect_verb(verb: str, tag: str) -> str:
    """A form of a verb by Penn tag: VBZ (takes), VBD (took), VBG (taking), VBN (taken)."""
    import lemminflect

    base = lemma(verb)
    found = lemminflect.getInflection(base, tag)
    return str(found[0]) if found else base


def lemma(verb: str) -> str:
    import lemminflect

    found = lemminflect.getLemma(verb, "VERB")
    return str(found[0]) if found else verb


def gerund(phrase: str) -> str:
    """``take image of x`` -> ``taking image of x``: the phrase's first word as a gerund."""
    head, _, rest = phrase.partition(" ")
    return " ".join(w for w in (inflect_verb(head, "VBG"), rest) if w)


class Form(str, Enum):
    """What a present-tense statement is turned into."""

    NOT = "not"  # camera0 is not calibrated
    NO_LONGER = "no longer"
    STILL = "still"
    NOT_NECESSARILY = "not necessarily"
    WAS = "was"  # at the start
    WAS_NOT = "was not"
    MUST = "must"  # camera0 must be calibrated
    MUST_NOT = "must not"
    NEED_NOT = "need not"


def _finite(words: list[str]) -> int | None:
    """Index of the statement's finite verb, or None (skipping slots and the subject's nouns)."""
    for i, w in enumerate(words):
        if "{" in w:
            continue
        if w in _BE or w in ("has", "have") or w in _MODALS:
            return i
        if i > 0 and w.endswith("s") and word_class(w) in (Word.VERB, Word.NOUN) and lemma(w) != w:
            import lemminflect

            if "VERB" in lemminflect.getAllLemmas(w):
                return i
    return None


def transform(statement: str, form: Form) -> str:
    """Return the statement in another form, or "it is ..." around it when it has no finite verb."""
    words = statement.split()
    i = _finite(words)
    if i is None:
        return _wrapped(statement, form)
    verb, after = words[i], words[i + 1:]
    before = words[:i]
    if after[:1] == ["not"] and (verb in _BE or verb in ("has", "have")):
        # A negative statement ("l1 is not equal to l2") said negatively reads as the positive one.
        rest = after[1:]
        flipped = {Form.NOT: [verb], Form.WAS_NOT: _inflected(verb, [], Form.WAS), Form.MUST_NOT: _inflected(
            verb, [], Form.MUST), Form.NO_LONGER: [verb, "now"], Form.NOT_NECESSARILY: ["may", "be" if verb in _BE
                                                                                     else "have"]}
        flipped[Form.NEED_NOT] = flipped[Form.NOT_NECESSARILY]
        if form in flipped:
            return " ".join(before + flipped[form] + rest)
    if before == ["there"] and verb in _BE and after[:1] in (["a"], ["an"]) and form in (Form.NOT, Form.WAS_NOT):
        past = _BE[verb][0] if form is Form.WAS_NOT else verb
        return " ".join(["there", past, "no", *after[1:]])  # there is no link
    return " ".join(before + _inflected(verb, after, form, first_person=before == ["I"]))


def _inflected(verb: str, after: list[str], form: Form, first_person: bool = False) -> list[str]:
    perfect = verb in ("has", "have") and bool(after) and word_class(after[0]) is Word.PARTICIPLE
    if verb in _BE or perfect or verb in _MODALS:
        aux = verb
        past = _BE[verb][0] if verb in _BE else {"has": "had", "have": "had", "can": "could", "will": "would"}.get(
            verb, verb)
        if form in (Form.MUST, Form.MUST_NOT):
            rest = ["be"] if verb in _BE else ["have"] if perfect else ["be", "able", "to"] if verb == "can" else []
            return ["must", *(["not"] if form is Form.MUST_NOT else []), *rest, *after]
        if form is Form.NEED_NOT:
            rest = ["be"] if verb in _BE else ["have"] if perfect else ["be", "able", "to"] if verb == "can" else []
            return ["need", "not", *rest, *after]
        if verb == "can" and form is Form.NOT:
            return ["cannot", *after]
        word = {Form.NOT: [aux, "not"], Form.NO_LONGER: [aux, "no", "longer"], Form.STILL: [aux, "still"],
                Form.NOT_NECESSARILY: [aux, "not", "necessarily"], Form.WAS: [past],
                Form.WAS_NOT: [past, "not"]}[form]
        return [*word, *after]
    base = "have" if verb in ("has", "have") else lemma(verb)
    # "I have k1": the first person keeps the base form ("I no longer have", "I do not have").
    third = base if first_person else verb if verb != "have" else "has"
    does = "do" if first_person else "does"
    return {
        Form.NOT: [does, "not", base], Form.NO_LONGER: ["no", "longer", third], Form.STILL: ["still", third],
        Form.NOT_NECESSARILY: [does, "not", "necessarily", base], Form.WAS: [inflect_verb(base, "VBD")],
        Form.WAS_NOT: ["did", "not", base], Form.MUST: ["must", base], Form.MUST_NOT: ["must", "not", base],
        Form.NEED_NOT: ["need", "not", base],
    }[form] + after


def _wrapped(statement: str, form: Form) -> str:
    lead = {Form.NOT: "it is not true that", Form.NO_LONGER: "it is no longer true that",
            Form.STILL: "it is still true that", Form.NOT_NECESSARILY: "it is not necessarily true that",
            Form.WAS: "it was true that", Form.WAS_NOT: "it was not true that", Form.MUST: "it must be true that",
            Form.MUST_NOT: "it must not be true that",
            Form.NEED_NOT: "it need not be true that"}[form]
    return f"{lead} {statement}"


def listing(items: list[str] | tuple[str, ...]) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    items = list(items)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]
