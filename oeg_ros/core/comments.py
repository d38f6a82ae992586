"""Templates from the comments a PDDL domain writes beside its predicates.

Many domains say in a comment what a predicate means (miconic: ``(above
?floor1 ?floor2) ;; ?floor2 is located above of ?floor1``). When such a
comment names every parameter it is the best wording there is, so the
lexicon (:mod:`oeg_ros.core.lexicon`) takes it as the predicate's template.
"""

from __future__ import annotations

import re

from oeg_ros.core.grammar import Word, word_class


def predicate_comments(domain_text: str) -> dict[str, str]:
    """Map each predicate to the comment beside it that names all its parameters, as a template.

    The comment is on the predicate's line or on the comment lines just after it;
    ``true if`` is dropped and the parameters become slots: ``{0}``, ``{1}``.
    """
    m = re.search(r"\(\s*:predicates\b", domain_text, re.IGNORECASE)
    if not m:
        return {}
    out: dict[str, str] = {}
    current: tuple[str, list[str]] | None = None
    depth = 1
    for line in domain_text[m.end():].splitlines():
        code, _, comment = line.partition(";")
        for pred in re.finditer(r"\(\s*([^\s()?;]+)((?:\s+\?[^\s()]+(?:\s+-\s+[^\s()]+)?)*)\s*\)", code):
            params = re.findall(r"\?[^\s()]+", pred.group(2))
            current = (pred.group(1).lower(), [p.lower() for p in params])
        text = comment.lstrip(";").strip()
        if current and text and current[0] not in out and current[1]:
            template = _comment_template(text, current[1])
            if template:
                out[current[0]] = template
        depth += code.count("(") - code.count(")")
        if depth <= 0:
            break
    return out


def _comment_template(text: str, params: list[str]) -> str | None:
    text = re.sub(r"^(true\s+(if|iff|when)\s+)", "", text.strip().rstrip("."), flags=re.IGNORECASE)
    low = text.lower()
    if not all(re.search(re.escape(p) + r"\b", low) for p in params):
        return None
    for i, p in sorted(enumerate(params), key=lambda ip: -len(ip[1])):
        low = re.sub(re.escape(p) + r"\b", f"{{{i}}}", low)
    first = low.split()[0]
    if "{" not in first and first not in ("the", "a", "an", "my", "i", "there", "it") and (
            word_class(first) in (Word.NOUN, Word.ADJECTIVE)):
        low = "the " + low  # "entry of ?p is ?f": the entry of p1 is f2
    return low
