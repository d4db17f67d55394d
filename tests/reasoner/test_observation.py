"""Observations: association within the pose error margin, confirm/reject, new objects, conflicts."""

from __future__ import annotations

import pytest

from syrepoe.services.reasoner.world_model import WorldModel
from syrepoe.shared.messages import PlaceResult, PushResult, ShelfSpec
from tests.conftest import at, seen, slot


def test_unseen_poses_become_sight_objects(real_shelf: ShelfSpec) -> None:
    m = WorldModel(real_shelf)
    seen(m, 1.0, slot(real_shelf, 0, 0), slot(real_shelf, 1, 1))
    assert [(o.detection, o.t, o.manipulable) for o in m.objects()] == [("sight", 1.0, None)] * 2


def test_the_objects_come_row_by_row_and_front_to_back(real_shelf: ShelfSpec) -> None:
    # as the state message and the recording list them: row 1's front object after row 0's back one
    m = WorldModel(real_shelf)
    seen(m, 1.0, slot(real_shelf, 1, 0), slot(real_shelf, 0, 2), slot(real_shelf, 0, 0))
    assert [(o.x, o.y) for o in m.objects()] == [slot(real_shelf, 0, 0), slot(real_shelf, 0, 2),
                                                 slot(real_shelf, 1, 0)]


@pytest.mark.usefixtures("paper_rule")
def test_pose_within_margin_is_the_same_object(real_shelf: ShelfSpec) -> None:
    m = WorldModel(real_shelf)
    x, y = slot(real_shelf, 0, 0)
    seen(m, 1.0, (x, y))
    first = m.objects()[0].id
    # 20% of 7 cm is 14 mm: 10 mm off is the same object, at the newly seen pose.
    seen(m, 2.0, (x + 0.01, y - 0.01))
    (o,) = m.objects()
    assert (o.id, o.x, o.y, o.t) == (first, x + 0.01, y - 0.01, 2.0)


@pytest.mark.usefixtures("paper_rule")
def test_pose_beyond_margin_is_another_object(real_shelf: ShelfSpec) -> None:
    m = WorldModel(real_shelf)
    x, y = slot(real_shelf, 0, 0)
    seen(m, 1.0, (x, y))
    first = m.objects()[0].id
    seen(m, 2.0, (x, y + 0.02))  # 20 mm > 14 mm: not the same; the old one, visible but unseen, is rejected
    (o,) = m.objects()
    assert o.id != first and o.y == y + 0.02


@pytest.mark.usefixtures("paper_rule")
def test_margin_is_configurable(real_shelf: ShelfSpec) -> None:
    m = WorldModel(real_shelf, pose_margin=1 / 3)  # the real-robot experiments used a third (thesis 4.4.3)
    assert seen_20_mm_deeper_is_the_same_object(m, real_shelf)


def seen_20_mm_deeper_is_the_same_object(m: WorldModel, shelf: ShelfSpec) -> bool:
    """Whether a carton seen at its front slot, then 20 mm deeper, is one object of ``m``."""
    x, y = slot(shelf, 0, 0)
    seen(m, 1.0, (x, y))
    first = m.objects()[0].id
    seen(m, 2.0, (x, y + 0.02))
    return [o.id for o in m.objects()] == [first]


@pytest.mark.usefixtures("paper_rule")
def test_action_pose_confirmed_by_sight(real_shelf: ShelfSpec) -> None:
    m = WorldModel(real_shelf)
    x, y = slot(real_shelf, 0, 0)
    m.apply_action(PlaceResult(t=1.0, x=x, y=y))
    seen(m, 2.0, (x + 0.003, y))
    o = at(m, x + 0.003, y)
    assert (o.detection, o.t) == ("sight", 2.0)


def test_action_pose_rejected_when_it_should_be_visible_but_is_not_seen(real_shelf: ShelfSpec) -> None:
    # The push should have left the carton in slot 1, but it slid on to slot 2:
    # the camera sees it there, and nothing at slot 1, which nothing hides. The
    # pose from the action is rejected; the seen one stays.
    m = WorldModel(real_shelf)
    x, y0 = slot(real_shelf, 0, 0)
    _, y2 = slot(real_shelf, 0, 2)
    seen(m, 1.0, (x, y0))
    m.apply_action(PushResult(t=2.0, x=x, y=y0, distance=0.07, success=True))
    seen(m, 3.0, (x, y2))
    (o,) = m.objects()
    assert (o.y, o.detection) == (y2, "sight")


def test_action_pose_hidden_behind_a_newly_seen_object_is_kept(real_shelf: ShelfSpec) -> None:
    # The camera sees a carton at the front again after a push: a new one (say a
    # person put it there); the pushed one, now hidden, keeps its action pose.
    m = WorldModel(real_shelf)
    x, y0 = slot(real_shelf, 0, 0)
    seen(m, 1.0, (x, y0))
    m.apply_action(PushResult(t=2.0, x=x, y=y0, distance=0.07, success=True))
    seen(m, 3.0, (x, y0))
    assert [(round(o.y, 3), o.detection) for o in m.objects()] == [(0.035, "sight"), (0.105, "action")]


def test_hidden_objects_are_kept_when_not_seen(real_shelf: ShelfSpec) -> None:
    # The object pushed to slot 1 hides behind the new front object: not seen, kept.
    m = WorldModel(real_shelf)
    x, y0 = slot(real_shelf, 0, 0)
    _, y1 = slot(real_shelf, 0, 1)
    m.apply_action(PlaceResult(t=1.0, x=x, y=y1))
    m.apply_action(PlaceResult(t=2.0, x=x, y=y0))
    seen(m, 3.0, (x, y0))
    assert at(m, x, y1).detection == "action"
    assert at(m, x, y0).detection == "sight"


def test_half_hidden_object_is_not_rejected(sim_shelf: ShelfSpec) -> None:
    # An object behind and to the side of another that shows 60% of its face: more than half, less
    # than half plus the margin (0.7), so that a pose error does not reject an object in fact half
    # hidden: it may be missed without being rejected.
    m = WorldModel(sim_shelf)
    m.apply_action(PlaceResult(t=1.0, x=0.111, y=0.15))
    m.apply_action(PlaceResult(t=1.5, x=0.075, y=0.03))
    seen(m, 2.0, (0.075, 0.03))
    assert len(m.objects()) == 2


def test_conflicting_objects_keep_the_most_recent_detection(real_shelf: ShelfSpec) -> None:
    # An inferred object and a newer place at the same pose: the action wins.
    m = WorldModel(real_shelf)
    x = real_shelf.row_centre(0)
    seen(m, 1.0, (x, 0.035))
    m.apply_action(PushResult(t=2.0, x=x, y=0.035, distance=0.07, success=False))
    inferred = [o for o in m.objects() if o.detection == "inference"]
    assert len(inferred) == 2
    m.apply_action(PlaceResult(t=4.0, x=x, y=inferred[0].y))  # (a hand put one there)
    assert len(m.objects()) == 3
    assert at(m, x, inferred[0].y).detection == "action"


def test_two_seen_poses_that_intersect_leave_one_object(real_shelf: ShelfSpec) -> None:
    m = WorldModel(real_shelf)
    x, y = slot(real_shelf, 0, 0)
    seen(m, 1.0, (x, y), (x + 0.02, y + 0.02))
    assert len(m.objects()) == 1
