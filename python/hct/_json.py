"""Strict JSON out: NaN and infinities, which JSON has no token for, are written as null.

``json.dumps`` writes them as ``NaN`` / ``Infinity``, which strict readers (browsers,
``jq``, most languages) refuse.

>>> dumps({"pose": [float("nan"), 1.0, float("inf")]})
'{"pose": [null, 1.0, null]}'
"""

from __future__ import annotations

import json
import math

__all__ = ["dumps", "finite"]


def finite(value):
    """``value`` with every non-finite float (also inside dicts, lists, tuples) as None."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite(v) for v in value]
    return value


def dumps(value, **options) -> str:
    """``json.dumps(finite(value), allow_nan=False, **options)``."""
    return json.dumps(finite(value), allow_nan=False, **options)
