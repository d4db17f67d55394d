"""The customers between two store visits: front first, put-backs off a row's centre, seeded."""

from __future__ import annotations

import random
from pathlib import Path

import pytest

from syrepoe.services.arm.worlds.customers import CustomerModel, visit_customers
from syrepoe.services.arm.worlds.geometry import KinematicWorld, from_spec, generate
from syrepoe.shared.messages import ShelfSpec
from syrepoe.shared.planogram import read_planogram
from syrepoe.shared.shelves import knowledge_base_shelf

SIM = knowledge_base_shelf("simulated_shelf")
PLANOGRAM = Path(__file__).parents[2] / "examples" / "store" / "planogram.csv"
STORE = {s.spec.name: s.spec for s in read_planogram(PLANOGRAM)}
FULL = from_spec(SIM, "xxxxx,xxxxx").objects


def _row(shelf: ShelfSpec, x: float) -> int:
    return min(shelf.rows - 1, int(x // shelf.row_pitch))


@pytest.mark.parametrize("seed", range(40))
def test_customers_take_front_first_and_put_back_off_centre(seed: int) -> None:
    start = generate(SIM, random.Random(seed)).objects or FULL
    after, actions = visit_customers(SIM, tuple(start), random.Random(seed), CustomerModel(misplace=0.6))
    world = KinematicWorld(SIM)
    world.objects = list(start)
    for a in actions:
        if a.kind == "take":  # what was taken was the front of its row at the time
            front = world.front_object(a.row)
            assert front is not None and world.objects[front] == (a.x, a.y)
            world.objects.pop(front)
        else:  # at the front of a row, off its centre by more than the pose margin, within the shelf
            off = abs(a.x - SIM.row_centre(a.row))
            assert a.y == SIM.object_type.depth / 2
            assert 0.2 * SIM.object_type.width < off <= 0.45 * SIM.row_pitch + 1e-12
            assert not world.intersects(a.x, a.y)
            side = 1.0 if a.x > SIM.row_centre(a.row) else -1.0  # the hand's room, away from the centre
            edge = a.x + side * (SIM.object_type.width / 2 + CustomerModel.hand_room)
            assert 0.0 <= edge <= SIM.width
            # and free: no front object where the sideways push's hand goes in
            w, d, room = SIM.object_type.width, SIM.object_type.depth, CustomerModel.hand_room
            hand = a.x + side * (w / 2 + room / 2)
            assert not any(abs(ox - hand) < w / 2 + room / 2 and abs(oy - d / 2) < d for ox, oy in world.objects)
            world.objects.append((a.x, a.y))
    assert world.objects == list(after)  # the actions are all that happened
    takes = sum(a.kind == "take" for a in actions)
    assert 1 <= takes <= 3  # 35% of 10, rounded down
    ok = KinematicWorld(SIM)
    for x, y in after:  # no two objects intersect, every one on the shelf
        ok.add(x, y)


def test_the_same_seed_gives_the_same_customers_and_another_seed_others() -> None:
    runs = [visit_customers(SIM, tuple(FULL), random.Random(s)) for s in (3, 3, 4)]
    assert runs[0] == runs[1] and runs[0] != runs[2]


def test_misplaced_products_need_a_sideways_push_in_some_visits() -> None:
    # over seeds, customers do put products off a row's centre (what the store run's sideways pushes fix)
    misplaced = [a for s in range(30) for a in visit_customers(SIM, tuple(FULL), random.Random(s))[1]
                 if a.kind == "misplace"]
    assert len(misplaced) >= 5
    assert {_row(SIM, a.x) for a in misplaced} <= set(range(SIM.rows))


def test_an_empty_shelf_has_nothing_to_take() -> None:
    assert visit_customers(SIM, (), random.Random(1)) == ((), ())


@pytest.mark.parametrize("bad", [{"takes": 1.5}, {"misplace": -0.1}, {"pose_margin": 0.6}, {"interval": -1.0}])
def test_a_bad_customer_model_says_which_value(bad: dict[str, float]) -> None:
    with pytest.raises(ValueError, match=next(iter(bad))):
        CustomerModel(**bad)


@pytest.mark.parametrize("name", ["simulated_shelf", "cereal_oats", "drinks_juice", "real_shelf"])
def test_customers_take_at_most_35_percent_of_the_capacity(name: str) -> None:
    """docs/store.md: "at least one and at most 35% of the capacity per interval" (round() took 4
    of 10 on simulated_shelf, 6 of 16 on cereal_oats, 17 of 48 on drinks_juice). A full shelf, so
    that what they may take is there: over 300 seeds never more than 35% (rounded down; at least
    one where 35% is less than one object), and the most is reached."""
    shelf = STORE[name] if name in STORE else knowledge_base_shelf(name)
    full = tuple((shelf.row_centre(r), (k + 0.5) * shelf.object_type.depth)
                 for r in range(shelf.rows) for k in range(shelf.row_capacity))
    most = max(1, int(0.35 * shelf.capacity))
    taken = [sum(a.kind == "take" for a in visit_customers(shelf, full, random.Random(s), CustomerModel())[1])
             for s in range(300)]
    assert min(taken) >= 1 and max(taken) == most, (shelf.capacity, most, max(taken))
