"""The words of the answers to "Why?", "Why not X?" and "What next?" (the reasoning is in core/questions.py).

Every phrase of an action or a fact comes from the :class:`Narrator`'s public
methods (``action_phrase``, ``statement``, ``sentence``), so a phrase file
words the answers as it words the explanations. Costs read as steps when
the model has no action costs ("takes 9 steps"), else as costs.
"""

from __future__ import annotations

from collections.abc import Sequence

from oeg_ros.core.features import Change
from oeg_ros.core.model import Step, parse_atom
from oeg_ros.core.narration import Narrator
from oeg_ros.core.questions import Link, Status, Verdict, WhyNot

SHOWN = 6  # upcoming steps said in words; the rest are counted


def doing(narrator: Narrator, step: Step | None) -> str:
    return "report that I am done" if step is None else narrator.action_phrase(step)


def tail(sentence: str) -> str:
    """Drop a narrator sentence's "Before I ...:" lead: the question already names the step."""
    return sentence.split(": ", 1)[1] if ": " in sentence else sentence


def _listing(items: Sequence[str], last: str = "and") -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + f" {last} " + items[-1]


def _cost(n: int, unit: bool) -> str:
    return (f"{n} step" if n == 1 else f"{n} steps") if unit else f"a cost of {n}"


def purpose(narrator: Narrator, plan: Sequence[Step], chain: Sequence[Link], links: Sequence[Link], t: int) -> str:
    """Say what step ``t`` is for, following ``chain`` (from :meth:`Causality.chain`) to a goal."""
    if t >= len(plan):
        return "Every one of my goals holds now."
    if not chain:
        return "Nothing I do later needs what it makes true."
    parts = []
    for k, link in enumerate(chain):
        stmt = narrator.statement(link.atom, None, None, plan)
        if link.step is None:
            parts.append(f"I do it so that {stmt}: that is one of my goals" if k == 0
                         else f"after that, {stmt}, which is one of my goals")
        else:
            need = f"which I need to {narrator.action_phrase(plan[link.step])}"
            parts.append(f"I do it so that {stmt}, {need}" if k == 0 else f"that is so that {stmt}, {need}")
    text = "; ".join(parts) + "."
    if chain[-1].step is not None:
        text += " That brings me closer to my goals."
    others = [link for link in links if link != chain[0]]
    if others:
        uses = "once more" if len(others) == 1 else f"{len(others)} more times"
        text += f" What it makes true is also needed {uses} later."
    return text


def why_not(narrator: Narrator, plan: Sequence[Step], answer: WhyNot, unit: bool) -> str:
    """Say the verdict on a foil, what the person's model lacks (if anything), or that it is not sure."""
    lead = f"Why not {narrator.action_phrase(answer.foil)}?"
    verdict = answer.verdict
    if verdict is None:
        return f"{lead} I am not sure: I could not work it out in time ({answer.reason[:200]})."
    if verdict is Verdict.IMPOSSIBLE:
        reasons = []
        for text in answer.unmet:
            negative = text.startswith("(not ")
            stmt = narrator.statement(parse_atom(text[5:-1] if negative else text), None, None, plan)
            reasons.append(stmt if negative else f"it is not true that {stmt}")
        because = f", because {_listing(reasons)}" if reasons else ": it can never be done"
        text = f"{lead} I cannot do that then{because}."
        if answer.changes:
            text += f" You may think I can, but {_said(narrator, answer.changes, plan, answer.foil)}."
    elif verdict is Verdict.COSTLIER:
        mine = _cost(answer.robot_cost, unit)
        if answer.foil_cost is None:
            text = f"{lead} After it I could no longer reach all my goals; my plan from here takes {mine}."
        else:
            extra = answer.foil_cost - answer.robot_cost
            text = (f"{lead} Starting with it, the best I could do takes {_cost(answer.foil_cost, unit)}, "
                    f"{extra} more than my plan from here ({mine}).")
        if answer.changes:
            text += f" You may not know that {_said(narrator, answer.changes, plan, answer.foil)}."
        elif answer.status is Status.ANSWERED:
            text += " With what you know, you would find the same."
    elif verdict is Verdict.AS_GOOD:
        text = (f"{lead} That would be just as good: the best plan that starts with it also takes "
                f"{_cost(answer.robot_cost, unit)}. I had to choose one of them.")
    else:
        assert answer.foil_cost is not None
        text = (f"{lead} You are right: starting with it I could finish with {_cost(answer.foil_cost, unit)}, "
                f"{answer.robot_cost - answer.foil_cost} less than my plan from here "
                f"({_cost(answer.robot_cost, unit)}); my plan is not the best one.")
    if answer.status is Status.NOT_SURE:
        text += " I could not work out in time what you may not know about it."
    return text


def _said(narrator: Narrator, changes: Sequence[Change], plan: Sequence[Step], foil: Step) -> str:
    """Say changes as rules about their actions (no step of the plan precedes a why-not answer).

    A change about the foil's own action is bound to the foil's objects, the
    one use of that action the person asked about.
    """
    uses = [foil, *(s for s in plan if s.action != foil.action)]
    text = tail(narrator.sentence(changes, None, uses))
    return text[:-1] if text.endswith(".") else text


def what_next(narrator: Narrator, plan: Sequence[Step], upcoming: Sequence[tuple[int, bool | None]]) -> str:
    """Say the next steps (index, will it be explained?) in words; ``len(plan)`` is the end."""
    if not upcoming:
        return "What next? Nothing: I am done."
    said = []
    shown = upcoming if len(upcoming) == SHOWN + 1 else upcoming[:SHOWN]  # "1 more step" says less than the step
    for index, explained in shown:
        phrase = doing(narrator, plan[index] if index < len(plan) else None)
        said.append(phrase + (" (I will explain it first)" if explained else ""))
    more = len(upcoming) - len(shown)
    if more > 0:
        said.append(f"{more} more step{'s' if more > 1 else ''}")
    text = "What next? I will " + ", then ".join(said)
    count = sum(1 for _, e in upcoming if e)
    unknown = sum(1 for _, e in upcoming if e is None)
    text += "."
    if count:
        text += f" {count} of them will come with an explanation."
    elif not unknown:
        text += " None of them will need an explanation."
    if unknown:
        text += f" I have not worked out yet whether {unknown} of them will need one."
    return text


def options(narrator: Narrator, step: Step | None, foils: Sequence[Step]) -> str:
    """Say which other actions the person's model thinks possible instead of ``step``."""
    lead = f"Why not something else instead of {doing(narrator, step)}?"
    if not foils:
        return f"{lead} As far as you know, I could do nothing else then."
    phrases = [narrator.action_phrase(f) for f in foils[:SHOWN]]
    more = len(foils) - SHOWN
    rest = f" (and {more} more)" if more > 0 else ""
    return f"{lead} As far as you know, I could also {_listing(phrases, 'or')}{rest}; ask about one of them."
