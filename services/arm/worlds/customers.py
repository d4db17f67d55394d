"""Customers between two store visits (the thesis' "external interference", its future work).

A seeded model, the same for every world: it works on the shelf's object poses as the robot
left them, and the world of the next visit is built from what it leaves (kinematic and
PyBullet alike). Each customer takes the front object of a row they can reach into (the front
first: an object behind another is out of reach until that one is gone); now and then one
puts a product back, at the front of a row whose front is free, but not on the row's centre:
askew in its own row or in another row, off the centre by more than the pose margin and at
most 45% of a row pitch, so that only a sideways push (thesis Eq. 3.2) brings it back onto a
row. A put-back that fits nowhere is not made (the customer keeps the product); nor is one
that leaves no room for a hand beside it on the side away from the row's centre (against a
side wall, or a neighbour): the push that brings it back starts there.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

from syrepoe.services.arm.worlds.geometry import KinematicWorld
from syrepoe.shared.config import DEFAULTS, POSE_MARGIN_MAX
from syrepoe.shared.messages import XY, CustomerAction, ShelfSpec


@dataclass(frozen=True)
class CustomerModel:
    """How busy the aisle is between two visits.

    ``takes``: the most objects taken, as a fraction of the shelf's capacity (at least one is
    taken per interval, at most this share; uniform in between); ``misplace``: the chance that
    a customer who took one puts one back off a row centre; ``pose_margin``: the reasoner's pose
    error margin (a fraction of the object's width), which a misplaced product is off by more
    than; ``interval``: simulated seconds from one visit to the next; ``hand_room``: the free space
    a put-back product leaves beside it for the hand."""

    takes: float = DEFAULTS.arm.customer_takes
    misplace: float = DEFAULTS.arm.customer_misplace
    pose_margin: float = DEFAULTS.reasoner.pose_margin
    interval: float = DEFAULTS.arm.customer_interval
    hand_room: float = 0.035  # m beside a put-back product for the hand that pushes it back (fingers 2.4 cm)

    def __post_init__(self) -> None:
        for name in ("takes", "misplace"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"CustomerModel.{name} must be a fraction in [0, 1], got {v!r}")
        if not 0.0 < self.pose_margin < POSE_MARGIN_MAX:
            raise ValueError(f"CustomerModel.pose_margin must be in (0, {POSE_MARGIN_MAX}), got {self.pose_margin!r}")
        if not self.interval >= 0.0:
            raise ValueError(f"CustomerModel.interval must be >= 0 s, got {self.interval!r}")


def visit_customers(shelf: ShelfSpec, objects: tuple[XY, ...], rng: random.Random,
                    model: CustomerModel | None = None) -> tuple[tuple[XY, ...], tuple[CustomerAction, ...]]:
    """The shelf's objects after the customers of one interval, and what each did (``model``:
    default :class:`CustomerModel`)."""
    model = model or CustomerModel()
    world = KinematicWorld(shelf)
    world.objects = list(objects)
    actions: list[CustomerAction] = []
    # at most that share of the capacity, rounded down (round() took 4 of 10 for 35%); at least one
    most = max(1, math.floor(model.takes * shelf.capacity + 1e-9))
    for _ in range(rng.randint(1, most)):
        reachable = [r for r in range(shelf.rows) if world.front_object(r) is not None]
        if not reachable:
            break
        row = rng.choice(reachable)
        front = world.front_object(row)
        assert front is not None
        x, y = world.objects.pop(front)
        actions.append(CustomerAction("take", row, x, y))
        if rng.random() < model.misplace:
            put = _put_back_off_centre(world, rng, model)
            if put is not None:
                actions.append(put)
    return tuple(world.objects), tuple(actions)


def _put_back_off_centre(world: KinematicWorld, rng: random.Random, model: CustomerModel) -> CustomerAction | None:
    """One product put at the front of a row, off its centre (see the module docstring); None if
    it fits nowhere."""
    shelf = world.shelf
    w, d = shelf.object_type.width, shelf.object_type.depth
    low, high = model.pose_margin * w * 1.25, 0.45 * shelf.row_pitch  # clearly beyond the margin
    if low >= high:
        return None
    rows = list(range(shelf.rows))
    rng.shuffle(rows)
    for row in rows:
        for side in rng.sample((-1.0, 1.0), 2):
            x = shelf.row_centre(row) + side * rng.uniform(low, high)
            fits = w / 2 <= x <= shelf.width - w / 2 and not world.intersects(x, d / 2)
            # the hand's room on the far side (from the row's centre), inside the shelf and free
            hand = x + side * (w / 2 + model.hand_room / 2)
            room = 0.0 <= hand - model.hand_room / 2 and hand + model.hand_room / 2 <= shelf.width and not any(
                abs(ox - hand) < w / 2 + model.hand_room / 2 and abs(oy - d / 2) < d for ox, oy in world.objects)
            # the sideways push must find its way onto the row's centre free too
            if fits and room and not world.intersects(shelf.row_centre(row), d / 2):
                world.objects.append((x, d / 2))
                return CustomerAction("misplace", row, x, d / 2)
    return None
