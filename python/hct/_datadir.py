"""Where the real data is, for the tests and ``hct eval`` alike, and paths written
without the machine they ran on.

The data folder is ``$HCT_DATA_DIR`` when set, else ``../shared/data`` beside the
source checkout.

Examples
--------
>>> from pathlib import Path
>>> root = Path("/srv/x/hct")
>>> portable(Path("/srv/x/shared/data"), root=root), portable(root / "docs", root=root)
('../shared/data', 'docs')
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["checkout_root", "default_data_dir", "portable"]


def checkout_root() -> Path | None:
    """The source checkout of this project: above this file (editable install) or
    above the working directory (an installed package run from the checkout)."""
    for start in (Path(__file__).resolve(), Path.cwd().resolve() / "_"):
        for up in start.parents:
            pyproject = up / "pyproject.toml"
            if pyproject.is_file() and 'name = "hull-census"' in pyproject.read_text(errors="replace"):
                return up
    return None


def default_data_dir() -> Path | None:
    """``$HCT_DATA_DIR``, else ``../shared/data`` next to the checkout, else None."""
    env = os.environ.get("HCT_DATA_DIR")
    if env:
        return Path(env)
    root = checkout_root()
    if root is not None and (root.parent / "shared" / "data").is_dir():
        return root.parent / "shared" / "data"
    return None


def portable(path, *, root: Path | None = None) -> str:
    """``path`` as written in generated files: relative to the checkout (``docs``)
    or to its parent folder (``../shared/data``), ``~/...`` under the home folder;
    otherwise as given. Keeps one machine's folders out of the repository."""
    p = Path(path)
    root = checkout_root() if root is None else root
    if p.is_absolute() and root is not None:
        for base, prefix in ((root, ""), (root.parent, "..")):
            if p == base:
                return prefix or "."
            if p.is_relative_to(base):
                return "/".join(filter(None, (prefix, p.relative_to(base).as_posix())))
    home = Path.home()
    if p.is_absolute() and home != Path("/") and p.is_relative_to(home):
        return "~/" + p.relative_to(home).as_posix()
    return str(path)
