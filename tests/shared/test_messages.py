"""Message types: round trips and the errors that name the bad field."""

from __future__ import annotations

import math

import pytest

from syrepoe.shared.messages import (
    SCHEMA_VERSION,
    MessageError,
    Observation,
    PlaceResult,
    PushResult,
    ShelfSpec,
    SidewaysPushResult,
    event_from_dict,
)

SHELF = {"type": "shelf", "width": 0.3, "depth": 0.21, "capacity": 6, "inter_row_distance": 0.08,
         "object_type": {"name": "milk_carton", "width": 0.07, "depth": 0.07, "height": 0.2}}


@pytest.mark.parametrize("event", [
    ShelfSpec.from_dict(SHELF),
    Observation(t=1.0, poses=((0.1, 0.2), (0.2, 0.1))),
    PushResult(t=2.0, x=0.1, y=0.2, distance=0.07, success=False),
    PushResult(t=2.0, x=0.1, y=0.2, distance=0.07, success=False, travel=0.03),
    PlaceResult(t=3.0, x=0.1, y=0.035),
    SidewaysPushResult(t=4.0, x=0.1, y=0.1, dx=-0.02),
])
def test_round_trip(event: object) -> None:
    assert event_from_dict(event.to_dict()) == event  # type: ignore[attr-defined]


def test_shelf_geometry() -> None:
    s = ShelfSpec.from_dict(SHELF)
    assert (s.rows, s.row_capacity) == (2, 3)
    assert s.row_pitch == pytest.approx(0.15)
    assert s.row_centre(1) == pytest.approx(0.225)


@pytest.mark.parametrize(("change", "message"), [
    ({"capacity": 7}, "capacity 7 disagrees with its geometry, which holds 2 rows x 3 objects = 6"),
    ({"depth": 0.05}, "holds no object"),
    ({"width": -1}, "shelf.width: must be > 0"),
    ({"capacity": 2.5}, "shelf.capacity: expected an integer"),
    ({"object_type": {"name": "x", "width": 0.07, "depth": math.nan, "height": 0.2}},
     "shelf.object_type.depth: expected a finite number"),
    ({"schema_version": 99}, "schema_version 99 is not supported"),
    ({"colour": "red"}, "unknown field(s) 'colour'"),
    ({"location": [0, 0, 0]}, "shelf.location: expected [x, y, z, theta]"),
    # too large to count (before: an OverflowError that escaped decoding and stopped the service)
    ({"width": 1e308}, "shelf: a shelf 1e.308 m wide and 0.21 m deep holds inf rows of 3 objects"),
    ({"depth": 1e300}, "holds 2.53 rows of 1.43e.301 objects"),
])
def test_bad_shelf(change: dict[str, object], message: str) -> None:
    with pytest.raises(MessageError, match=message.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[")
                       .replace("]", r"\]")):
        event_from_dict({**SHELF, **change})


@pytest.mark.parametrize(("event", "message"), [
    ({"type": "observation", "t": 1, "poses": [[0.1, math.inf]]}, r"observation.poses\[0\]\[1\]: expected a finite"),
    ({"type": "observation", "t": 1, "poses": [[0.1]]}, r"observation.poses\[0\]: expected \[x, y\]"),
    ({"type": "observation", "t": "now", "poses": []}, "observation.t: expected a number"),
    ({"type": "observation", "poses": []}, "missing field 't'"),
    ({"type": "action", "t": 1, "action": "push", "x": 0.1, "y": 0.1, "distance": 0.07, "success": "yes"},
     "action.success: expected true or false"),
    ({"type": "action", "t": 1, "action": "push", "x": 0.1, "y": 0.1, "distance": -0.07, "success": True},
     "action.distance: must be > 0"),
    ({"type": "action", "t": 1, "action": "push", "x": 0.1, "y": 0.1, "distance": 0.07, "success": False,
      "travel": 0.09}, "action.travel: 0.09 is more than the push's distance 0.07"),
    ({"type": "action", "t": 1, "action": "place", "x": True, "y": 0.1}, "action.x: expected a number"),
    ({"type": "teleport"}, "expected 'shelf', 'observation' or 'action'"),
    ([1, 2], "expected an object"),
])
def test_bad_events(event: object, message: str) -> None:
    with pytest.raises(MessageError, match=message):
        event_from_dict(event)


def test_version_is_written() -> None:
    assert Observation(t=0.0, poses=()).to_dict()["schema_version"] == SCHEMA_VERSION
