"""Killing a real ``oeg study serve`` process mid-study loses no acknowledged answer.

The server runs as its own process (the real command, the real planner for
the tiny scenario); participants answer over HTTP from a thread while the
test sends SIGKILL. Every answer the server acknowledged must be in the
database, and a restarted server resumes each participant after it.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from study_support import write_study

from oeg_ros.human.study.config import TLX_ITEMS
from oeg_ros.human.study.store import Store

ROOT = Path(__file__).resolve().parents[1]


@contextmanager
def server(study: Path, db: Path, log: Path) -> Iterator[tuple[subprocess.Popen[bytes], str]]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    with log.open("wb") as out:
        proc = subprocess.Popen([sys.executable, "-m", "oeg_ros", "study", "serve", str(study), "--db", str(db),
                                 "--port", "0"], stdout=out, stderr=subprocess.STDOUT, env=env,
                                start_new_session=True)
    try:
        deadline = time.monotonic() + 600
        while time.monotonic() < deadline:
            found = re.search(r"serving at (http://127\.0\.0\.1:\d+/)", log.read_text(errors="replace"))
            if found:
                break
            assert proc.poll() is None, f"the server ended early:\n{log.read_text()}"
            time.sleep(0.2)
        else:
            raise AssertionError(f"the server did not start:\n{log.read_text()}")
        yield proc, found.group(1)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)


def post(base: str, name: str, body: dict[str, Any]) -> dict[str, Any]:
    req = urllib.request.Request(f"{base}api/{name}", data=json.dumps(body).encode(),
                                 headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=30) as r:
        return dict(json.loads(r.read()))


def test_sigkill_mid_study_loses_no_acknowledged_answer_and_participants_resume(tmp_path: Path) -> None:
    study, db = write_study(tmp_path, participants_per_condition=10), tmp_path / "db.sqlite"
    acked: list[tuple[str, str, str, Any]] = []  # (code, kind, item, value) of every 200 reply
    stop = threading.Event()

    def participants(base: str) -> None:
        try:
            while not stop.is_set():
                state = post(base, "join", {"consent": True})
                code = state["code"]
                acked.append((code, "consent", "", True))
                state = post(base, "intro", {"code": code})
                acked.append((code, "intro", "", True))
                while state["phase"] == "task":
                    k, choice = state["step"], state["options"][-1]
                    state = post(base, "predict", {"code": code, "step": k, "choice": choice})["state"]
                    acked.append((code, "predict", str(k), choice))
                for item in TLX_ITEMS:
                    post(base, "tlx", {"code": code, "item": item, "value": 45})
                    acked.append((code, "tlx", item, 45))
        except (urllib.error.URLError, ConnectionError, OSError):
            return  # the server is gone

    with server(study, db, tmp_path / "serve.log") as (proc, base):
        worker = threading.Thread(target=participants, args=(base,))
        worker.start()
        deadline = time.monotonic() + 300
        while len(acked) < 25 and time.monotonic() < deadline and worker.is_alive():
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGKILL)  # mid-answer, most likely: the worker never pauses
        proc.wait(timeout=60)
        stop.set()
        worker.join(timeout=60)
    assert len(acked) >= 25, (tmp_path / "serve.log").read_text()

    store = Store(db)
    stored = {(a.code, a.kind, a.item): a.value for a in store.answers()}
    store.close()
    missing = [a for a in acked if stored.get(a[:3], "missing") != a[3]]
    assert missing == [], "every acknowledged answer survives SIGKILL"
    assert len(stored) >= len(acked)

    last = acked[-1][0]
    with server(study, db, tmp_path / "again.log") as (_, base):
        state = post(base, "state", {"code": last})
    mine = [a for a in acked if a[0] == last]
    predicted = sum(a[1] == "predict" for a in mine)
    rated = sum(a[1] == "tlx" for a in mine)
    at_least = ("comment" if rated == len(TLX_ITEMS) else "tlx" if predicted == 5 else
                "task" if any(a[1] == "intro" for a in mine) else "intro")
    rank = ["intro", "task", "tlx", "comment", "done"]
    assert rank.index(state["phase"]) >= rank.index(at_least), (state, mine)
    if state["phase"] == "task":
        assert state["step"] >= predicted, "the participant resumes after the last acknowledged answer"
