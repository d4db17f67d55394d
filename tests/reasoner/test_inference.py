"""Occluded-object inference, paper Eq. (9)-(10), and the paper's real-robot case."""

from __future__ import annotations

import pytest

from syrepoe.services.reasoner.world_model import DEFAULT_FILTER, WorldModel
from syrepoe.shared.messages import Observation, PlaceResult, PushResult, ShelfSpec
from tests.conftest import seen, slot


def test_paper_real_robot_case_third_object_inferred_after_blocked_push(real_shelf: ShelfSpec) -> None:
    # Paper Sec. IV-C / Fig. 5: three cartons, two visible; the third is inferred
    # after the push in the second step.
    m = WorldModel(real_shelf)
    (x0, y01), (x1, y10) = slot(real_shelf, 0, 1), slot(real_shelf, 1, 0)
    seen(m, 1.0, (x0, y01), (x1, y10))
    assert len(m.objects()) == 2
    _, y00 = slot(real_shelf, 0, 0)
    m.apply_action(PlaceResult(t=2.0, x=x0, y=y00))                                   # step 1
    seen(m, 3.0, (x0, y00), (x1, y10))
    m.apply_action(PushResult(t=4.0, x=x0, y=y00, distance=0.07, success=False))      # step 2: blocked
    inferred = [o for o in m.objects() if o.detection == "inference"]
    assert len(inferred) == 1
    (o,) = inferred
    assert o.x == pytest.approx(x0) and o.y == pytest.approx(slot(real_shelf, 0, 2)[1], abs=0.002)
    assert o.manipulable is False and o.t == 4.0
    rows = m.rows()
    assert [r.count for r in rows] == [3, 1]
    assert rows[0].front_occupied and rows[0].front_blocked


def test_blocked_front_object_of_empty_looking_row_implies_a_full_row(real_shelf: ShelfSpec) -> None:
    m = WorldModel(real_shelf)
    x, y = slot(real_shelf, 0, 0)
    seen(m, 1.0, (x, y))
    m.apply_action(PushResult(t=2.0, x=x, y=y, distance=0.07, success=False))
    ys = sorted(round(o.y, 4) for o in m.objects())
    assert ys == [0.035, 0.105, 0.175]
    assert all(o.manipulable is False for o in m.objects())


def test_known_object_between_block_and_back(sim_shelf: ShelfSpec) -> None:
    # The case the paper's equations leave out: blocked at slot 0 with a known
    # object at slot 3, so the gap (slots 1-2) holds two objects. The known one is
    # then blocked too (behind a block, in contact) with one free slot to the back,
    # which therefore holds one more.
    m = WorldModel(sim_shelf)
    x = sim_shelf.row_centre(0)
    m.apply_action(PlaceResult(t=1.0, x=x, y=slot(sim_shelf, 0, 3)[1]))
    seen(m, 2.0, slot(sim_shelf, 0, 0))
    m.apply_action(PushResult(t=3.0, x=x, y=slot(sim_shelf, 0, 0)[1], distance=0.06, success=False))
    ys = sorted(round(o.y, 3) for o in m.objects())
    assert ys == [0.03, 0.09, 0.15, 0.21, 0.27]
    kinds = {round(o.y, 3): o.detection for o in m.objects()}
    assert kinds[0.09] == kinds[0.15] == kinds[0.27] == "inference"
    assert kinds[0.21] == "action"


def test_gap_that_fits_no_whole_object_infers_nothing(sim_shelf: ShelfSpec) -> None:
    # Blocked with half an object depth to the back: something is there, but not
    # an object of this type, so nothing is asserted.
    m = WorldModel(sim_shelf)
    x = sim_shelf.row_centre(1)
    y = sim_shelf.depth - 0.06 / 2 - 0.03 - 0.001
    seen(m, 1.0, (x, y))
    m.apply_action(PushResult(t=2.0, x=x, y=y, distance=0.06, success=False))
    assert len(m.objects()) == 1


def test_object_with_a_known_object_directly_behind_infers_nothing(sim_shelf: ShelfSpec) -> None:
    m = WorldModel(sim_shelf)
    x = sim_shelf.row_centre(0)
    m.apply_action(PlaceResult(t=1.0, x=x, y=0.09))
    m.apply_action(PlaceResult(t=1.1, x=x, y=0.03))
    m.apply_action(PushResult(t=2.0, x=x, y=0.03, distance=0.06, success=False))
    # the one behind is blocked too (prop_front) and has a 3-object gap to the back
    ys = sorted(round(o.y, 3) for o in m.objects())
    assert ys == [0.03, 0.09, 0.15, 0.21, 0.27]


def test_the_state_in_one_call_is_the_queries_one_by_one(real_shelf: ShelfSpec) -> None:
    # what the planner gets (one Prolog call) is what objects(), rows(), done() and suggestions() say
    m = WorldModel(real_shelf)
    (x0, y00), (x1, y10) = slot(real_shelf, 0, 0), slot(real_shelf, 1, 0)
    seen(m, 1.0, (x0, y00), (x1 + 0.025, y10))  # row 1's object off its row centre: a sideways push is suggested
    m.apply_action(PushResult(t=2.0, x=x0, y=y00, distance=0.07, success=False))
    state = m.state()
    assert state.suggestions and any(o.detection == "inference" for o in state.objects)
    assert (list(state.objects), list(state.rows), state.done, list(state.suggestions)) == (
        m.objects(), m.rows(), m.done(), m.suggestions())


def _blocked_with_two_known_objects_13_mm_off(sim_shelf: ShelfSpec) -> WorldModel:
    # two known objects 13 mm off their slots (1 and 4), each within twice the margin (24 mm), but
    # the gap between them 26 mm off a whole number and the one in front of the first too short:
    # Eq. (9)-(10) infer nothing
    m = WorldModel(sim_shelf)
    x = sim_shelf.row_centre(0)
    m.apply_action(PlaceResult(t=1.0, x=x, y=0.27 - 0.013))
    m.apply_action(PlaceResult(t=1.1, x=x, y=0.09 + 0.013))
    seen(m, 2.0, slot(sim_shelf, 0, 0))
    m.apply_action(PushResult(t=3.0, x=x, y=0.03, distance=0.06, success=False))
    return m


def test_a_blocked_push_closes_the_chain_to_the_back(sim_shelf: ShelfSpec) -> None:
    """Under the pose filter a blocked push means the lane is a chain in contact from the pushed
    object to the back wall (the gum shelf's rows: poses a few millimetres off added up to no whole
    number of objects, and 6 of 12 stayed unknown): the known objects take their slots in it and
    the rest of the slots are inferred."""
    m = _blocked_with_two_known_objects_13_mm_off(sim_shelf)
    kinds = {round(o.y, 3): o.detection for o in m.objects()}
    assert kinds == {0.03: "sight", 0.09: "action", 0.15: "inference", 0.21: "inference", 0.27: "action"}
    assert m.rows()[0].count == 5


def test_a_closed_chain_keeps_its_slots_against_a_far_sighting(sim_shelf: ShelfSpec) -> None:
    """A chain closed by a blocked push is known in depth as well as the arm's own actions tell
    (``place_noise``, 2 mm), whatever its objects were known to before: the slot-1 object, seen
    once from 1.5 m (6 mm across, 18 mm in depth), seen 15 mm too deep afterwards (the back of a
    PyBullet row from 0.6 m) moves a few millimetres (with its sighting's variance it moved 13 mm)."""
    m = WorldModel(sim_shelf)
    x = sim_shelf.row_centre(0)
    m.observe(Observation(t=1.0, poses=((x, 0.03), (x, 0.09)), distances=(0.5, 1.5)))
    slot1 = next(o for o in m.objects() if round(o.y, 3) == 0.09)
    assert slot1.sigma == pytest.approx((1.5 * DEFAULT_FILTER.sight_noise, 1.5 * DEFAULT_FILTER.sight_depth_noise))
    m.apply_action(PushResult(t=2.0, x=x, y=0.03, distance=0.06, success=False))
    assert sum(o.detection == "inference" for o in m.objects()) == 3  # the chain to the back
    closed = next(o for o in m.objects() if o.id == slot1.id)
    assert closed.sigma is not None and closed.sigma[1] == pytest.approx(0.002)
    m.observe(Observation(t=3.0, poses=((x, 0.03), (x, 0.105)), distances=(0.5, 0.6)))
    moved = next(o for o in m.objects() if o.id == slot1.id)
    assert 0.09 < moved.y < 0.095, moved


def test_the_paper_rule_infers_only_whole_gaps(sim_shelf: ShelfSpec, paper_rule: None) -> None:
    m = _blocked_with_two_known_objects_13_mm_off(sim_shelf)
    assert sorted(round(o.y, 3) for o in m.objects()) == [0.03, 0.103, 0.257]


def test_a_gap_off_a_whole_number_by_more_than_the_margin_but_within_twice_still_infers(
        sim_shelf: ShelfSpec, paper_rule: None) -> None:
    """docs/reasoner.md: the gap lies between two poses, each known within the margin, so it fits N
    objects within *twice* the margin (on the 5 x 10 shelf a far object seen 12 mm off had left
    four cartons uninferred). A blocked object seen 18 mm (1.5 margins) short of a whole number of
    depths from the back: the three behind it are inferred."""
    m = WorldModel(sim_shelf)
    x = sim_shelf.row_centre(0)
    seen(m, 1.0, (x, 0.072))  # to the back: 0.198 m = 3 depths + 18 mm
    m.apply_action(PushResult(t=2.0, x=x, y=0.072, distance=0.06, success=False))
    assert sum(o.detection == "inference" for o in m.objects()) == 3
    assert m.rows()[0].count == 4
