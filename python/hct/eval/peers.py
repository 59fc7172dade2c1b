"""Published methods' scores on the Corridor pair, read from ``corridor/PEERS.md`` (computed
there from VPR-Bench's stored similarity matrices): the table is never typed in here."""

from __future__ import annotations

import re
from pathlib import Path

__all__ = ["corridor_peers"]


def corridor_peers(data_dir) -> tuple[str, list[tuple[str, float, float]]] | None:
    """``(source, [(method, R@1, R@5), ...])`` from PEERS.md, or None when it is missing.

    ``source`` is the file's provenance sentence (repository and commit), shortened.

    >>> corridor_peers("/nonexistent") is None
    True
    """
    path = Path(data_dir) / "corridor" / "PEERS.md"
    if not path.is_file():
        return None
    text = path.read_text(errors="replace")
    rows = []
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 3 and re.fullmatch(r"\d*\.\d+", cells[1]) and re.fullmatch(r"\d*\.\d+", cells[2]):
            rows.append((cells[0], float(cells[1]), float(cells[2])))
    m = re.search(r"\(([^()]*VPR-Bench[^()]*commit[^()]*)", text.replace("\n", " "))
    source = " ".join(m.group(1).split()) if m else "no source line found"
    return f"corridor/PEERS.md ({source})", rows
