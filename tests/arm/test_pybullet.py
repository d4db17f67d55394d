"""The PyBullet world: real physics, real joint torques through the thesis filter, real
rendering through ArUco detection."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from syrepoe.services.arm.worlds import ArmConfig
from syrepoe.services.arm.worlds.base import ForeseeablePush
from syrepoe.services.arm.worlds.pybullet import PyBulletArm
from syrepoe.services.haptics.detector import BlockDetector
from syrepoe.services.perception.aruco import MarkerPerception
from syrepoe.shared.messages import ArmCommand, CameraFrame, PushResult, ShelfSpec
from syrepoe.shared.shelves import grid_shelf
from tests.arm.test_kinematic import rotation_of

SHELF: ShelfSpec = grid_shelf(2, 3)  # the real shelf: milk cartons
D = SHELF.object_type.depth


@pytest.fixture
def world(request: pytest.FixtureRequest) -> Iterator[PyBulletArm]:
    spec, seed = request.param
    arm = PyBulletArm(ArmConfig(SHELF, spec, seed, world="pybullet"))
    try:
        yield arm
    finally:
        arm.close()


def push(arm: PyBulletArm, row: int, x: float, y: float) -> PushResult:
    """A push with the haptics service's filter in the loop, as the arm service runs it."""
    motion = arm.start_push(ArmCommand(1, "push", row=row, x=x, y=y, distance=D))
    detector, blocked = BlockDetector(), False
    while (sample := motion.step()) is not None:
        if detector.update(sample[1]).blocked:
            blocked = True
            break
    return motion.finish(blocked)


def detect(arm: PyBulletArm) -> tuple[tuple[float, float], ...]:
    f: CameraFrame = arm.frame(0)
    image = np.frombuffer(f.pixels, dtype=np.uint8).reshape(f.height, f.width)
    k = np.array([[f.fx, 0.0, f.cx], [0.0, f.fy, f.cy], [0.0, 0.0, 1.0]])
    return MarkerPerception(SHELF.object_type).detect(image, k).poses


@pytest.mark.parametrize("world", [("...,...", 1)], indirect=True)
def test_the_shelf_is_open_at_the_front_and_closed_around_its_floor(world: PyBulletArm) -> None:
    # nothing of the shelf stands in front of its floor (y < 0), where the hand comes in; the sides
    # and the back close it, one panel thick
    scene, panel = world.scene, world.scene.settings.panel
    boxes = []
    for body in scene.shelf_bodies:
        lo, hi = (scene.to_shelf(c) for c in world.scene.p.getAABB(body))
        boxes.append([(min(a, b), max(a, b)) for a, b in zip(lo, hi, strict=True)])
    x0, x1 = min(b[0][0] for b in boxes), max(b[0][1] for b in boxes)
    y0, y1 = min(b[1][0] for b in boxes), max(b[1][1] for b in boxes)
    margin = 0.002  # PyBullet pads an AABB by its collision margin
    assert abs(y0) < margin and abs(y1 - (SHELF.depth + panel)) < margin
    assert abs(x0 + panel) < margin and abs(x1 - (SHELF.width + panel)) < margin


@pytest.mark.parametrize("world", [("x..,...", 1)], indirect=True)
def test_free_push_moves_the_carton_and_does_not_trigger(world: PyBulletArm) -> None:
    r = push(world, 0, SHELF.row_centre(0), D / 2)
    assert r.success and r.travel is None
    (truth,) = world.pushes
    assert (truth.should_block, truth.blocked) == (False, False)
    (_, y), = world.ground_truth().objects
    assert y == pytest.approx(1.5 * D, abs=0.01)  # one depth back


@pytest.mark.parametrize("world", [("xxx,...", 1)], indirect=True)
def test_blocked_push_triggers_on_the_real_torques_and_stops_at_once(world: PyBulletArm) -> None:
    before = world.ground_truth().objects
    r = push(world, 0, SHELF.row_centre(0), D / 2)
    assert not r.success and r.travel is not None and r.travel < 0.01
    (truth,) = world.pushes
    assert truth.should_block and truth.blocked and truth.contact_t is not None
    assert truth.stop_t - truth.contact_t < 0.1  # simulated seconds: stopped before the joints saturate
    after = world.ground_truth().objects  # nothing shoved out of place
    by_depth = sorted(before, key=lambda o: o[1]), sorted(after, key=lambda o: o[1])
    assert max(abs(a[1] - b[1]) for a, b in zip(*by_depth, strict=True)) < 0.005


@pytest.mark.parametrize("world", [(".x.,xx.", 3)], indirect=True)
def test_marker_poses_on_a_rendered_scene(world: PyBulletArm) -> None:
    seen = detect(world)
    truth = world.ground_truth().objects
    # line of sight from the front: the front object of each row (row 1's second is hidden)
    assert len(seen) == 2
    for x, y in seen:
        error = min(np.hypot(x - tx, y - ty) for tx, ty in truth)
        assert error < 0.010, (seen, truth)


@pytest.mark.parametrize("world", [("x..,xx.", 1)], indirect=True)
def test_place_fills_a_free_front_and_fails_on_a_taken_one(world: PyBulletArm) -> None:
    assert not world.place(0)                         # row 0's front slot is taken
    assert world.ground_truth().row_counts == (1, 2)
    push(world, 1, SHELF.row_centre(1), D / 2)         # row 1: both back one depth
    assert world.place(1)
    assert world.ground_truth().row_counts == (1, 3)
    assert world.ground_truth().full is False
    # upright and facing the camera, as the hand held it: its marker is seen where it stands
    assert any(abs(x - SHELF.row_centre(1)) < 0.01 and abs(y - D / 2) < 0.015 for x, y in detect(world))


def test_same_seed_same_run() -> None:
    runs = []
    for _ in range(2):
        arm = PyBulletArm(ArmConfig(SHELF, None, 7, world="pybullet"))
        try:
            arm.place(0)
            front = min((o for o in arm.ground_truth().objects if o[0] > SHELF.width / 2), key=lambda o: o[1],
                        default=(SHELF.row_centre(1), D / 2))
            push(arm, 1, front[0], front[1])
            runs.append((arm.ground_truth(), arm.frame(1).pixels))
        finally:
            arm.close()
    assert runs[0] == runs[1]


def test_a_shelf_out_of_reach_is_refused() -> None:
    with pytest.raises(ValueError, match="out of the Panda's reach"):
        PyBulletArm(ArmConfig(grid_shelf(5, 10), None, 1, world="pybullet"))


@pytest.mark.parametrize("world", [("...,...", 1)], indirect=True)
def test_sideways_push_moves_a_carton_back_towards_its_row_centre(world: PyBulletArm) -> None:
    t = SHELF.object_type
    world.scene.spawn(*world.scene.to_world(0.09, D / 2, t.height / 2 + 0.0005))  # 15 mm right of row 0's centre
    world.pass_time(0.3)
    assert world.push_sideways(0.09, D / 2, -0.015)
    ((x, _),) = world.ground_truth().objects
    assert abs(x - SHELF.row_centre(0)) < 0.008


@pytest.mark.parametrize("world", [("...,...", 1)], indirect=True)
def test_a_sideways_push_that_cannot_move_the_carton_says_so(world: PyBulletArm) -> None:
    t = SHELF.object_type
    world.scene.spawn(*world.scene.to_world(t.width / 2 + 0.001, D / 2, t.height / 2 + 0.0005))  # 1 mm off the wall
    world.pass_time(0.3)
    assert not world.push_sideways(t.width / 2 + 0.001, D / 2, -0.015)  # into the wall: it moved 1 mm of 15


def batched_push(arm: PyBulletArm, row: int, x: float, y: float) -> tuple[PushResult, list[tuple[float, ...]]]:
    """The same push in stretches simulated ahead (as the arm service sends them to haptics):
    the result and every effort sample carried out."""
    motion = arm.start_push(ArmCommand(1, "push", row=row, x=x, y=y, distance=D))
    assert isinstance(motion, ForeseeablePush)
    detector, blocked, done = BlockDetector(), False, []
    while not blocked and (ahead := motion.preview()):
        n = 0
        for _, efforts in ahead:
            n += 1
            if detector.update(efforts).blocked:
                blocked = True
                break
        motion.advance(n)
        done += [e for _, e in ahead[:n]]
    return motion.finish(blocked), done


@pytest.mark.parametrize("spec", ["xxx,...", "x..,..."])
def test_a_push_simulated_ahead_is_the_push_stepped(spec: str) -> None:
    # blocked inside a stretch (the world goes back and replays) and free: the same world, bit for bit
    runs = []
    for batched in (False, True):
        arm = PyBulletArm(ArmConfig(SHELF, spec, 1, world="pybullet"))
        try:
            if batched:
                result, _ = batched_push(arm, 0, SHELF.row_centre(0), D / 2)
            else:
                result = push(arm, 0, SHELF.row_centre(0), D / 2)
            runs.append((result, arm.ground_truth(), arm.panda.joints(), arm.frame(1).pixels))
        finally:
            arm.close()
    assert runs[0] == runs[1]
    assert runs[0][0].success == (spec == "x..,...")


@pytest.mark.parametrize("world", [("x..,...", 2)], indirect=True)
def test_an_image_redrawn_where_objects_moved_is_the_whole_render(world: PyBulletArm) -> None:
    # bit for bit, after a place and a push (which shake the other objects too)
    camera = world.camera
    first = camera.image()
    assert np.array_equal(first, camera.render_window(0, 0, camera.width, camera.height))
    assert world.place(1)
    push(world, 0, SHELF.row_centre(0), D / 2)
    world.pass_time(0.5)
    redrawn = camera.image()
    assert np.array_equal(redrawn, camera.render_window(0, 0, camera.width, camera.height))
    assert not np.array_equal(redrawn, first)


@pytest.mark.parametrize("world", [("x..,...", 1)], indirect=True)
def test_a_frame_says_where_the_camera_and_the_shelf_are(world: PyBulletArm) -> None:
    """A point of the shelf projected with the frame's camera pose and intrinsics lands where
    PyBullet's own view and projection matrices put it (within half a pixel: the principal point
    at (w - 1) / 2); the shelf's pose takes shelf coordinates to the world's."""
    f = world.frame(0)
    assert f.camera_pose is not None and f.shelf_pose is not None
    scene, camera = world.scene, world.camera
    for point in ((0.05, 0.03, 0.05), (0.25, 0.2, 0.1), (0.0, 0.0, 0.0)):
        clip = camera._camera @ np.array([*scene.to_world(*point), 1.0])
        ndc = clip[:3] / clip[3]
        expected = ((ndc[0] + 1) / 2 * f.width, (1 - ndc[1]) / 2 * f.height)
        x, y, z, *q = f.camera_pose
        seen = np.array(rotation_of(q)).T @ (np.array(point) - (x, y, z))
        assert seen[2] > 0  # in front of the camera
        assert (f.fx * seen[0] / seen[2] + f.cx, f.fy * seen[1] / seen[2] + f.cy) == pytest.approx(expected, abs=0.6)
        x, y, z, *q = f.shelf_pose
        assert np.array(rotation_of(q)) @ np.array(point) + (x, y, z) == pytest.approx(scene.to_world(*point), abs=1e-9)
