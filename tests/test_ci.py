"""What `.ci/run` relies on: TERMPHONG_STRICT=1 turns a skip of the accuracy evidence into a
failure (tests/conftest.py), and the test command it runs is the README's, exactly."""

from __future__ import annotations

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from conftest import ROOT

TESTS = Path(__file__).resolve().parent

# Each kind of evidence skips here for want of its tool (PATH is empty, EGL is pointed at
# nothing), through the fixtures the suite uses; the last one skips for a reason of its own.
TINY = '''
import pytest

from sshbox import ssh_server_fixture
from termphong.bench import gl_oracle
from xvfb import xdisplay_fixture

xdisplay = xdisplay_fixture("xterm")
ssh_server = ssh_server_fixture()


@pytest.fixture
def need_gl():  # tests/test_oracle.py's, for one test
    ok, why = gl_oracle.available()
    if not ok:
        pytest.skip(f"no OpenGL oracle here: {why}")


def test_in_a_real_terminal(xdisplay):
    pass


def test_over_ssh(ssh_server):
    pass


def test_against_opengl(need_gl):
    pass


@pytest.mark.evidence
def test_in_tmux():
    pytest.skip("tmux is not installed")


def test_not_evidence():
    pytest.skip("nothing to compare with")
'''
EVIDENCE = ["test_in_a_real_terminal", "test_over_ssh", "test_against_opengl", "test_in_tmux"]


def outcomes(tmp_path: Path, strict: bool) -> dict[str, tuple[str, str]]:
    """{test name: (outcome, its report)} of TINY run in a pytest of its own with
    tests/conftest.py as a plugin, read back from the JUnit XML it writes; the outcome is
    "passed", "skipped", "failure" or "error"."""
    (tmp_path / "test_tiny.py").write_text(TINY)
    env = {k: v for k, v in os.environ.items() if k != "TERMPHONG_STRICT"}
    env.update(PATH="", GLCONTEXT_LINUX_LIBEGL=str(tmp_path / "no-libEGL.so.1"),
               PYTHONPATH=os.pathsep.join([str(TESTS), *sys.path]))
    if strict:
        env["TERMPHONG_STRICT"] = "1"
    xml = tmp_path / f"strict-{strict}.xml"
    proc = subprocess.run([sys.executable, "-m", "pytest", "-p", "conftest", "-p",
                           "no:cacheprovider", f"--junitxml={xml}", "test_tiny.py"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == (1 if strict else 0), proc.stdout[-3000:] + proc.stderr[-2000:]
    result = {}
    for case in ET.parse(xml).iter("testcase"):
        found = [c for c in case if c.tag in ("skipped", "failure", "error")]
        result[case.get("name")] = ((found[0].tag, f"{found[0].get('message')} {found[0].text}")
                                    if found else ("passed", ""))
    return result


def test_a_missing_tool_skips_evidence_by_default(tmp_path):
    result = outcomes(tmp_path, strict=False)
    assert {name: outcome for name, (outcome, _) in result.items()} == dict.fromkeys(
        [*EVIDENCE, "test_not_evidence"], "skipped")
    assert "not installed: Xvfb, xterm" in result["test_in_a_real_terminal"][1]
    assert "OpenSSH not installed" in result["test_over_ssh"][1]
    assert "no-libEGL.so.1 not loaded" in result["test_against_opengl"][1]


def test_strict_turns_the_evidence_skips_into_failures(tmp_path):
    result = outcomes(tmp_path, strict=True)
    assert result.pop("test_not_evidence")[0] == "skipped"
    # a fixture's skip fails its setup (an error); a skip in the test's body, a failure
    assert {name: outcome for name, (outcome, _) in result.items()} == {
        "test_in_a_real_terminal": "error", "test_over_ssh": "error",
        "test_against_opengl": "error", "test_in_tmux": "failure"}
    for name, (_, text) in result.items():
        assert "TERMPHONG_STRICT=1: evidence may not skip: " in text, name
    assert "not installed: Xvfb, xterm" in result["test_in_a_real_terminal"][1]
    assert "tmux is not installed" in result["test_in_tmux"][1]


def test_strict_fails_a_file_that_skips_whole(tmp_path):
    (tmp_path / "test_whole.py").write_text('import pytest\n\npytest.importorskip("nonesuch")\n')
    env = dict(os.environ, TERMPHONG_STRICT="1",
               PYTHONPATH=os.pathsep.join([str(TESTS), *sys.path]))
    proc = subprocess.run([sys.executable, "-m", "pytest", "-p", "conftest", "-p",
                           "no:cacheprovider", "test_whole.py"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stdout  # interrupted: an error during collection
    assert "TERMPHONG_STRICT=1: test_whole.py may not skip whole: could not import 'nonesuch'" \
        in proc.stdout


def readme_test_command() -> str:
    lines = (ROOT / "README.md").read_text().splitlines()
    return lines[lines.index("# install and run the tests") + 1]


def test_ci_runs_the_readmes_test_command_exactly():
    command = readme_test_command()
    assert command.startswith("pip install ") and command.endswith("python -m pytest")
    script = (ROOT / ".ci" / "run").read_text().splitlines()
    assert command in script
    assert "export TERMPHONG_STRICT=1" in script


@pytest.mark.parametrize("name", [".ci/run"])
def test_ci_script_is_valid_bash(name):
    assert subprocess.run(["bash", "-n", str(ROOT / name)]).returncode == 0
