"""Writes docs/results.md and the plots from the experiments' results.

Every number in the report is formatted here from a value an experiment measured in
the same run; the prose only refers to those values through the generator."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Section", "Table", "fmt", "pct", "write_report"]


def fmt(x, digits: int = 3) -> str:
    """Format a number for a table: ints as ints, floats with ``digits`` decimals."""
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return f"{x:,}".replace(",", " ") if abs(x) >= 10000 else str(x)
    if isinstance(x, float):
        if math.isnan(x):
            return "n/a"
        if x != 0 and (abs(x) >= 1e5 or abs(x) < 10 ** (-digits)):
            return f"{x:.2e}"
        return f"{x:.{digits}f}"
    return str(x)


def pct(x, digits: int = 1) -> str:
    """0.667 -> '66.7 %'."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    return f"{100.0 * x:.{digits}f} %"


@dataclass
class Table:
    headers: list[str]
    rows: list[list]
    title: str | None = None
    digits: int = 3

    def markdown(self) -> str:
        out = []
        if self.title:
            out.append(f"**{self.title}**\n")
        out.append("| " + " | ".join(self.headers) + " |")
        out.append("|" + "|".join("---" for _ in self.headers) + "|")
        for r in self.rows:
            out.append("| " + " | ".join(c if isinstance(c, str) else fmt(c, self.digits) for c in r) + " |")
        return "\n".join(out) + "\n"


@dataclass
class Section:
    """One experiment's part of the report: a heading, then paragraphs, tables and
    figures in the order they were added."""

    title: str
    blocks: list = field(default_factory=list)
    data: dict = field(default_factory=dict)  # raw numbers for the recommendations

    def text(self, s: str) -> None:
        self.blocks.append(("text", s.strip() + "\n"))

    def table(self, headers, rows, title=None, digits=3) -> None:
        self.blocks.append(("table", Table(list(headers), [list(r) for r in rows], title, digits)))

    def figure(self, filename: str, caption: str) -> None:
        self.blocks.append(("figure", (filename, caption)))

    def markdown(self, level: int = 2) -> str:
        out = ["#" * level + " " + self.title + "\n"]
        for kind, b in self.blocks:
            if kind == "text":
                out.append(b)
            elif kind == "table":
                out.append(b.markdown())
            else:
                name, cap = b
                out.append(f"![{cap}](img/{name})\n\n*{cap}*\n")
        return "\n".join(out)


def write_report(path: Path, title: str, preamble: str, sections: list[Section]) -> None:
    parts = [f"# {title}\n", preamble.strip() + "\n"]
    parts.append("## Contents\n")
    for s in sections:
        anchor = "".join(c for c in s.title.lower().replace(" ", "-") if c.isalnum() or c in "-_")
        parts.append(f"- [{s.title}](#{anchor})")
    parts.append("")
    for s in sections:
        parts.append(s.markdown())
    Path(path).write_text("\n".join(parts).rstrip() + "\n")
