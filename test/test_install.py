"""A pip install carries the package's data to share/oeg_ros, and the installed package finds it there.

The source tree is copied (without .venv and .git) and installed with pip
into a fresh virtual environment that has none of the source tree on its
path, so what the installed code finds can only be what setup.py installed.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SKIP = shutil.ignore_patterns(".git", ".venv", "build", "install", "log", "__pycache__", "*.egg-info", ".*_cache")

PROBE = """
import json
from oeg_ros.resources import demo_dir, find_share, rovers_dir
print(json.dumps({"rovers": str(rovers_dir()), "config": str(demo_dir()),
                  "schemas": str(find_share("msg_schemas", "plan.json"))}))
"""


def installed_here() -> list[str]:
    """The files of the oeg_ros distribution installed in the environment running the tests."""
    try:
        return sorted(str(f) for f in metadata.distribution("oeg_ros").files or ())
    except metadata.PackageNotFoundError:
        return []


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, str]]:
    before = installed_here()
    base = tmp_path_factory.mktemp("install")
    src, env = base / "src", base / "venv"
    shutil.copytree(ROOT, src, ignore=SKIP)
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(env)], check=True, timeout=120)
    # --python: pip installs into (and only looks at) the fresh environment;
    # with --prefix it would also uninstall this environment's oeg_ros.
    pip = subprocess.run([sys.executable, "-m", "pip", "--python", str(env / "bin" / "python"), "install", "-q",
                          "--no-deps", str(src)], capture_output=True, text=True, timeout=600)
    assert pip.returncode == 0, pip.stderr[-2000:]
    assert installed_here() == before, "installing elsewhere changed this environment's oeg_ros"
    shutil.rmtree(src)  # nothing may be found in the copy that was installed from
    probe = subprocess.run([str(env / "bin" / "python"), "-c", PROBE], capture_output=True, text=True,
                           cwd=base, timeout=120)
    assert probe.returncode == 0, probe.stderr
    return env / "share" / "oeg_ros", json.loads(probe.stdout)


def test_installed_package_finds_the_rover_pair_config_and_schemas_in_its_share_folder(
    installed: tuple[Path, dict[str, str]],
) -> None:
    share, found = installed
    assert found == {"rovers": str(share / "data" / "rovers"), "config": str(share / "config"),
                     "schemas": str(share / "msg_schemas")}


@pytest.mark.parametrize("folder, pattern", [("data/rovers", "*"), ("msg_schemas", "*.json"), ("config", "*")])
def test_every_shipped_data_file_is_installed_unchanged(installed: tuple[Path, dict[str, str]], folder: str,
                                                        pattern: str) -> None:
    share, _ = installed
    shipped = sorted(p.name for p in (ROOT / folder).glob(pattern))
    assert shipped, f"nothing shipped in {folder}"
    assert sorted(p.name for p in (share / folder).iterdir()) == shipped
    for name in shipped:
        assert (share / folder / name).read_bytes() == (ROOT / folder / name).read_bytes(), f"{folder}/{name}"
