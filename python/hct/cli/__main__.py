"""``python -m hct.cli``: the same as the ``hct`` command."""

from . import main

raise SystemExit(main())
