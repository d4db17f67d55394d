"""Shelf done (thesis Eq. 3.1), the row abstraction, sideways suggestions (Eq. 3.2), spatial queries."""

from __future__ import annotations

import pytest

from syrepoe.services.reasoner.world_model import WorldModel
from syrepoe.shared.messages import Observation, PlaceResult, PushResult, ShelfSpec
from tests.conftest import at, seen, slot


def _fill(m: WorldModel, shelf: ShelfSpec, slots: list[tuple[int, int]]) -> None:
    t0 = m.last_t or 0.0
    for i, (r, d) in enumerate(slots):
        x, y = slot(shelf, r, d)
        m.apply_action(PlaceResult(t=t0 + 1.0 + i, x=x, y=y))


def test_empty_shelf_is_not_done(real_shelf: ShelfSpec) -> None:
    m = WorldModel(real_shelf)
    seen(m, 1.0)
    assert not m.done()


def test_done_when_count_reaches_capacity(real_shelf: ShelfSpec) -> None:
    m = WorldModel(real_shelf)
    _fill(m, real_shelf, [(r, d) for r in (0, 1) for d in (0, 1, 2)][:-1])
    assert not m.done()
    _fill(m, real_shelf, [(1, 2)])
    assert m.done()


def test_done_when_every_front_is_occupied_and_blocked(sim_shelf: ShelfSpec) -> None:
    # Second case of Eq. (3.1): 4 known objects of 10, but nothing can change the
    # shelf: both fronts are blocked. Each blocked front has a known object half an
    # object depth behind it, a gap that fits no whole object, so nothing is inferred.
    m = WorldModel(sim_shelf)
    for r in (0, 1):
        x = sim_shelf.row_centre(r)
        m.apply_action(PlaceResult(t=1.0 + r, x=x, y=0.12))
        m.apply_action(PlaceResult(t=1.1 + r, x=x, y=0.03))
        m.apply_action(PushResult(t=1.2 + r, x=x, y=0.03, distance=0.06, success=False))
    assert len(m.objects()) == 4
    assert all(r.front_occupied and r.front_blocked for r in m.rows())
    assert m.done()


def test_not_done_when_one_front_is_free(sim_shelf: ShelfSpec) -> None:
    # The text around Eq. (3.1): the second case needs every row's front occupied.
    m = WorldModel(sim_shelf)
    x, y = slot(sim_shelf, 0, 0)
    seen(m, 1.0, (x, y))
    m.apply_action(PushResult(t=2.0, x=x, y=y, distance=0.06, success=False))
    assert all(o.manipulable is False for o in m.objects())
    assert not m.done()


def test_row_abstraction(real_shelf: ShelfSpec) -> None:
    m = WorldModel(real_shelf)
    _fill(m, real_shelf, [(0, 1), (0, 2), (1, 0)])
    r0, r1 = m.rows()
    assert (r0.index, r0.count, r0.capacity, r0.front_occupied, r0.front_blocked) == (0, 2, 3, False, False)
    assert (r1.index, r1.count, r1.capacity, r1.front_occupied, r1.front_blocked) == (1, 1, 3, True, False)
    assert r0.x == pytest.approx(0.075) and r1.x == pytest.approx(0.225)
    x, y = slot(real_shelf, 1, 0)
    m.apply_action(PushResult(t=9.0, x=x, y=y, distance=0.07, success=False))
    assert m.rows()[1].front_blocked


def test_front_occupied_means_less_than_one_depth_from_the_front(real_shelf: ShelfSpec) -> None:
    # front face nearer than one depth (7 cm) less the margin (14 mm): 3.5 + 7 - 1.4 = 9.1 cm
    m = WorldModel(real_shelf)
    seen(m, 1.0, (0.075, 0.090), (0.225, 0.092))
    assert [r.front_occupied for r in m.rows()] == [True, False]


def test_sideways_suggestion_for_an_object_off_its_row(real_shelf: ShelfSpec) -> None:
    # Eq. (3.2): row centres at (N + 0.5)(w + G) = 0.075, 0.225.
    m = WorldModel(real_shelf)
    seen(m, 1.0, (0.10, 0.035), (0.225 + 0.005, 0.035))  # 25 mm off; 5 mm is within the margin
    (s,) = m.suggestions()
    # aimed short of the centre by the pose's standard deviation along x: an estimate that is off
    # must not take the object past the centre (into a neighbour 0 mm away)
    sigma = next(o for o in m.objects() if o.x == 0.10).sigma
    assert sigma is not None
    sigma_x = sigma[0]
    assert 0 < sigma_x <= 0.1 * real_shelf.object_type.width
    assert s.x == 0.10 and s.dx == pytest.approx(0.075 - 0.10 + sigma_x)


def test_no_sideways_push_for_an_object_off_by_less_than_its_uncertainty(real_shelf: ShelfSpec) -> None:
    """Under the pose filter an object is pushed sideways only when it is off its row by more than
    the margin plus its standard deviation along x: one sighting from 1.5 m (6 mm) of an object
    3 mm beyond the margin is not enough; the sightings after it are."""
    m = WorldModel(real_shelf)
    x = real_shelf.row_centre(0) + 0.2 * real_shelf.object_type.width + 0.003
    m.observe(Observation(1.0, ((x, 0.035),), distances=(1.5,)))
    assert m.suggestions() == []
    for t in (2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0):
        m.observe(Observation(t, ((x, 0.035),), distances=(0.5,)))
    (s,) = m.suggestions()
    assert s.x == pytest.approx(x)


def test_the_paper_rule_aims_a_sideways_push_at_the_centre(real_shelf: ShelfSpec, paper_rule: None) -> None:
    m = WorldModel(real_shelf)
    seen(m, 1.0, (0.10, 0.035), (0.225 + 0.005, 0.035))
    (s,) = m.suggestions()
    assert s.x == 0.10 and s.dx == pytest.approx(0.075 - 0.10)


def test_spatial_queries(real_shelf: ShelfSpec) -> None:
    m = WorldModel(real_shelf)
    _fill(m, real_shelf, [(0, 0), (0, 1), (1, 0)])
    a = at(m, *slot(real_shelf, 0, 0)).id
    b = at(m, *slot(real_shelf, 0, 1)).id
    c = at(m, *slot(real_shelf, 1, 0)).id
    assert m.related("behind", a) == [b]
    assert m.related("right_of", a) == [c]
    assert m.related("in_contact", a) == [b]
    assert m.related("in_contact", c) == []
    assert m.related("behind", b) == []


def test_a_failed_place_makes_the_row_front_occupied_until_its_front_object_moves(sim_shelf: ShelfSpec) -> None:
    # the front object's face is 1 mm beyond "in front" by its pose, yet the place found the slot taken
    m = WorldModel(sim_shelf)
    d = sim_shelf.object_type.depth
    x = sim_shelf.row_centre(0)
    seen(m, 1.0, (x, 1.3 * d))
    assert m.rows()[0].front_occupied is False
    m.apply_action(PlaceResult(t=2.0, x=x, y=d / 2, success=False))
    seen(m, 2.5, (x, 1.3 * d))  # seen again where it was: still in the way
    assert m.rows()[0].front_occupied is True
    m.apply_action(PushResult(t=3.0, x=x, y=1.3 * d, distance=d, success=True))
    assert m.rows()[0].front_occupied is False  # pushed back: the slot is free again
