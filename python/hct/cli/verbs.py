"""The verbs of ``hct``, in the order ``hct --help`` lists them.

Each verb module has ``add_<verb>(sub, common, fmt)``, which registers its
subparser with ``func=run_<verb>``; they share only :mod:`hct.cli.common`.
"""

from __future__ import annotations

from .archive import add_archive
from .demo import add_demo
from .encode import add_encode
from .eval import add_eval
from .export import add_export
from .info import add_info
from .localize import add_localize
from .map import add_map
from .plot import add_plot
from .search import add_search
from .show import add_show

COMMANDS = (
    ("encode", add_encode),
    ("map", add_map),
    ("localize", add_localize),
    ("show", add_show),
    ("plot", add_plot),
    ("info", add_info),
    ("export", add_export),
    ("archive", add_archive),
    ("search", add_search),
    ("demo", add_demo),
    ("eval", add_eval),
)
