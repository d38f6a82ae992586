"""What every participant of a study sees, computed once: the robot's plan, the choices, each condition's explanations.

Planning goes through :mod:`oeg_ros.api`, the same calls as ``oeg explain``,
so a condition shows exactly what the explainer would say. The result is
plain JSON, kept in the study's database (:mod:`.store`): the server
computes it once, a restarted server and the analysis read it back.

The choices at step k are the ground actions that the participant's
starting model M^H allows in the state the robot's steps have led to
(M^H's reading of them), together with those M^R allows in its own state:
the robot's action is then always among them, and the list does not give
it away by being the one odd entry. An explanation is shown without its
lead "Before I <action>:", which would name the answer of that step.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from oeg_ros import api
from oeg_ros.core.errors import UsageError
from oeg_ros.core.model import Step, forced_states, read_plan
from oeg_ros.core.narration import Narrator
from oeg_ros.core.oracle import Oracle
from oeg_ros.human.study.config import Study
from oeg_ros.human.study.picture import to_svg
from oeg_ros.human.study.store import Store


@dataclass(frozen=True)
class Scenario:
    """The study's fixed material (``data`` is JSON: plan, options, explanations, picture)."""

    data: dict[str, Any]

    @property
    def plan(self) -> list[str]:
        """The robot's actions as text, e.g. ``(navigate rover0 waypoint3 waypoint1)``."""
        return list(self.data["plan"])

    @property
    def steps(self) -> int:
        return len(self.data["plan"])

    def options(self, k: int) -> list[str]:
        return list(self.data["options"][k])

    def explanations(self, condition: str, upto: int) -> list[dict[str, Any]]:
        """The condition's explanations given before step ``upto`` or earlier, in order."""
        return [e for e in self.data["conditions"].get(condition, []) if e["step"] <= upto]

    def explanation_steps(self, condition: str) -> list[int]:
        return sorted({e["step"] for e in self.data["conditions"].get(condition, [])})

    @property
    def picture(self) -> str:
        return str(self.data["picture"])


def fingerprint(study: Study) -> str:
    """A digest of the study and of its files' contents: a database belongs to one version of a study."""
    h = hashlib.sha256(json.dumps(study.to_json(), sort_keys=True).encode())
    for key in ("robot_domain", "robot_problem", "human_domain", "human_problem", "plan", "phrases"):
        path = getattr(study, key)
        if path:
            h.update(Path(path).read_bytes())
    return h.hexdigest()[:16]


def build(study: Study, oracle: Oracle, progress: Callable[[str], None] | None = None) -> Scenario:
    """Plan, explain with every condition's strategy, list the choices and draw the problem."""
    say = progress or (lambda _msg: None)
    robot, human = api.load_pair(study.robot_domain, study.robot_problem, study.human_domain, study.human_problem)
    given = read_plan(study.plan) if study.plan else None
    plan, cost = api.robot_plan(oracle, robot, given)
    narrator = Narrator(robot, api.load_phrases(study.phrases))
    conditions: dict[str, list[dict[str, Any]]] = {}
    for condition in study.conditions:
        if condition == "none":
            conditions[condition] = []
            continue
        say(f"explaining the robot plan with {condition} ({study.explicability})")
        run = api.explain(robot, human, condition, oracle, plan, study.explicability)
        conditions[condition] = []
        for part in run.result.parts:
            said = narrator.sentence(part.changes, plan[part.step] if part.step < len(plan) else None, plan)
            # "Before I <the next action>: ..." would give the participant's answer away: the page says the rest.
            reasons = said.split(": ", 1)[-1]
            conditions[condition].append({"step": part.step, "features": [c.to_json() for c in part.changes],
                                          "minimal": part.minimal, "narration": said,
                                          "sentence": reasons[:1].upper() + reasons[1:]})
    say("listing the choices of each step and drawing the problem")
    return Scenario({"plan": [s.text() for s in plan], "cost": cost, "options": options(robot, human, plan),
                     "conditions": conditions, "picture": to_svg(robot, study.picture),
                     "explicability": study.explicability})


def load_or_build(study: Study, store: Store, oracle: Callable[[], Oracle],
                  progress: Callable[[str], None] | None = None) -> Scenario:
    """Return the study's scenario from its database, computing it (and storing it) the first time.

    A database holds one version of one study: opening it with a changed
    study file (or changed PDDL) once participants have joined is refused.
    """
    digest = fingerprint(study)
    if store.get_meta("fingerprint") == digest:
        return Scenario(store.get_meta("scenario"))
    if store.participants():
        raise UsageError(f"{store.path} holds the answers of another version of study {store.get_meta('name')!r}: "
                         "the study file or its PDDL changed; use a new database")
    scenario = build(study, oracle(), progress)
    store.set_meta({"fingerprint": digest, "name": study.name, "study": study.to_json(), "scenario": scenario.data})
    return scenario


def options(robot: Any, human: Any, plan: tuple[Step, ...]) -> list[list[str]]:
    """The choices of each step (see the module's docstring)."""
    mine, theirs = forced_states(robot, plan), forced_states(human, plan)
    out = []
    for k in range(len(plan)):
        steps = set(api.applicable_steps(human, theirs[k])) | set(api.applicable_steps(robot, mine[k]))
        out.append([s.text() for s in sorted(steps, key=lambda s: (s.action, s.args))])
    return out
