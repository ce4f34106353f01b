"""`swarmnav.strict_json`: what every --json output is written with."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from swarmnav import strict_json


def test_non_finite_floats_become_null_at_any_depth():
    value = {"a": math.nan, "b": [1.5, math.inf, (-math.inf, 2)], "c": np.float64("nan"), "d": "NaN", "e": 3}
    text = strict_json.dumps(value)
    assert json.loads(text) == {"a": None, "b": [1.5, None, [None, 2]], "c": None, "d": "NaN", "e": 3}
    assert "NaN" not in text.replace('"NaN"', "") and "Infinity" not in text


def test_a_value_json_cannot_write_is_still_refused():
    with pytest.raises(TypeError):
        strict_json.dumps({"x": object()})
