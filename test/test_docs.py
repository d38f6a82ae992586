"""The documentation site builds with ``mkdocs build --strict``: no broken link, missing anchor or page off the nav.

Strict mode turns every warning into a failure, and mkdocs.yml's
``validation`` settings make those three warnings; the second test proves it
on a copy of the docs with one broken link. The build runs as a user runs it
(the ``mkdocs`` command of this environment) into a temporary folder.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MKDOCS = Path(sys.executable).with_name("mkdocs")


def build(root: Path, site: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}  # Material's banner about its successor, not a warning
    return subprocess.run([str(MKDOCS), "build", "--strict", "--site-dir", str(site)], cwd=root, env=env,
                          capture_output=True, text=True, timeout=300)


def copy_docs(dst: Path) -> Path:
    shutil.copy(ROOT / "mkdocs.yml", dst / "mkdocs.yml")
    shutil.copytree(ROOT / "docs", dst / "docs")
    return dst


def test_the_site_builds_in_strict_mode_with_every_page_in_the_nav(tmp_path: Path) -> None:
    result = build(ROOT, tmp_path / "site")
    assert result.returncode == 0, result.stderr
    for page in ("index", "cli", "ros", "plansys2", "semantics", "benchmarks", "security", "development"):
        built = tmp_path / "site" / ("index.html" if page == "index" else f"{page}/index.html")
        assert built.is_file(), page
    # The data files are copied as they are, for the pages' links.
    assert (tmp_path / "site" / "bench" / "rovers-oeg-mce.txt").is_file()


@pytest.mark.parametrize("bad", [
    "[a page that does not exist](nowhere.md)",
    "[an anchor that does not exist](ros.md#no-such-section)",
])
def test_strict_mode_fails_on_a_broken_link(tmp_path: Path, bad: str) -> None:
    root = copy_docs(tmp_path)
    page = root / "docs" / "cli.md"
    page.write_text(page.read_text() + f"\n\nSee {bad}.\n")
    result = build(root, tmp_path / "site")
    assert result.returncode != 0
    target = bad.split("(")[1].rstrip(")")
    assert target.split("#")[-1] in result.stderr, result.stderr


def test_strict_mode_fails_on_a_page_left_out_of_the_nav(tmp_path: Path) -> None:
    root = copy_docs(tmp_path)
    (root / "docs" / "orphan.md").write_text("# An orphan\n")
    result = build(root, tmp_path / "site")
    assert result.returncode != 0
    assert "orphan.md" in result.stderr, result.stderr


def test_every_file_the_pages_name_exists() -> None:
    """A path in backticks (``oeg_ros/human/web.py``, ``human/observer.py``) names a file of the repository."""
    bases = [ROOT, ROOT / "oeg_ros", ROOT / "test", ROOT / "docs", ROOT / "docs" / "results"]
    pattern = re.compile(r"`([\w./-]+/[\w.-]+\.(?:py|pddl|yaml|xml|json|md|txt|png|jsonl))`")
    missing = []
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for path in pattern.findall(page.read_text()):
            if not any((base / path).exists() for base in bases):
                missing.append((page.name, path))
    assert not missing


def test_every_link_of_the_readme_names_a_file_of_the_repository() -> None:
    """The README is read on the forge, not in the site: its relative links must still land."""
    text = (ROOT / "README.md").read_text()
    targets = [t for t in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text) if "://" not in t]
    assert targets
    assert [t for t in targets if not (ROOT / t).exists()] == []
