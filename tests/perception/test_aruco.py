"""Marker detection on rendered images of the kinematic world (real OpenCV)."""

from __future__ import annotations

import random

import numpy as np
import pytest

from syrepoe.services.arm.worlds.camera import CameraRenderer, PinholeCamera
from syrepoe.services.arm.worlds.geometry import KinematicWorld, generate
from syrepoe.services.perception.aruco import MarkerPerception, NoShelfMarker
from syrepoe.shared.markers import MarkerLayout
from syrepoe.shared.messages import ShelfSpec
from syrepoe.shared.shelves import grid_shelf, knowledge_base_shelf

REAL = knowledge_base_shelf("real_shelf")
SIM = knowledge_base_shelf("simulated_shelf")
WIDE = grid_shelf(5, 10)


def _errors(world: KinematicWorld, seed: int) -> tuple[list[float], int, int]:
    r = CameraRenderer(PinholeCamera.facing(world.shelf))  # default marker layout
    det = MarkerPerception(world.shelf.object_type).detect(r.render(world, random.Random(seed)), r.camera.matrix)
    truth = [world.objects[i] for i in world.visible()]
    errors = []
    for x, y in truth:
        errors.append(min(float(np.hypot(x - px, y - py)) for px, py in det.poses) if det.poses else 1.0)
    return errors, len(det.poses), len(truth)


@pytest.mark.parametrize("shelf", [REAL, SIM, WIDE], ids=["real", "simulated", "5x10"])
def test_poses_of_the_objects_in_line_of_sight(shelf: ShelfSpec) -> None:
    errors: list[float] = []
    for seed in range(15):
        world = generate(shelf, random.Random(seed))
        e, found, visible = _errors(world, seed)
        assert found == visible, f"seed {seed}: {found} markers for {visible} objects in line of sight"
        errors += e
    # inside the reasoner's pose error margin (20% of 6-7 cm = 12-14 mm); the wide shelf's
    # camera stands 0.9 m back (its image grows with the shelf)
    limit = (0.005, 0.012) if shelf is WIDE else (0.003, 0.008)
    assert float(np.median(errors)) < limit[0] and max(errors) < limit[1]


def test_hidden_objects_give_no_pose() -> None:
    world = KinematicWorld(REAL, [(0.075, 0.035), (0.075, 0.105), (0.075, 0.175)])
    r = CameraRenderer(PinholeCamera.facing(REAL))
    det = MarkerPerception(REAL.object_type).detect(r.render(world, random.Random(0)), r.camera.matrix)
    assert len(det.poses) == 1 and det.poses[0][1] == pytest.approx(0.035, abs=0.004)


def test_same_seed_same_image() -> None:
    world = generate(SIM, random.Random(3))
    r = CameraRenderer(PinholeCamera.facing(SIM))
    a, b = r.render(world, random.Random(5)), r.render(world, random.Random(5))
    assert np.array_equal(a, b)
    assert not np.array_equal(a, r.render(world, random.Random(6)))


def test_no_shelf_marker_and_bad_images() -> None:
    p = MarkerPerception(REAL.object_type)
    with pytest.raises(NoShelfMarker, match="shelf marker"):
        p.detect(np.full((480, 640), 128, np.uint8), PinholeCamera().matrix)
    with pytest.raises(ValueError, match="grey uint8 image"):
        p.detect(np.zeros((480, 640, 3), np.uint8), PinholeCamera().matrix)
    # a shelf marker placed out of view
    off = CameraRenderer(PinholeCamera.facing(REAL), MarkerLayout(shelf_marker_centre=(5.0, 0.0, 0.0)))
    with pytest.raises(NoShelfMarker):
        p.detect(off.render(KinematicWorld(REAL, [(0.075, 0.035)]), random.Random(0)), off.camera.matrix)
