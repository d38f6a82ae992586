"""The study's database: one SQLite file (WAL) holding the study, its scenario, the participants and every answer.

Every answer is its own transaction, committed before the server replies,
so an answer the participant saw acknowledged survives the server being
killed or the machine losing power (``synchronous=FULL``). A participant
answers each question once (a UNIQUE key, not a check in Python that two
requests could both pass), and is identified by a random code only: no
name, no e-mail, nothing that ties a row to a person.
"""

from __future__ import annotations

import json
import secrets
import sqlite3
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from oeg_ros.core.errors import UsageError

ALPHABET = "ABCDEFGHJKLMNPQRSTUVWXYZ23456789"  # no 0/O, 1/I: a code is read aloud or copied by hand
SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS participants (
    code TEXT PRIMARY KEY, slot INTEGER NOT NULL UNIQUE, condition TEXT NOT NULL,
    created REAL NOT NULL, finished REAL);
CREATE TABLE IF NOT EXISTS answers (
    id INTEGER PRIMARY KEY, code TEXT NOT NULL REFERENCES participants(code), kind TEXT NOT NULL,
    item TEXT NOT NULL, value TEXT NOT NULL, t REAL NOT NULL, UNIQUE (code, kind, item));
"""


class StudyFull(UsageError):
    """Every participant slot of the study is taken."""


class AlreadyAnswered(UsageError):
    """The participant answered this question before (answers cannot be changed)."""


@dataclass(frozen=True)
class Participant:
    code: str
    slot: int
    condition: str
    created: float
    finished: float | None


@dataclass(frozen=True)
class Answer:
    code: str
    kind: str  # consent | intro | shown | predict | tlx | comment
    item: str  # the step (predict, shown), the TLX item, or ""
    value: Any  # JSON
    t: float  # seconds since the epoch, the server's clock when stored


def new_code() -> str:
    raw = "".join(secrets.choice(ALPHABET) for _ in range(10))
    return f"{raw[:5]}-{raw[5:]}"


class Store:
    """One study database; safe to share between threads (one connection, one lock)."""

    def __init__(self, path: str | Path, clock: Callable[[], float] = time.time) -> None:
        self.path, self.clock = Path(path), clock
        try:
            self.db = sqlite3.connect(str(self.path), check_same_thread=False, isolation_level=None, timeout=30)
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=FULL")
            self.db.execute("PRAGMA foreign_keys=ON")
            self.db.executescript(SCHEMA)
        except sqlite3.DatabaseError as err:
            raise UsageError(f"{self.path} is not a study database: {err}") from None
        self._lock = threading.Lock()

    def close(self) -> None:
        with self._lock:
            self.db.close()

    # -- the study and its scenario ----------------------------------------------------
    def get_meta(self, key: str) -> Any:
        with self._lock:
            row = self.db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return None if row is None else json.loads(row[0])

    def set_meta(self, items: dict[str, Any]) -> None:
        with self._lock:
            self.db.execute("BEGIN IMMEDIATE")
            try:
                self.db.executemany("INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)",
                                    [(k, json.dumps(v)) for k, v in items.items()])
                self.db.execute("COMMIT")
            except BaseException:
                self.db.execute("ROLLBACK")
                raise

    # -- participants ------------------------------------------------------------------
    def join(self, assignment: Sequence[str]) -> Participant:
        """Give the next free slot to a new participant (with a fresh code); StudyFull when none is left."""
        with self._lock:
            self.db.execute("BEGIN IMMEDIATE")
            try:
                (used,) = self.db.execute("SELECT COUNT(*) FROM participants").fetchone()
                if used >= len(assignment):
                    raise StudyFull(f"the study is full: all {len(assignment)} participants have joined")
                p = Participant(new_code(), used, assignment[used], self.clock(), None)
                self.db.execute("INSERT INTO participants (code, slot, condition, created) VALUES (?, ?, ?, ?)",
                                (p.code, p.slot, p.condition, p.created))
                self.db.execute("COMMIT")
            except BaseException:
                self.db.execute("ROLLBACK")
                raise
        return p

    def participant(self, code: str) -> Participant | None:
        with self._lock:
            row = self.db.execute("SELECT code, slot, condition, created, finished FROM participants WHERE code = ?",
                                  (code,)).fetchone()
        return None if row is None else Participant(*row)

    def participants(self) -> list[Participant]:
        with self._lock:
            rows = self.db.execute("SELECT code, slot, condition, created, finished FROM participants ORDER BY slot")
            return [Participant(*r) for r in rows.fetchall()]

    def finish(self, code: str, comment: str) -> float:
        """Store the comment and close the participant's study, in one transaction."""
        now = self.clock()
        with self._lock:
            self.db.execute("BEGIN IMMEDIATE")
            try:
                self._insert(code, "comment", "", comment, now)
                self.db.execute("UPDATE participants SET finished = ? WHERE code = ?", (now, code))
                self.db.execute("COMMIT")
            except BaseException:
                self.db.execute("ROLLBACK")
                raise
        return now

    # -- answers -----------------------------------------------------------------------
    def answer(self, code: str, kind: str, item: str, value: Any, once: bool = True) -> float:
        """Store one answer now and return its time; AlreadyAnswered when it was given before.

        ``once=False`` keeps the first record and ignores a repeat (the time a step was first shown).
        """
        now = self.clock()
        with self._lock:
            if once:
                self._insert(code, kind, item, value, now)
            else:
                self.db.execute("INSERT OR IGNORE INTO answers (code, kind, item, value, t) VALUES (?, ?, ?, ?, ?)",
                                (code, kind, item, json.dumps(value), now))
        return now

    def _insert(self, code: str, kind: str, item: str, value: Any, now: float) -> None:
        try:
            self.db.execute("INSERT INTO answers (code, kind, item, value, t) VALUES (?, ?, ?, ?, ?)",
                            (code, kind, item, json.dumps(value), now))
        except sqlite3.IntegrityError:
            what = f"{kind} {item}".strip()
            raise AlreadyAnswered(f"{what} was answered already; answers cannot be changed") from None

    def answers(self, code: str | None = None) -> list[Answer]:
        """Every answer (of one participant), in the order given."""
        sql = "SELECT code, kind, item, value, t FROM answers"
        with self._lock:
            rows = (self.db.execute(sql + " WHERE code = ? ORDER BY id", (code,)) if code is not None
                    else self.db.execute(sql + " ORDER BY id")).fetchall()
        return [Answer(c, k, i, json.loads(v), t) for c, k, i, v, t in rows]
