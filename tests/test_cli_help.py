"""Every ``--help`` shows the value of each option's default."""

from __future__ import annotations

import argparse

import pytest

from cli_run import run
from hct.cli import build_parser

_NO_DEFAULT = (argparse._HelpAction, argparse._StoreTrueAction, argparse._StoreFalseAction,
               argparse._VersionAction)


def _verbs():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


def _shown(value) -> str:
    return value if isinstance(value, str) else str(value)


@pytest.mark.parametrize("verb", sorted(_verbs()))
def test_every_option_shows_its_default(verb):
    missing = []
    for a in _verbs()[verb]._actions:
        if not a.option_strings or isinstance(a, _NO_DEFAULT) or a.required or a.default == argparse.SUPPRESS:
            continue
        text = (a.help or "").lower()
        vague = "the library's" in text  # a default without its value
        if vague or "default" not in text or (a.default is not None and _shown(a.default).lower() not in text):
            missing.append(f"{'/'.join(a.option_strings)} (default {a.default!r}): {a.help}")
    assert not missing, f"hct {verb}: options whose help does not show the default:\n" + "\n".join(missing)


def test_top_level_help_says_what_hct_does(capsys):
    rc, out, _ = run(capsys, "--help")
    assert rc == 0 and "place recognition" in out and "census" in out and "--code hull" in out
