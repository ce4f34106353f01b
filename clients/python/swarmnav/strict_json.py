"""Strict JSON for every ``--json`` output: NaN and infinities become ``null``.

Python's ``json`` writes ``NaN`` and ``Infinity`` by default, which ``JSON.parse``, ``jq``
and most other readers refuse. A figure with no value (an EDP mean when nothing arrived)
is written ``null`` instead.
"""

from __future__ import annotations

import json
import math
from typing import Any


def finite_or_none(value: Any) -> Any:
    """``value`` with every non-finite float inside dicts, lists and tuples replaced by None."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {key: finite_or_none(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [finite_or_none(item) for item in value]
    return value


def dumps(value: Any, **kwargs: Any) -> str:
    """``json.dumps`` of `finite_or_none` (``value``), refusing any NaN left (``allow_nan=False``)."""
    return json.dumps(finite_or_none(value), allow_nan=False, **kwargs)
