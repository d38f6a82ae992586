"""What the executor did, in the explainer's words: failures, replans, long waits, a late plan.

The explanations say why the robot does what it does; these sentences say
what happened to the plan: "I could not take the image of objective1 with
camera0: camera0 is not calibrated for rover0", "I have a new plan: ...". The
names of steps and facts come from :class:`oeg_ros.core.narration.Narrator`'s
public methods (``action_phrase``, ``statement``), so an event reads in the
same words (and with the same phrase file) as the explanations; only the
frame of each sentence is written here.

An executor's ``detail`` is free text that may name facts ``(calibrated
camera0 rover0)`` and actions ``(move r1 a b):3000`` (PlanSys2's action
ids); those are put in words, the rest is kept as it is.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

from oeg_ros.core.errors import OegError
from oeg_ros.core.model import Atom, Step, parse_atom
from oeg_ros.core.narration import Narrator, words

# A parenthesised group, one level of nesting: "(p a)", "(not (p a))"; an action id adds ":<ms>".
_GROUP = re.compile(r"\((?:[^()]|\([^()]*\))*\)(?::\d+)?")
_NOT = re.compile(r"^\(\s*not\s+(\([^()]*\))\s*\)$", re.IGNORECASE)
LISTED = 4  # steps named in a replan sentence; the rest are counted


def _negative(statement: str) -> str:
    """Say that a statement does not hold: "camera0 is calibrated" -> "camera0 is not calibrated"."""
    if statement.startswith("I am "):
        return "I am not " + statement[len("I am "):]
    if " is " in statement:
        return statement.replace(" is ", " is not ", 1)
    return f"it is not true that {statement}"


def _listing(items: Sequence[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _seconds(s: float) -> str:
    return f"{s:.1f}".rstrip("0").rstrip(".") + (" second" if abs(s - 1.0) < 0.05 else " seconds")


class EventWords:
    """Sentences for execution events, in the words of ``narrator``."""

    def __init__(self, narrator: Narrator) -> None:
        self.narrator = narrator
        self._predicates = {name for name, _ in narrator.model.predicates}

    # -- names -------------------------------------------------------------------------
    def step(self, step: Step | None) -> str:
        """The step as the explanations name it ("take the image of objective1 with camera0")."""
        if step is None:
            return "report that I am done"
        try:
            return self.narrator.action_phrase(step)
        except OegError:
            return words(step.text().strip("()"))  # an action M^R lacks: its own name, in words

    def _fact(self, atom: Atom, holds: bool) -> str:
        text = self.narrator.statement(atom, None, None)
        return text if holds else _negative(text)

    def _group(self, group: str, holds: bool) -> str | None:
        """Put one "(...)" of a detail in words: an action id, a fact, "(not fact)"; None when it is neither."""
        text = group[: group.rfind(")") + 1]
        negated = _NOT.match(text)
        if negated:
            return self._group(negated.group(1), not holds)
        try:
            atom = parse_atom(text)
        except ValueError:
            return None
        if group != text or atom[0] not in self._predicates:  # "(move r1 a b):3000", or an action's name
            try:
                self.narrator.model.action(atom[0])
            except OegError:
                return None
            return self.step(Step(atom[0], atom[1:]))
        return self._fact(atom, holds)

    def detail(self, detail: str, holds: bool) -> str:
        """An executor's detail in words: each fact said to hold (or, ``holds=False``, not to hold)."""
        def sub(m: re.Match[str]) -> str:
            said = self._group(m.group(0), holds)
            return m.group(0) if said is None else said

        return _GROUP.sub(sub, detail.strip())

    def facts(self, detail: str, holds: bool) -> list[str]:
        """The facts a detail names, in words; empty when it names none."""
        out = []
        for m in _GROUP.finditer(detail):
            text = m.group(0)
            if text[text.rfind(")"):] != ")":
                continue  # an action id: not a fact
            said = self._group(text, holds)
            if said is not None:
                out.append(said)
        return out

    # -- sentences ---------------------------------------------------------------------
    def failure(self, step: Step | None, detail: str) -> str:
        """ "I could not take the image ...: camera0 is not calibrated for rover0." """
        unmet = self.facts(detail, holds=False)
        why = _listing(unmet) if unmet else self.detail(detail, holds=True)
        return f"I could not {self.step(step)}" + (f": {why}." if why else ".")

    def wait(self, step: Step | None, seconds: float, detail: str, ongoing: bool = False) -> str:
        """ "I waited 3 seconds to take the image ..., until camera0 is calibrated for rover0."

        ``ongoing``: it still waits ("I am waiting to take the image ... until ..., 2 seconds so far").
        """
        wanted = self.facts(detail, holds=True)
        said = self.detail(detail, holds=True)
        what = f" until {_listing(wanted)}" if wanted else (f" for {said}" if said else "")
        if ongoing:
            return f"I am waiting to {self.step(step)}{what}, {_seconds(seconds)} so far."
        return f"I waited {_seconds(seconds)} to {self.step(step)}{',' if what else ''}{what}."

    def shift(self, seconds: float, detail: str) -> str:
        """ "The rest of my plan runs 3 seconds later than planned: I started to take the image ... late." """
        said = self.detail(detail, holds=True)
        head = f"The rest of my plan runs {_seconds(seconds)} later than planned"
        return f"{head}: {said}." if said else f"{head}."

    def violation(self, detail: str) -> str:
        broken = self.facts(detail, holds=True)
        said = _listing(broken) if broken else self.detail(detail, holds=True)
        return f"I had to stop my plan: the mission requires that {said}, and it does not hold." if said else \
            "I had to stop my plan: a requirement of the mission does not hold."

    def replan(self, old: Sequence[Step], new: Sequence[Step], why: str = "") -> str:
        """What a new plan changes in the old one's remaining steps.

        ``old``: what was still to do; ``new``: the new plan. Steps both have
        are not named; when nothing else changes, it says it tries again.
        """
        common = list(old)
        added = []
        for step in new:
            if step in common:
                common.remove(step)
            else:
                added.append(step)
        kept = list(new)
        dropped = []
        for step in old:
            if step in kept:
                kept.remove(step)
            else:
                dropped.append(step)
        lead = "I have a new plan" + (f" because {why}" if why else "")
        parts = []
        if dropped:
            parts.append(f"I will no longer {self._steps(dropped)}")
        if added:
            parts.append(f"I will now {self._steps(added)}")
        if not parts and not new:
            parts.append("there is nothing left to do")
        elif not parts and list(new) == list(old):
            parts.append(f"I will {self.step(new[0])} again and go on as planned")
        elif not parts:
            parts.append(f"I will do the same steps in another order, first {self._steps(list(new)[:2])}")
        return f"{lead}: " + "; ".join(parts) + "."

    def _steps(self, steps: Sequence[Step]) -> str:
        named = [self.step(s) for s in steps[:LISTED]]
        more = len(steps) - len(named)
        text = named[0] if len(named) == 1 else ", then ".join(named[:-1]) + " and then " + named[-1]
        return text + (f", and {more} more step{'s' if more > 1 else ''}" if more else "")
