"""Every ``hct`` command in the README is one the CLI accepts: the verb exists, each
option belongs to it, and concrete command lines parse (nothing is run)."""

from __future__ import annotations

import argparse
import re
import shlex
from pathlib import Path

import pytest

from hct.cli import CLIError, build_parser

README = Path(__file__).resolve().parents[1] / "README.md"


def _commands() -> list[str]:
    lines, inside = [], False
    for line in README.read_text().splitlines():
        if line.startswith("```"):
            inside = not inside
            continue
        text = line.split(" #")[0].strip()
        if inside:
            # "pip install . && hct demo": the hct part
            text = text.split("&&")[-1].strip()
            # the synopsis block: "hct map INPUT...   build and save a map"
            text = re.split(r"\s{2,}", text)[0]
            if text.startswith("hct "):
                lines.append(text)
    return lines


def _verbs():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return parser, sub.choices


def test_the_readme_has_commands():
    assert len(_commands()) >= 10


@pytest.mark.parametrize("line", _commands())
def test_readme_command_is_accepted(line):
    parser, verbs = _verbs()
    words = shlex.split(line)
    verb = words[1]
    assert verb in verbs, f"README: unknown verb in {line!r}"
    known = {s for a in verbs[verb]._actions for s in a.option_strings}
    for w in words[2:]:
        if w.startswith("-") and w != "-":
            assert w.split("=")[0] in known, f"README: {w} is not an option of hct {verb} ({line!r})"
    # Lines with placeholders (IMAGE..., MAP|INPUT, [RESULTS]) are synopses, not commands.
    if any(re.fullmatch(r"[A-Z][A-Z|.\[\]]*", w.strip("[]")) for w in words[2:]):
        return
    try:
        parser.parse_args(words[1:])
    except CLIError as exc:
        pytest.fail(f"README: {line!r} does not parse: {exc}")
