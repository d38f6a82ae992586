"""Find the package's data (config/, msg_schemas/) in a source tree, a pip install or an ament install."""

from __future__ import annotations

import sys
from pathlib import Path


def share_candidates(sub: str) -> list[Path]:
    """Return where ``sub`` may live, best first: the source tree, ament's share, the prefix's share."""
    here = Path(__file__).resolve().parent
    candidates = [here.parent / sub]
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.append(Path(get_package_share_directory("oeg_ros")) / sub)
    except Exception:  # noqa: BLE001 - not an ament install
        pass
    candidates.append(Path(sys.prefix) / "share" / "oeg_ros" / sub)
    return candidates


def find_share(sub: str, marker: str) -> Path | None:
    """Return the first candidate folder for ``sub`` that holds ``marker``, or None."""
    for c in share_candidates(sub):
        if (c / marker).is_file():
            return c
    return None


def demo_dir() -> Path:
    """Return the shipped demo scenario: the source tree, else share/oeg_ros/config when installed."""
    return find_share("config", "demo_robot_domain.pddl") or share_candidates("config")[0]
