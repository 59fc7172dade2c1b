"""``python -m hct.cli``: the same as the ``hct`` command."""

from . import main

if __name__ == "__main__":
    raise SystemExit(main())
