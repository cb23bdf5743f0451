"""`termphong --help` lists the sub-commands of one table (cli.args.COMMANDS), one line each,
each with its own `--help`; `termphong --version`; the viewer's own form is parsed as before."""

from __future__ import annotations

import tomllib
from importlib import metadata

import pytest

from conftest import ROOT
from termphong.cli import args, main
from test_cli import assert_user_error, run

PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
HEADER = "commands (termphong COMMAND --help for its options):"


def commands_block(help_text: str) -> list[str]:
    """The lines after the commands header, up to the blank line that ends them."""
    lines = help_text.splitlines()
    start = lines.index(HEADER) + 1
    end = lines.index("", start)
    return lines[start:end]


def test_help_lists_every_command_on_one_line():
    proc = run("--help")
    assert proc.returncode == 0 and proc.stderr == ""
    assert proc.stdout.startswith("usage: termphong [SCENE|MESH] [options]\n"
                                  "       termphong COMMAND [options]\n")
    block = commands_block(proc.stdout)
    assert [line.split()[0] for line in block] == list(args.COMMANDS)
    column = block[0].index(args.COMMANDS[next(iter(args.COMMANDS))].summary)
    for line, (name, command) in zip(block, args.COMMANDS.items(), strict=True):
        assert line == f"  {name:<{column - 2}}{command.summary}"  # aligned, not wrapped
        assert len(line) < 80
    assert "--shader SHADER" in proc.stdout and "--export-size WxH" in proc.stdout  # the viewer


@pytest.mark.parametrize("name", list(args.COMMANDS))
def test_each_command_has_its_own_help(name):
    proc = run(name, "--help")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"usage: termphong {name} ")
    assert HEADER not in proc.stdout


def test_version_is_the_distributions():
    proc = run("--version")
    assert proc.returncode == 0 and proc.stderr == ""
    assert proc.stdout == f"termphong {metadata.version('termphong')}\n"
    assert metadata.version("termphong") == PYPROJECT["version"]


def test_version_without_metadata_reads_the_source_tree(monkeypatch, tmp_path):
    def missing(name):
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(metadata, "version", missing)
    assert args.version() == PYPROJECT["version"]  # run from src/ without installing
    other = tmp_path / "pyproject.toml"
    other.write_text('[project]\nname = "other"\nversion = "9.9"\n')
    assert args.version(other) == "unknown"  # another project's file is not ours
    assert args.version(tmp_path / "none.toml") == "unknown"


def test_a_new_command_joins_by_one_entry(monkeypatch, capsys):
    monkeypatch.setitem(args.COMMANDS, "hello", args.Command("Say hello back",
                                                             f"{__name__}:_hello"))
    HELLOS.clear()
    assert main.main(["hello", "a", "--b"]) == 7 and HELLOS == [["a", "--b"]]
    assert main.main(["--help"]) == 0
    assert commands_block(capsys.readouterr().out)[-1].split(None, 1) == ["hello",
                                                                         "Say hello back"]


def test_every_entry_names_a_function():
    for command in args.COMMANDS.values():
        assert callable(command.function()), command.target


def test_the_viewer_form_is_parsed_as_before():
    parsed = vars(args.viewer_parser().parse_args(["mix", "--shader", "flat", "--fps", "20"]))
    assert parsed["scene"] == "mix" and parsed["shader"] == "flat" and parsed["fps"] == 20
    assert "version" not in parsed
    assert vars(args.viewer_parser().parse_args([]))["scene"] is None
    assert_user_error(run("--fps", "0"), "termphong: argument --fps: must be a positive number")
    assert_user_error(run("nope-scene"), 'no such file or bundled scene "nope-scene"')


HELLOS: list[list[str]] = []


def _hello(argv: list[str]) -> int:
    """The command the joining test registers."""
    HELLOS.append(argv)
    return 7
