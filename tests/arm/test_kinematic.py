"""The kinematic world: Eq. (4)-(5) as physics, places, line of sight, the thesis generator."""

from __future__ import annotations

import math
import random
from collections.abc import Sequence

import pytest

from syrepoe.services.arm.worlds.base import ArmConfig
from syrepoe.services.arm.worlds.camera import PinholeCamera, pose7
from syrepoe.services.arm.worlds.geometry import KinematicWorld, from_spec, generate
from syrepoe.services.arm.worlds.kinematic import KinematicArm, KinematicPush
from syrepoe.shared.messages import ArmCommand, ObjectType, ShelfSpec
from syrepoe.shared.shelves import knowledge_base_shelf

REAL = knowledge_base_shelf("real_shelf")     # 2 rows x 3, w = d = 0.07
SIM = knowledge_base_shelf("simulated_shelf")  # 2 rows x 5, w = d = 0.06


def ys(world: KinematicWorld, row: int) -> list[float]:
    xc = world.shelf.row_centre(row)
    return sorted(round(y, 4) for x, y in world.objects if abs(x - xc) < world.w)


def test_free_push_moves_the_front_object_by_the_distance() -> None:
    w = from_spec(REAL, "x..,...")
    out = w.push(0, 0.07)
    assert not out.blocked and out.moved == pytest.approx(0.07)
    assert ys(w, 0) == [0.105]


def test_chain_push_moves_what_it_reaches() -> None:
    w = from_spec(SIM, "xx...,.....")
    out = w.push(0, 0.06)
    assert not out.blocked
    assert ys(w, 0) == [0.09, 0.15]


def test_long_chain_push_in_one_step() -> None:
    # the pusher passes the old place of the object it pushes: each moves once
    w = from_spec(SIM, "xxx..,.....")
    out = w.push(0, 0.12)
    assert not out.blocked and ys(w, 0) == [0.15, 0.21, 0.27]


def test_push_into_a_full_row_is_blocked_at_once() -> None:
    w = from_spec(REAL, "xxx,...")
    out = w.push(0, 0.07)
    assert out.blocked and out.moved == 0.0 and out.contact_at == 0.0
    assert ys(w, 0) == [0.035, 0.105, 0.175]


def test_push_is_blocked_when_the_gap_closes() -> None:
    # front at slot 0, one at the back: the front one travels one slot, then the chain is stuck
    w = from_spec(REAL, "x.x,...")
    out = w.push(0, 0.07 * 1.5)
    assert out.blocked and out.contact_at == pytest.approx(0.07)
    assert ys(w, 0) == [0.105, 0.175]


def test_place_needs_a_free_front() -> None:
    w = from_spec(REAL, "x..,...")
    assert not w.place(0)
    assert w.place(1) and w.row_counts() == [1, 1]


def test_place_nudges_an_object_that_is_nearly_out_of_the_way() -> None:
    w = KinematicWorld(REAL, [(0.075, 0.035 + 0.06), (0.225, 0.035 + 0.04)])
    assert w.place(0)  # 1 cm overlap: nudged back to 0.105
    assert sorted(round(y, 4) for x, y in w.objects if x < 0.15) == [0.035, 0.105]
    assert not w.place(1)  # 3 cm overlap: the front is taken


def test_sideways_push() -> None:
    w = KinematicWorld(REAL, [(0.09, 0.035)])
    assert w.push_sideways(0.09, 0.035, -0.015)
    ((x, y),) = w.objects
    assert x == pytest.approx(0.075) and y == 0.035
    assert not w.push_sideways(0.2, 0.2, 0.01)


def _zero_gap() -> ShelfSpec:
    kind = ObjectType(width=0.06, depth=0.06, height=0.15, name="tea")
    return ShelfSpec(width=0.18, depth=0.18, capacity=9, inter_row_distance=0.0, object_type=kind, name="zero_gap")


def test_a_neighbour_a_fraction_of_a_millimetre_into_the_lane_is_nudged_aside() -> None:
    """Rows 0 mm apart: a product 0.3 mm into the next lane gives way to a product slid in beside it
    (placed or pushed), as real products do; one 3 mm into the lane blocks it."""
    shelf = _zero_gap()
    w = KinematicWorld(shelf, [(0.0903, 0.03), (0.15, 0.09)])
    assert w.place(2)
    assert sorted(w.objects) == [(pytest.approx(0.09), 0.03), (0.15, 0.03), (0.15, 0.09)]
    w = KinematicWorld(shelf, [(0.0903, 0.09), (0.15, 0.03)])
    assert not w.push(2, 0.06).blocked and sorted(w.objects) == [(pytest.approx(0.09), 0.09), (0.15, 0.09)]
    w = KinematicWorld(shelf, [(0.093, 0.03)])
    assert not w.place(2)
    # a neighbour against its wall cannot give way: the pushed product, 0.4 mm off its centre, does
    w = KinematicWorld(shelf, [(0.0904, 0.03), (0.15, 0.09)])
    assert not w.push(1, 0.06).blocked and w.objects[0] == pytest.approx((0.09, 0.09))


def test_the_push_the_arm_feels_is_the_one_after_the_neighbour_gave_way() -> None:
    # the block the effort signal shows is decided when the push starts: after the nudge, not before
    # (before, the graze blocked the push at once and the row stayed short)
    arm = KinematicArm(ArmConfig(_zero_gap(), objects=((0.09, 0.03), (0.1503, 0.09)), effort_noise=0.0))
    push = arm.start_push(ArmCommand(1, "push", row=1, x=0.09, y=0.03, distance=0.06))
    assert isinstance(push, KinematicPush) and push.limit == pytest.approx(0.12)


def test_the_generator_keeps_a_row_exactly_one_product_wide_inside_its_walls() -> None:
    kind = ObjectType(width=0.07, depth=0.07, height=0.2, name="milk")
    one_wide = ShelfSpec(width=0.07, depth=0.21, capacity=3, inter_row_distance=0.02, object_type=kind)
    for seed in range(200):  # the jitter of 7 mm put objects through a wall: the arm refused every episode
        assert all(x == pytest.approx(0.035) for x, _ in generate(one_wide, random.Random(seed)).objects)


def test_a_sideways_push_that_would_overshoot_by_a_millimetre_stops_against_the_neighbour() -> None:
    shelf = _zero_gap()
    w = KinematicWorld(shelf, [(0.03, 0.03), (0.105, 0.03)])
    assert w.push_sideways(0.105, 0.03, -0.0159)  # 0.9 mm past the centre, into row 0's product
    assert sorted(w.objects) == [(0.03, 0.03), (pytest.approx(0.09), 0.03)]
    w = KinematicWorld(shelf, [(0.03, 0.03), (0.105, 0.03)])
    assert not w.push_sideways(0.105, 0.03, -0.02)  # 5 mm into it: refused
    w = KinematicWorld(shelf, [(0.145, 0.03)])
    assert w.push_sideways(0.145, 0.03, 0.0055)  # 0.5 mm into the wall: it stops against it
    assert w.objects[0][0] == pytest.approx(0.15)
    w = KinematicWorld(shelf, [(0.105, 0.09)])
    assert not w.push_sideways(0.105, 0.03, -0.005)  # nothing where the hand is: the one behind stays
    assert w.objects == [(0.105, 0.09)]


def test_line_of_sight_needs_half_the_front_face() -> None:
    w = KinematicWorld(SIM, [(0.075, 0.03), (0.075, 0.09), (0.075 + 0.04, 0.15), (0.225, 0.21)])
    # behind the first: hidden; 4 cm to the side of it: 4/6 of its face shows; alone in row 1: seen
    assert w.visible() == [0, 2, 3]
    assert w.visible_fraction(1) == 0.0
    assert w.visible_fraction(2) == pytest.approx(4 / 6)
    w.objects.append((0.225 - 0.04, 0.27))  # 4 cm to the other side, behind row 1's
    assert w.visible_fraction(4) == pytest.approx(4 / 6)


def test_bad_worlds_are_refused() -> None:
    with pytest.raises(ValueError, match="intersect"):
        KinematicWorld(REAL, [(0.075, 0.035), (0.08, 0.05)])
    with pytest.raises(ValueError, match="does not fit"):
        KinematicWorld(REAL, [(0.075, 0.3)])
    with pytest.raises(ValueError, match="has 1 rows, the shelf has 2"):
        from_spec(REAL, "x..")
    with pytest.raises(ValueError, match="expected 3 characters"):
        from_spec(REAL, "x.,...")


def test_generator_follows_the_thesis_and_is_deterministic() -> None:
    a = generate(SIM, random.Random(7)).objects
    b = generate(SIM, random.Random(7)).objects
    assert a == b
    counts = []
    for seed in range(300):
        w = generate(SIM, random.Random(seed))
        counts.append(len(w.objects))
        for x, _ in w.objects:
            row = min(SIM.rows - 1, int(x // SIM.row_pitch))
            assert abs(x - SIM.row_centre(row)) <= 0.006 + 1e-12      # a tenth of the width sideways
        slots = SIM.capacity
        assert 0 <= len(w.objects) <= slots
    mean = sum(counts) / len(counts)
    assert 4.5 < mean < 5.5  # 50% of 10 grid poses


def rotation_of(q: Sequence[float]) -> list[list[float]]:
    """The rotation matrix of the unit quaternion ``q`` = (x, y, z, w)."""
    x, y, z, w = q
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]


@pytest.mark.parametrize("pitch", [0.0, 0.35, -1.2, 3.1])
def test_a_frame_says_where_the_camera_and_the_shelf_are(pitch: float) -> None:
    """The camera's optical frame in the shelf frame: its quaternion turns the optical axes
    (right, down, forward) into the camera's rows (every branch of the conversion: a level camera
    has trace 1, one pitched by 3.1 rad a negative one); the shelf in the world at its location."""
    camera = PinholeCamera(position=(0.1, -0.5, 0.2), pitch=pitch)
    pose = pose7(camera.position, camera.rotation())
    assert pose[:3] == (0.1, -0.5, 0.2)
    assert [v for row in rotation_of(pose[3:]) for v in row] == pytest.approx(
        camera.rotation().T.ravel().tolist(), abs=1e-9)
    shelf = REAL
    frame = KinematicArm(ArmConfig(shelf, None, 1)).frame(0)
    assert frame.camera_pose is not None and frame.camera_pose[1] < 0  # in front of the open face
    x, y, z, theta = shelf.location or (0.0, 0.0, 0.0, 0.0)
    assert frame.shelf_pose == pytest.approx((x, y, z, 0.0, 0.0, math.sin(theta / 2), math.cos(theta / 2)))
