"""Shared helpers of the study tests (no tests here): the tiny scenario as a study, served in-process."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import yaml
from conftest import checking_oracle
from test_ros_support import write_tiny

from oeg_ros.human.guard import Guard
from oeg_ros.human.study.config import Study, load_study
from oeg_ros.human.study.scenario import load_or_build
from oeg_ros.human.study.server import StudyApp, StudyServer
from oeg_ros.human.study.store import Store

# The tiny rover: 5 steps; OEG explains before steps 0 and 3, MCE and MME both features up front.
TINY_PLAN_TEXT = ["(move rover0 w0 w1)", "(calibrate rover0 cam0 w1)", "(take_image rover0 cam0 w1)",
                  "(move rover0 w1 w0)", "(communicate rover0 w1 w0)"]


def write_study(dir_: Path, **fields: Any) -> Path:
    files = write_tiny(dir_)
    data = {"name": "tiny", "robot_domain": files["robot_domain"], "robot_problem": files["robot_problem"],
            "human_domain": files["human_domain"], "conditions": ["oeg", "mce"], "participants_per_condition": 2,
            "seed": 7, "intro": "A tiny rover.", **fields}
    path = dir_ / "study.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@contextmanager
def serving(study: Study | Path, db: Path, answers_per_s: float = 1000.0, **guard: Any) -> Iterator[StudyServer]:
    """Serve the study on 127.0.0.1 (any port) from a thread; the scenario by the reference planner."""
    if isinstance(study, Path):
        study = load_study(study)
    store = Store(db)
    scenario = load_or_build(study, store, checking_oracle)
    server = StudyServer(StudyApp(study, scenario, store, Guard("127.0.0.1", 0, **guard), answers_per_s),
                         "127.0.0.1", 0)
    server.start()
    try:
        yield server
    finally:
        server.stop()
        store.close()
