"""Manipulability propagation, paper Eq. (6)-(8)."""

from __future__ import annotations

from syrepoe.services.reasoner.world_model import WorldModel
from syrepoe.shared.messages import PlaceResult, PushResult, ShelfSpec, SidewaysPushResult
from tests.conftest import at, slot


def _row(m: WorldModel, shelf: ShelfSpec, row: int, depth_indices: list[int], t: float = 1.0) -> None:
    for i, d in enumerate(depth_indices):
        x, y = slot(shelf, row, d)
        m.apply_action(PlaceResult(t=t + i * 0.01, x=x, y=y))


def test_object_at_the_back_is_not_manipulable_and_so_is_the_line_in_front(sim_shelf: ShelfSpec) -> None:
    # Eq. (7): prop_back from the back through a line of touching objects.
    m = WorldModel(sim_shelf)
    _row(m, sim_shelf, 0, [4, 3, 2])
    for d in (2, 3, 4):
        assert at(m, *slot(sim_shelf, 0, d)).manipulable is False


def test_gap_stops_propagation(sim_shelf: ShelfSpec) -> None:
    m = WorldModel(sim_shelf)
    _row(m, sim_shelf, 0, [4, 2])
    assert at(m, *slot(sim_shelf, 0, 4)).manipulable is False
    assert at(m, *slot(sim_shelf, 0, 2)).manipulable is None


def test_block_spreads_to_the_objects_directly_behind(sim_shelf: ShelfSpec) -> None:
    # Eq. (8): prop_front; and Eq. (7) towards the front from the blocked one.
    m = WorldModel(sim_shelf)
    _row(m, sim_shelf, 0, [0, 1, 2, 3])
    x, y = slot(sim_shelf, 0, 1)
    m.apply_action(PushResult(t=2.0, x=x, y=y, distance=0.06, success=False))
    for d in (0, 1, 2, 3):
        assert at(m, *slot(sim_shelf, 0, d)).manipulable is False, d


def test_other_rows_are_untouched(sim_shelf: ShelfSpec) -> None:
    m = WorldModel(sim_shelf)
    _row(m, sim_shelf, 0, [4])
    _row(m, sim_shelf, 1, [3], t=2.0)
    assert at(m, *slot(sim_shelf, 1, 3)).manipulable is None


def test_derived_block_is_withdrawn_when_its_cause_goes(real_shelf: ShelfSpec) -> None:
    # Derived manipulability is recomputed from the evidence every update: once the
    # object is pushed sideways away from the one at the back, it is unknown again.
    m = WorldModel(real_shelf)
    _row(m, real_shelf, 0, [2, 1])
    x, y = slot(real_shelf, 0, 1)
    assert at(m, x, y).manipulable is False
    m.apply_action(SidewaysPushResult(t=2.0, x=x, y=y, dx=real_shelf.row_pitch))
    assert at(m, x + real_shelf.row_pitch, y).manipulable is None
    assert at(m, *slot(real_shelf, 0, 2)).manipulable is False
