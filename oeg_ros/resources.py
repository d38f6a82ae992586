"""Find the package's data (config/, msg_schemas/, data/rovers/) in a source tree, a pip install or an ament install.

The same code must run from a checkout (files beside the package), from
``pip install`` (setup.py puts them in ``<prefix>/share/oeg_ros``) and from
``colcon build`` (ament's share directory), so every lookup tries those
places in that order and takes the first that holds a known file.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROVERS_ENV = "OEG_ROVERS_DIR"  # overrides where the rover benchmark pair is read from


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


def rovers_dir() -> Path:
    """Return the rover benchmark data: $OEG_ROVERS_DIR if set, else the shipped data/rovers."""
    env = os.environ.get(ROVERS_ENV)
    if env:
        return Path(env)
    return find_share("data/rovers", "oeg-robot-domain.pddl") or share_candidates("data/rovers")[0]
