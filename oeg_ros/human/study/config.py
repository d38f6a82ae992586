"""A study, as its YAML file says it: the scenario, the conditions, how many people, the texts.

Participants are assigned in permuted blocks: each block holds every
condition once, in a random order drawn from the study's seed, so at any
moment the conditions' counts differ by at most one (a study stopped early
stays balanced) and the order is the same on every run of the server.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from oeg_ros.core.errors import UsageError
from oeg_ros.core.explicability import MODES
from oeg_ros.core.strategies import STRATEGIES

CONDITIONS = (*STRATEGIES, "none")
"""What a participant may be shown: a strategy's explanations, or none."""

TLX = (("mental", "Mental demand", "How mentally demanding was the task?", "Very low", "Very high", 5),
       ("temporal", "Temporal demand", "How hurried or rushed was the pace of the task?", "Very low", "Very high", 4),
       ("performance", "Performance", "How successful were you in accomplishing what you were asked to do?",
        "Perfect", "Failure", 3),
       ("effort", "Effort", "How hard did you have to work to accomplish your level of performance?",
        "Very low", "Very high", 2),
       ("frustration", "Frustration", "How insecure, discouraged, irritated, stressed and annoyed were you?",
        "Very low", "Very high", 1))
"""The NASA-TLX items of the paper (no physical demand), with their weights.

Every scale runs 0..100 in steps of 5 with high = more workload, so the
performance item reads from "Perfect" (0) to "Failure" (100) as in NASA's form."""
TLX_ITEMS = tuple(t[0] for t in TLX)
TLX_WEIGHTS = {t[0]: t[5] for t in TLX}
TLX_STEP = 5

DEFAULT_INTRO = (
    "A robot will carry out a plan. At each step, pick the action you expect it to do next; then you see what "
    "it did. The robot may explain itself. There are no right or wrong answers about you: we study the robot."
)
CONSENT = (
    "This is a study of how robots explain their plans. It takes about 10 minutes. You stay anonymous: we ask "
    "for no name and no e-mail; you get a random code to resume with. Your answers are stored with the time "
    "they were given. You may stop at any time."
)
KEYS = {"name", "title", "robot_domain", "robot_problem", "human_domain", "human_problem", "plan", "explicability",
        "conditions", "participants_per_condition", "seed", "min_steps", "intro", "consent", "phrases", "picture"}


@dataclass(frozen=True)
class Study:
    """One study; file paths are absolute (read relative to the YAML file)."""

    name: str
    robot_domain: str
    robot_problem: str
    human_domain: str | None = None
    human_problem: str | None = None
    plan: str | None = None
    explicability: str = "tie-robust"
    conditions: tuple[str, ...] = ("oeg", "mce")
    participants_per_condition: int = 10
    seed: int = 0
    min_steps: int = 4
    title: str = "How does a robot explain its plan?"
    intro: str = DEFAULT_INTRO
    consent: str = CONSENT
    phrases: str | None = None
    picture: dict[str, Any] = field(default_factory=dict, hash=False, compare=False)

    @property
    def slots(self) -> int:
        return len(self.conditions) * self.participants_per_condition

    def assignment(self) -> tuple[str, ...]:
        """The condition of each participant slot, in order (permuted blocks, seeded)."""
        rng = random.Random(f"oeg-study:{self.name}:{self.seed}")
        order: list[str] = []
        for _ in range(self.participants_per_condition):
            block = list(self.conditions)
            rng.shuffle(block)
            order.extend(block)
        return tuple(order)

    def to_json(self) -> dict[str, Any]:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


def load_study(path: str | Path) -> Study:
    """Read and check a study file; UsageError naming the file and the field at fault."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as err:
        raise UsageError(f"cannot read study {path}: {err.strerror or err}") from None
    except yaml.YAMLError as err:
        raise UsageError(f"study {path} is not valid YAML: {err}") from None
    try:
        return study_from(data, path.resolve().parent)
    except UsageError as err:
        raise err.with_context(f"study {path}") from None


def study_from(data: Any, base: Path) -> Study:
    if not isinstance(data, dict):
        raise UsageError("a study is a mapping of fields (name, robot_domain, robot_problem, conditions, ...)")
    unknown = sorted(set(data) - KEYS)
    if unknown:
        raise UsageError(f"unknown field(s) {', '.join(unknown)}; known: {', '.join(sorted(KEYS))}")
    for key in ("name", "robot_domain", "robot_problem"):
        if not isinstance(data.get(key), str) or not data[key]:
            raise UsageError(f"field {key} is required (a string)")

    def file(key: str) -> str | None:
        value = data.get(key)
        if value is None:
            return None
        p = (base / str(value)).resolve()
        if not p.is_file():
            raise UsageError(f"{key}: no file {p}")
        return str(p)

    conditions = data.get("conditions", ["oeg", "mce"])
    if not isinstance(conditions, list) or not conditions or len(set(conditions)) != len(conditions):
        raise UsageError("conditions must be a non-empty list without repeats")
    for c in conditions:
        if c not in CONDITIONS:
            raise UsageError(f"unknown condition {c!r}; choose from {', '.join(CONDITIONS)}")
    mode = data.get("explicability", "tie-robust")
    if mode not in MODES:
        raise UsageError(f"explicability must be one of {', '.join(MODES)}, not {mode!r}")
    ints: dict[str, int] = {}
    for key, default, low in (("participants_per_condition", 10, 1), ("seed", 0, None), ("min_steps", 4, 0)):
        value = data.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or (low is not None and value < low):
            raise UsageError(f"{key} must be an integer{'' if low is None else f' of at least {low}'}, not {value!r}")
        ints[key] = value
    texts = {k: str(data[k]).strip() for k in ("title", "intro", "consent") if data.get(k)}
    picture = data.get("picture") or {}
    if not isinstance(picture, dict):
        raise UsageError("picture must be a mapping (places, links, attach)")
    robot_domain, robot_problem = file("robot_domain"), file("robot_problem")
    assert robot_domain is not None and robot_problem is not None
    return Study(name=str(data["name"]), robot_domain=robot_domain, robot_problem=robot_problem,
                 human_domain=file("human_domain"), human_problem=file("human_problem"), plan=file("plan"),
                 explicability=mode, conditions=tuple(conditions), phrases=file("phrases"), picture=picture,
                 participants_per_condition=ints["participants_per_condition"], seed=ints["seed"],
                 min_steps=ints["min_steps"], **texts)
