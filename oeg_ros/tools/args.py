"""Arguments shared by the ``oeg`` subcommands: a bad number is a usage error (exit 2) naming it."""

from __future__ import annotations

import argparse
import math
import sys
import time

from oeg_ros.planners.pddl_io import PLANNERS


def positive_float(text: str) -> float:
    """A number of seconds: finite and above zero (0 would time every planner call out at once)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid float value: {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be a number of seconds above 0, not {text!r}")
    return value


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid int value: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, not {text!r}")
    return value


def add_model_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot-domain", required=True, help="robot's PDDL domain (M^R)")
    p.add_argument("--robot-problem", required=True, help="robot's PDDL problem")
    p.add_argument("--human-domain", default=None, help="human's domain (default: the robot's)")
    p.add_argument("--human-problem", default=None, help="human's problem (default: the robot's)")


def add_planner_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--planner", choices=PLANNERS, default=PLANNERS[0])
    p.add_argument("--timeout", type=positive_float, default=600.0, help="seconds per planner call")
    p.add_argument("--jobs", type=positive_int, default=1, help="planner calls in parallel")


def progress_printer(enabled: bool):  # type: ignore[no-untyped-def]
    start = time.monotonic()

    def emit(msg: str) -> None:
        if enabled:
            print(f"[oeg {time.monotonic() - start:7.1f}s] {msg}", file=sys.stderr, flush=True)

    return emit
