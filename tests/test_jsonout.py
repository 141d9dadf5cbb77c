"""Everything printed as JSON is strict JSON: NaN and inf become null."""

from __future__ import annotations

import json

import numpy as np

from durumi_fdi.jsonout import dumps


def test_json_output_is_strict_json_with_null_for_nan():
    text = dumps({"x": np.float64("nan"), "y": [float("inf"), 1.5], "z": np.arange(3)})
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text) == {"x": None, "y": [None, 1.5], "z": [0, 1, 2]}
