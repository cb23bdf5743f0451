"""Every shell command in the README runs as written from a fresh clone, with exit status 0.

The commands are the lines of the README's fenced `sh` (or `shell`, `bash`, `console`) blocks;
fences marked `text` hold usage synopses, not commands. Two kinds of line are not run:

- install lines, which start with `pip`: the test runs the termphong already installed (and the
  README's install lines go on to open the viewer, which needs a terminal, or the whole suite);
- lines whose comment says "not run by tests/test_readme.py" (the full benchmark takes minutes).

The clone is of HEAD of the repository this file lives in: commit before running it.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT

SHELL_FENCES = ("sh", "shell", "bash", "console")
NOT_RUN = "not run by tests/test_readme.py"
FENCE = re.compile(r"^```([\w-]*)[^\n]*\n(.*?)^```", re.MULTILINE | re.DOTALL)


def readme_commands(text: str) -> list[str]:
    """The commands to run, in README order, continuation lines joined."""
    commands = []
    for lang, body in FENCE.findall(text):
        if lang not in SHELL_FENCES:
            continue
        for line in body.replace("\\\n", " ").splitlines():
            line = line.strip()
            if lang == "console":
                if not line.startswith("$ "):
                    continue  # output shown after a prompt line
                line = line[2:].strip()
            if not line or line.startswith("#") or NOT_RUN in line:
                continue
            if line.split()[0] == "pip":
                continue
            commands.append(line)
    return commands


COMMANDS = readme_commands((ROOT / "README.md").read_text())


def test_readme_extraction_rule() -> None:
    text = ("```sh\npip install . && termphong\n# a comment\ntermphong a \\\n  --b\n"
            f"termphong bench  # slow ({NOT_RUN})\n```\n"
            "```text\ntermphong [SCENE]\n```\n"
            "```console\n$ termphong shaders\nflat  face\n```\n")
    assert readme_commands(text) == ["termphong a    --b", "termphong shaders"]
    assert COMMANDS, "the README has no shell command the test runs"


@pytest.fixture(scope="module")
def clone(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh clone of HEAD: only what the repository holds, nothing beside it."""
    dest = tmp_path_factory.mktemp("readme") / "termphong"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(dest)], check=True)
    return dest


@pytest.mark.parametrize("command", COMMANDS,
                         ids=[" ".join(shlex.split(c, comments=True)) for c in COMMANDS])
def test_readme_command_runs_in_a_fresh_clone(clone: Path, command: str) -> None:
    env = dict(os.environ)
    # `termphong` and `python` of the interpreter running the tests, before any other on PATH
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    done = subprocess.run(command, shell=True, cwd=clone, env=env, stdin=subprocess.DEVNULL,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, (
        f"{shlex.quote(command)} exited {done.returncode}\n{done.stderr[-2000:]}")
