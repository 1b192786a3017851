"""The command line describes itself: version, a summary and an example per command, every option's default."""
from __future__ import annotations

import argparse
import re
import subprocess
import sys

import pytest

import srmgen
from srmgen import cli


def _commands(parser=None, path=("srmgen",)):
    """(path, parser) of every command and subcommand, the top level included."""
    parser = parser or cli.build_parser()
    yield path, parser
    for name, child in (parser.subcommands or {}).items():
        yield from _commands(child, (*path, name))


COMMANDS = list(_commands())


def test_version_matches_the_package(tmp_path):
    assert re.fullmatch(r"\d+\.\d+\.\d+\S*", srmgen.__version__)
    result = subprocess.run([sys.executable, "-m", "srmgen.cli", "--version"], capture_output=True, text=True,
                            cwd=tmp_path)
    assert result.returncode == 0
    assert result.stdout.strip() == f"srmgen {srmgen.__version__}"


def test_every_command_is_listed_with_an_example():
    # the walk reaches nested commands too (a command added later is checked without being listed here)
    assert {("srmgen",), ("srmgen", "run"), ("srmgen", "shapes", "show"), ("srmgen", "shapes", "import")} \
        <= {path for path, _ in COMMANDS}
    for path, parser in COMMANDS:
        text = parser.format_help()
        assert parser.description and parser.description.endswith("."), path
        assert "\n".join(parser.description.splitlines()) in text, path
        example = re.search(r"example:\n  (srmgen .*)", text)
        assert example, path
        # the example calls this very command (the top level's may call any)
        assert example.group(1).startswith(" ".join(path)), (path, example.group(1))


@pytest.mark.parametrize("path, parser", COMMANDS[1:], ids=[" ".join(p[1:]) for p, _ in COMMANDS[1:]])
def test_every_option_has_help_and_its_default(path, parser):
    formatter = parser._get_formatter()
    for action in parser._actions:
        if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        assert action.help, (path, action.dest)
        shown = formatter._expand_help(action)
        if action.default not in (None, False):
            default = f"{action.default:g}" if isinstance(action.default, float) else str(action.default)
            assert default in shown, (path, action.dest, shown)
            assert "default" in shown, (path, action.dest, shown)


@pytest.mark.parametrize("args, field", [
    (["stress", "--d", "5"], "--d"),
    (["shapes", "show", "--spheres"], "--spheres"),
    (["frobnicate"], "command"),
])
def test_usage_errors_have_one_prefix(tmp_path, args, field):
    result = subprocess.run([sys.executable, "-m", "srmgen.cli", *args], capture_output=True, text=True,
                            cwd=tmp_path)
    assert result.returncode == 2
    line, = result.stderr.splitlines()
    assert line.startswith(f"srmgen: error: {field}: "), line
    assert "srmgen: error: srmgen" not in line
