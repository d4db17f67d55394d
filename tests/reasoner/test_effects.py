"""Action effects, paper Eq. (2)-(5), place and sideways push."""

from __future__ import annotations

import pytest

from syrepoe.services.reasoner.world_model import ReasonerError, WorldModel
from syrepoe.shared.messages import Observation, PlaceResult, PushResult, ShelfSpec, SidewaysPushResult
from tests.conftest import at, by_pose, seen, slot


def test_failed_push_keeps_pose_and_makes_object_not_manipulable(sim_shelf: ShelfSpec) -> None:
    # Eq. (2); the object is at the back so nothing is inferred behind it.
    m = WorldModel(sim_shelf)
    x, y = slot(sim_shelf, 0, 4)
    seen(m, 1.0, (x, y))
    m.apply_action(PushResult(t=2.0, x=x, y=y, distance=0.06, success=False))
    o = at(m, x, y)
    assert o.manipulable is False
    assert (o.detection, o.t) == ("sight", 1.0)  # no new detection: nothing moved


def test_blocked_push_after_travel_moves_the_chain_then_infers_behind(real_shelf: ShelfSpec) -> None:
    # Physics of a push with a gap: the front carton (slot 0 + 3 cm) moves 4 cm until the
    # hidden one at the back stops it. With the travel reported, the model moves it there,
    # makes it non-manipulable and infers the one object that fits between it and the back.
    m = WorldModel(real_shelf)
    x = real_shelf.row_centre(0)
    d = real_shelf.object_type.depth
    seen(m, 1.0, (x, d / 2 + 0.03))
    m.apply_action(PushResult(t=2.0, x=x, y=d / 2 + 0.03, distance=d, success=False, travel=0.04))
    front = at(m, x, d / 2 + 0.07)
    assert (front.manipulable, front.detection) == (False, "action")
    assert sorted(round(o.y, 3) for o in m.objects()) == [round(d / 2 + 0.07, 3), round(2.5 * d, 3)]
    row = m.rows()[0]
    assert (row.count, row.front_occupied) == (2, False)  # room at the front for a third


def test_blocked_push_with_a_travel_within_the_filter_lag_keeps_the_pose(real_shelf: ShelfSpec) -> None:
    # the filter's lag: the pusher was in contact at once, so Eq. (2) as it stands
    m = WorldModel(real_shelf)
    x, y = slot(real_shelf, 0, 2)
    seen(m, 1.0, (x, y))
    m.apply_action(PushResult(t=2.0, x=x, y=y, distance=0.07, success=False, travel=0.0005))
    o = at(m, x, y)
    assert (o.manipulable, o.detection, o.t) == (False, "sight", 1.0)


def test_successful_push_moves_object_with_action_detection(sim_shelf: ShelfSpec) -> None:
    m = WorldModel(sim_shelf)
    x, y = slot(sim_shelf, 1, 0)
    seen(m, 1.0, (x, y))
    m.apply_action(PushResult(t=2.0, x=x, y=y, distance=0.06, success=True))
    o = at(m, x, y + 0.06)
    assert (o.detection, o.t, o.manipulable) == ("action", 2.0, True)


def test_chain_push_moves_every_object_it_reaches(sim_shelf: ShelfSpec) -> None:
    # Eq. (4)-(5): front at slot 0, one in contact at slot 1, one with a 2 cm gap
    # behind that, and one far back that the push does not reach.
    m = WorldModel(sim_shelf)
    x = sim_shelf.row_centre(0)
    m.apply_action(PlaceResult(t=1.0, x=x, y=0.03))
    m.apply_action(PlaceResult(t=1.1, x=x, y=0.09))
    m.apply_action(PlaceResult(t=1.2, x=x, y=0.17))
    m.apply_action(PlaceResult(t=1.3, x=x, y=0.27))
    m.apply_action(PushResult(t=2.0, x=x, y=0.03, distance=0.06, success=True))
    # front 0.03->0.09, pushes the 0.09 one to 0.15, which pushes the 0.17 one by
    # 0.15+0.06-0.17 = 0.04 to 0.21; the 0.27 one is not reached (0.21+0.06 = 0.27).
    assert by_pose(m) == [(round(x, 4), 0.09), (round(x, 4), 0.15), (round(x, 4), 0.21), (round(x, 4), 0.27)]
    moved = [o for o in m.objects() if o.t == 2.0]
    assert sorted(round(o.y, 4) for o in moved) == [0.09, 0.15, 0.21]
    assert all(o.detection == "action" for o in moved)
    assert at(m, x, 0.27).detection == "action" and at(m, x, 0.27).t == 1.3


def test_chain_push_does_not_move_other_rows(sim_shelf: ShelfSpec) -> None:
    m = WorldModel(sim_shelf)
    (x0, y0), (x1, y1) = slot(sim_shelf, 0, 0), slot(sim_shelf, 1, 1)
    seen(m, 1.0, (x0, y0), (x1, y1))
    m.apply_action(PushResult(t=2.0, x=x0, y=y0, distance=0.06, success=True))
    assert at(m, x1, y1).t == 1.0


def test_successful_push_never_moves_an_object_past_the_back(real_shelf: ShelfSpec) -> None:
    # The model thinks the row is one short; the world says the push worked, so
    # the chain stops at the back.
    m = WorldModel(real_shelf)
    x = real_shelf.row_centre(0)
    m.apply_action(PlaceResult(t=1.0, x=x, y=0.035))
    m.apply_action(PlaceResult(t=1.1, x=x, y=0.16))
    m.apply_action(PushResult(t=2.0, x=x, y=0.035, distance=0.07, success=True))
    assert max(o.y for o in m.objects()) <= real_shelf.depth - real_shelf.object_type.depth / 2 + 1e-9


def test_place_asserts_an_object_with_action_detection(real_shelf: ShelfSpec) -> None:
    m = WorldModel(real_shelf)
    x, y = slot(real_shelf, 1, 0)
    m.apply_action(PlaceResult(t=3.0, x=x, y=y))
    o = at(m, x, y)
    assert (o.detection, o.t, o.manipulable) == ("action", 3.0, None)


def test_failed_place_asserts_nothing(real_shelf: ShelfSpec) -> None:
    m = WorldModel(real_shelf)
    x, y = slot(real_shelf, 1, 0)
    m.apply_action(PlaceResult(t=3.0, x=x, y=y, success=False))
    assert m.objects() == []


def test_sideways_push_moves_along_x_only(sim_shelf: ShelfSpec) -> None:
    m = WorldModel(sim_shelf)
    seen(m, 1.0, (0.09, 0.09))
    m.apply_action(SidewaysPushResult(t=2.0, x=0.09, y=0.09, dx=-0.015))
    o = at(m, 0.075, 0.09)
    assert (o.detection, o.t) == ("action", 2.0)


def test_push_with_no_object_there_is_an_error_and_changes_nothing(real_shelf: ShelfSpec) -> None:
    m = WorldModel(real_shelf)
    x, y = slot(real_shelf, 0, 0)
    seen(m, 1.0, (x, y))
    before = m.state()
    with pytest.raises(ReasonerError, match="no known object"):
        m.apply_action(PushResult(t=2.0, x=real_shelf.row_centre(1), y=y, distance=0.07, success=False))
    assert m.state() == before


def test_events_out_of_time_order_or_off_the_shelf_are_rejected(real_shelf: ShelfSpec) -> None:
    m = WorldModel(real_shelf)
    seen(m, 5.0, slot(real_shelf, 0, 0))
    before = m.state()
    with pytest.raises(ReasonerError, match="earlier than the previous"):
        m.apply_action(PlaceResult(t=4.0, x=0.075, y=0.035))
    with pytest.raises(ReasonerError, match="outside the shelf"):
        m.apply_action(PlaceResult(t=6.0, x=0.075, y=0.5))
    with pytest.raises(ReasonerError, match="outside the shelf"):
        seen(m, 6.0, (-0.04, 0.035))  # more than half an object (35 mm) beyond the left edge
    assert m.state() == before


def test_a_seen_pose_a_little_beyond_the_shelf_is_on_its_edge(real_shelf: ShelfSpec) -> None:
    # a marker at the back seen from ~1 m with 8 mm of noise came out 2 mm beyond the back: the
    # whole observation was rejected, and the planner waited 30 s for it (PyBullet, 2 of 30)
    m = WorldModel(real_shelf)
    x = real_shelf.row_centre(0)
    d = real_shelf.object_type.depth
    seen(m, 1.0, (x, real_shelf.depth + 0.002))
    (o,) = m.objects()
    assert o.x == x and o.y == pytest.approx(real_shelf.depth - d / 2)  # and the filter: against the back wall
    m.observe(Observation(2.0, ((x, real_shelf.depth - d / 2 + 0.02),)))
    (o,) = m.objects()
    assert o.y == pytest.approx(real_shelf.depth - d / 2)  # an update keeps it where a centre can be


def test_a_failed_sideways_push_is_not_suggested_again_until_an_action_changed_the_shelf(
        sim_shelf: ShelfSpec) -> None:
    m = WorldModel(sim_shelf)
    w, d = sim_shelf.object_type.width, sim_shelf.object_type.depth
    askew = sim_shelf.row_centre(0) + 0.35 * w
    seen(m, 1.0, (askew, d / 2))
    assert [s.object_id for s in m.suggestions()] == ["object_1"]
    m.apply_action(SidewaysPushResult(t=2.0, x=askew, y=d / 2, dx=-0.35 * w, success=False))
    assert m.suggestions() == []  # the same push would meet what stopped it
    m.apply_action(PlaceResult(t=3.0, x=sim_shelf.row_centre(1), y=d / 2))  # the shelf changed
    assert [s.object_id for s in m.suggestions()] == ["object_1"]
    m.apply_action(SidewaysPushResult(t=4.0, x=askew, y=d / 2, dx=-0.35 * w))
    assert m.suggestions() == [] and round(at(m, sim_shelf.row_centre(0), d / 2).x, 9) == round(
        sim_shelf.row_centre(0), 9)
