"""Properties over random event sequences (hypothesis): no two objects of the model ever
intersect, and the same log replayed twice gives the same world model."""

from __future__ import annotations

import json

from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from syrepoe.services.reasoner import DEFAULT_POSE_MARGIN
from syrepoe.services.reasoner.replay import replay
from syrepoe.services.reasoner.world_model import ReasonerError, WorldModel
from syrepoe.shared.messages import Observation, PlaceResult, PushResult, ShelfSpec, SidewaysPushResult
from syrepoe.shared.shelves import knowledge_base_shelf

SHELF = knowledge_base_shelf("simulated_shelf")


def _intersecting(model: WorldModel, shelf: ShelfSpec) -> list[tuple[str, str]]:
    # Independent statement of the conflict: overlapping by more than the pose error
    # margin in both x and y (the poses cannot both be right).
    w, d = shelf.object_type.width, shelf.object_type.depth
    mx, my = DEFAULT_POSE_MARGIN * w, DEFAULT_POSE_MARGIN * d
    objs = model.objects()
    return [(a.id, b.id) for i, a in enumerate(objs) for b in objs[i + 1:]
            if abs(a.x - b.x) < w - mx and abs(a.y - b.y) < d - my]


# A pose anywhere on the shelf, or near a grid slot (where most real poses are).
coord_x = st.one_of(st.floats(0.0, SHELF.width), st.sampled_from([SHELF.row_centre(r) for r in range(SHELF.rows)]))
coord_y = st.one_of(st.floats(0.0, SHELF.depth),
                    st.sampled_from([(i + 0.5) * SHELF.object_type.depth for i in range(SHELF.row_capacity)]))
pose = st.tuples(coord_x, coord_y)
step = st.one_of(
    st.tuples(st.just("observe"), st.lists(pose, max_size=6)),
    st.tuples(st.just("place"), pose),
    st.tuples(st.just("push"), st.integers(0, 20), st.booleans()),   # push the k-th known object
    st.tuples(st.just("sideways"), st.integers(0, 20), st.floats(-0.05, 0.05)),
)


def _events(model: WorldModel, steps: list[tuple[object, ...]]) -> list[dict[str, object]]:
    """Applies the steps (pushes aimed at known objects); returns the events applied."""
    log: list[dict[str, object]] = []
    for t, s in enumerate(steps, start=1):
        objs = model.objects()
        event: Observation | PlaceResult | PushResult | SidewaysPushResult
        if s[0] == "observe":
            event = Observation(t=float(t), poses=tuple(s[1]))  # type: ignore[arg-type]
        elif s[0] == "place":
            event = PlaceResult(t=float(t), x=s[1][0], y=s[1][1])  # type: ignore[index]
        elif not objs:
            continue
        elif s[0] == "push":
            o = objs[s[1] % len(objs)]  # type: ignore[operator]
            event = PushResult(t=float(t), x=o.x, y=o.y, distance=SHELF.object_type.depth, success=bool(s[2]))
        else:
            o = objs[s[1] % len(objs)]  # type: ignore[operator]
            dx = float(s[2])  # type: ignore[arg-type]
            if not 0.0 <= o.x + dx <= SHELF.width:
                continue
            event = SidewaysPushResult(t=float(t), x=o.x, y=o.y, dx=dx)
        try:
            model.apply(event)
        except ReasonerError:
            continue  # rejected events leave the model unchanged (tested elsewhere)
        log.append(event.to_dict())
    return log


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(step, max_size=25))
# found by this test (2026-12-17): two lanes of one row, each with a block, inferred in one pass;
# the second lane's object, its row's centre taken, went to its own x onto the first's
@example([("observe", [(0.0, 0.15625), (0.0, 0.03125)]), ("push", 0, False),
          ("observe", [(0.0, 0.25), (0.09375, 0.140625)])])
def test_no_two_objects_ever_intersect(steps: list[tuple[object, ...]]) -> None:
    model = WorldModel(SHELF)
    for s in steps:
        _events(model, [s])
        assert _intersecting(model, SHELF) == []


@settings(max_examples=40, deadline=None)
@given(st.lists(step, max_size=20))
def test_replaying_the_same_log_twice_gives_the_same_json(steps: list[tuple[object, ...]]) -> None:
    log = _events(WorldModel(SHELF), steps)
    lines = [json.dumps(SHELF.to_dict())] + [json.dumps(e) for e in log]
    outputs = []
    for _ in range(2):
        r = replay(lines)
        assert r.model is not None and r.errors == []
        outputs.append(json.dumps(r.model.state().to_dict()))
    assert outputs[0] == outputs[1]
