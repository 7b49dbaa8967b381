"""The one JSON encoder of the project: every JSON file and ``--json`` output goes through it.

JSON has no NaN or Infinity (Python's ``json`` writes bare ``NaN`` tokens that other readers
refuse), so a non-finite number, which the project uses for "no value" (a mean over no frames, a
missing detection), is written as ``null``; ``allow_nan=False`` makes any that slips through an
error rather than invalid output.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import Any


def finite_or_null(value: Any) -> Any:
    """``value`` with every non-finite float (NaN, +-inf) inside dicts, lists and tuples turned to None."""
    if isinstance(value, float):  # numpy's float64 included (a float subclass)
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite_or_null(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_or_null(v) for v in value]
    return value


def json_text(
    data: Any, *, indent: int | None = None, sort_keys: bool = False, default: Callable[[Any], Any] | None = None
) -> str:
    """``data`` as valid JSON text: non-finite floats as ``null`` (``default`` as in ``json.dumps``,
    its results mapped the same way)."""
    hook = None if default is None else (lambda o: finite_or_null(default(o)))
    return json.dumps(finite_or_null(data), indent=indent, sort_keys=sort_keys, default=hook, allow_nan=False)
