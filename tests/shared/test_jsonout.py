"""JSON output: floats rounded to 0.1 mm / 0.1 ms, nothing else touched."""

from __future__ import annotations

import json

from syrepoe.shared.jsonout import dumps


def test_floats_are_rounded_and_nothing_else_changes() -> None:
    value = {"x": 0.07500000000000001, "rows": [{"count": 3, "done": True}], "t": (1.23456789, None), "id": "o"}
    assert json.loads(dumps(value)) == {"x": 0.075, "rows": [{"count": 3, "done": True}], "t": [1.2346, None],
                                        "id": "o"}
    assert "0.07500000000000001" not in dumps(value)
