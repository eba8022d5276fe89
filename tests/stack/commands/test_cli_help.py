"""`stack <cmd> --help` explains itself: a one-line description, every option's default
(switches aside), and an example that parses; `stack --version` names the version."""

from __future__ import annotations

import argparse
import importlib.metadata
import shlex

import pytest

from stack.cli import build_parser, main
from stack.commands.common import has_default


def _parsers(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()):
    """Every parser below `parser` (nested subcommands too), with its command words."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield path + (name,), sub
                yield from _parsers(sub, path + (name,))


PARSERS = list(_parsers(build_parser()))


def test_every_command_is_walked():
    names = {" ".join(p) for p, _ in PARSERS}
    assert {"train", "review", "data export", "data import", "serve-policy"} <= names


@pytest.mark.parametrize("words, parser", PARSERS, ids=[" ".join(p) for p, _ in PARSERS])
def test_help_has_description_defaults_and_an_example(words, parser):
    text = parser.format_help()
    desc = parser.description or ""
    assert desc and "\n" not in desc and desc in text, f"stack {' '.join(words)}: description"
    formatter = parser._get_formatter()
    for action in parser._actions:
        if action.option_strings and action.help is not argparse.SUPPRESS:
            assert action.help, f"{action.option_strings[0]} has no help"
        if has_default(action):
            shown = formatter._expand_help(action)
            assert "default" in shown.lower(), f"{action.option_strings[0]}: {shown!r}"
            if "%(default)" in formatter._get_help_string(action):
                assert str(action.default) in shown
    lines = (parser.epilog or "").splitlines()
    assert lines and lines[0] == "example:", f"stack {' '.join(words)}: no example"
    examples = [shlex.split(line) for line in lines[1:]]
    assert examples and all(e[0] == "stack" and e[1 : 1 + len(words)] == list(words)
                            for e in examples)
    for e in examples:  # an example that does not parse teaches the wrong command
        build_parser().parse_args(e[1:])


def test_defaults_are_shown_where_the_help_text_does_not_say_them(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")  # one line per option
    with pytest.raises(SystemExit):
        build_parser().parse_args(["review", "--help"])
    out = capsys.readouterr().out
    assert "example:\n  stack review " in out
    lines = {line.split()[0]: line for line in out.splitlines() if line.startswith("  --")}
    assert lines["--port"].endswith("(with --web) (default: 9090)")
    assert "default" not in lines["--web"]  # a switch is off unless given


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    want = importlib.metadata.version("core-vla-stack")
    assert capsys.readouterr().out.strip() == f"stack {want}"


def test_version_from_a_source_tree_that_was_never_installed(monkeypatch):
    import stack.cli as cli

    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(cli.importlib.metadata, "version", missing)
    assert cli.version() == "0.1.0 (source tree, not installed)"
