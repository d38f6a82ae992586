"""One exception hierarchy for everything the package rejects.

Every error names its cause; callers that re-raise add context (a file name,
a step) with :func:`OegError.with_context` so the message a user finally sees
says where the problem is, as Fast Downward does for parse errors.
"""

from __future__ import annotations

from enum import IntEnum


class OegError(Exception):
    """Base of every error this package raises on purpose."""

    def __init__(self, message: str, *, context: str | None = None) -> None:
        self.reason = message
        self.context = context
        super().__init__(f"{context}: {message}" if context else message)

    def with_context(self, context: str) -> OegError:
        """Return a copy of this error whose message starts with ``context``."""
        outer = f"{context}: {self.context}" if self.context else context
        err = type(self)(self.reason, context=outer)
        err.__cause__ = self
        return err


class ModelError(OegError):
    """A PDDL file is missing, malformed, unsupported, or the pair mismatches."""


class PlanError(OegError):
    """A robot plan is malformed, invalid in M^R, or not optimal there."""


class PlannerError(OegError):
    """The planner timed out, crashed or could not be run."""

    def __init__(self, message: str, *, context: str | None = None, timeout: bool = False) -> None:
        super().__init__(message, context=context)
        self.timeout = timeout

    def with_context(self, context: str) -> PlannerError:
        outer = f"{context}: {self.context}" if self.context else context
        err = PlannerError(self.reason, context=outer, timeout=self.timeout)
        err.__cause__ = self
        return err


class MessageError(OegError):
    """A ROS message payload is not valid JSON or does not match its schema."""


class UsageError(OegError):
    """A request names something that does not exist: a strategy, a planner, a mode, a bad number."""


class Exit(IntEnum):
    """Named exit codes of the ``oeg`` command and of every node: other tools rely on these numbers."""

    OK = 0
    FAILURE = 1  # the job ran but its outcome is negative (e.g. demo surprises)
    USAGE = 2
    BAD_MODEL = 3
    BAD_PLAN = 4
    PLANNER = 5
    INTERRUPTED = 130  # Ctrl-C: 128 + SIGINT, as shells report it


def exit_code(err: OegError) -> Exit:
    """Map an error to its named exit code (the one mapping the CLI and the nodes share)."""
    if isinstance(err, ModelError):
        return Exit.BAD_MODEL
    if isinstance(err, PlanError):
        return Exit.BAD_PLAN
    if isinstance(err, PlannerError):
        return Exit.PLANNER
    return Exit.USAGE
