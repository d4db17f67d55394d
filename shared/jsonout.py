"""JSON for people and programs alike: floats rounded to 4 decimals (0.1 mm for a pose in
metres, 0.1 ms for a time in milliseconds), so that 0.07500000000000001 prints as 0.075."""

from __future__ import annotations

import json
from typing import Any

DECIMALS = 4


def rounded(value: Any) -> Any:
    """``value`` with every float in it rounded to :data:`DECIMALS` decimals."""
    if isinstance(value, float):
        return round(value, DECIMALS)
    if isinstance(value, dict):
        return {k: rounded(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [rounded(v) for v in value]
    return value


def dumps(value: Any) -> str:
    """``value`` as one line of JSON, its floats rounded."""
    return json.dumps(rounded(value))
