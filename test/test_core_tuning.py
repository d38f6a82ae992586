"""Tuning reads as tuning: no measured seconds in the comments and docstrings of the core and the planners.

One machine's figures go stale and read like semantics; they live in
docs/bench/tuning.md, and the code says what each constant trades off.
"""

from __future__ import annotations

import io
import re
import tokenize
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent / "oeg_ros"
FIGURE = re.compile(r"(?<![\w.{])~?\d+(\.\d+)?(-\d+(\.\d+)?)? ?(s|ms)\b")


def _prose(path: Path) -> list[tuple[int, str]]:
    """Comments and plain (not f-) string literals of a module, with their line numbers."""
    out = []
    for tok in tokenize.generate_tokens(io.StringIO(path.read_text()).readline):
        if tok.type == tokenize.COMMENT or (tok.type == tokenize.STRING and not tok.string.lstrip("rbRB")
                                            .lower().startswith("f")):
            out.append((tok.start[0], tok.string))
    return out


def test_no_measured_seconds_in_core_or_planner_prose() -> None:
    found = [f"{path.relative_to(ROOT.parent)}:{line}: {FIGURE.search(text).group(0)}"  # type: ignore[union-attr]
             for sub in ("core", "planners") for path in sorted((ROOT / sub).glob("*.py"))
             for line, text in _prose(path) if FIGURE.search(text)]
    assert found == [], "figures belong in docs/bench/tuning.md"


def test_the_figure_pattern_sees_what_it_is_for() -> None:
    assert FIGURE.search("takes 1.7 s while") and FIGURE.search("in 4 ms,") and FIGURE.search("costs 0.3-1 s")
    assert not FIGURE.search("after {secs:g} s") and not FIGURE.search("p08s") and not FIGURE.search("SCOUT_S")
