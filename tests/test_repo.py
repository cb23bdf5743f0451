"""The repository is self-contained: no tracked file names a path outside it.

A clone has nothing beside it, so a link to a sibling folder or an absolute path of one machine
is a broken link, a test that skips or a benchmark that fails for everyone else.
"""

from __future__ import annotations

import re
import subprocess

from conftest import ROOT

# Spelled in pieces so that this file does not match itself.
OUTSIDE = ("../" + "shared", "/" + "work/", "/" + "home/", "/" + "Users/", "/" + "root/")


def test_no_tracked_file_names_a_path_outside_the_repository() -> None:
    args = ["git", "-C", str(ROOT), "grep", "-n", "-I", "-F"]
    for pattern in OUTSIDE:
        args += ["-e", pattern]
    found = subprocess.run(args, capture_output=True, text=True)
    assert found.returncode in (0, 1), found.stderr  # 1: no match; more is not a git checkout
    assert found.stdout == "", "paths outside the repository:\n" + found.stdout


def test_every_relative_link_in_the_docs_resolves() -> None:
    """Links and images in the tracked Markdown point at files the repository holds."""
    names = subprocess.run(["git", "-C", str(ROOT), "ls-files", "*.md"], capture_output=True,
                           text=True, check=True).stdout.split()
    broken = []
    for name in names:
        page = ROOT / name
        for target in re.findall(r"\]\(([^)\s#]+)(?:#[^)]*)?\)", page.read_text()):
            if "://" in target or target.startswith("mailto:"):
                continue
            if not (page.parent / target).exists():
                broken.append(f"{name}: {target}")
    assert not broken, "broken links:\n" + "\n".join(broken)
