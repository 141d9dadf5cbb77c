"""Strict JSON for everything the tool prints or journals: numpy scalars and arrays become plain
numbers and lists, paths become strings, and NaN/inf become ``null`` (Python's ``json`` would write the
non-standard ``NaN`` that jq, browsers and most JSON parsers reject).

Examples
--------
>>> import numpy as np
>>> dumps({"a": np.float64("nan"), "b": np.arange(2)})
'{"a": null, "b": [0, 1]}'
"""

from __future__ import annotations

import json
import math
from typing import Any


def clean(obj: Any) -> Any:
    """``obj`` with every value made strict-JSON-able (recursively)."""
    if isinstance(obj, dict):
        return {str(k): clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple | set):
        return [clean(v) for v in obj]
    if hasattr(obj, "tolist"):  # numpy arrays and scalars
        return clean(obj.tolist())
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if hasattr(obj, "__fspath__"):
        return str(obj)
    if obj is None or isinstance(obj, str | int | bool):
        return obj
    return str(obj)


def dumps(obj: Any, **kwargs: Any) -> str:
    """``json.dumps`` of :func:`clean` ``(obj)``, refusing anything non-standard."""
    return json.dumps(clean(obj), allow_nan=False, **kwargs)
