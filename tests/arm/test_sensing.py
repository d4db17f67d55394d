"""The sensing model (``arm/worlds/sensing.py``) on real rendered images, read by perception's own
ArUco detection; and the force signal's false trigger, judged by the haptic filter."""

from __future__ import annotations

import random

import numpy as np

from syrepoe.services.arm.worlds.base import ArmConfig
from syrepoe.services.arm.worlds.camera import CameraRenderer, PinholeCamera
from syrepoe.services.arm.worlds.geometry import from_spec
from syrepoe.services.arm.worlds.kinematic import KinematicArm
from syrepoe.services.arm.worlds.sensing import SensingModel
from syrepoe.services.haptics.detector import BlockDetector
from syrepoe.services.perception.aruco import MarkerPerception
from syrepoe.shared.markers import MarkerLayout
from syrepoe.shared.messages import ArmCommand
from syrepoe.shared.shelves import grid_shelf

SHELF = grid_shelf(2, 5)
SIZE = MarkerLayout().object_marker_size(SHELF.object_type)
WORLD = from_spec(SHELF, "x....,xx...")  # row 1's second object is hidden: two markers in view


def _seen(model: SensingModel, seed: int) -> list[tuple[float, float]]:
    cam = CameraRenderer(PinholeCamera.facing(SHELF), noise_sigma=0.0)
    rng = random.Random(seed)
    image = model.apply(cam.render(WORLD, rng), cam.camera.matrix, SIZE, SHELF.row_pitch, rng)
    return list(MarkerPerception(SHELF.object_type).detect(image, cam.camera.matrix).poses)


def test_no_rates_leave_the_image_as_it_is() -> None:
    cam = CameraRenderer(PinholeCamera.facing(SHELF))
    image = cam.render(WORLD, random.Random(1))
    assert SensingModel().apply(image, cam.camera.matrix, SIZE, SHELF.row_pitch, random.Random(1)) is image


def test_pose_noise_moves_what_perception_sees_and_the_same_seed_moves_it_the_same() -> None:
    clean = _seen(SensingModel(), 1)
    errors = []
    for seed in range(12):
        noisy = _seen(SensingModel(pose_noise=10.0), seed)
        assert len(noisy) == len(clean) == 2
        errors += [float(np.hypot(a[0] - b[0], a[1] - b[1])) for a, b in zip(sorted(noisy), sorted(clean), strict=True)]
    # 10 mm at 1 m, the markers ~0.45 m away: ~4.5 mm per axis
    assert 0.002 < float(np.mean(errors)) < 0.015
    assert _seen(SensingModel(pose_noise=10.0), 3) == _seen(SensingModel(pose_noise=10.0), 3)


def test_a_missed_marker_is_not_seen() -> None:
    assert _seen(SensingModel(miss_rate=1.0), 1) == []


def test_a_spurious_marker_is_seen_beside_a_real_one() -> None:
    seen = _seen(SensingModel(spurious_rate=1.0), 2)
    assert len(seen) == 3
    extra = [p for p in seen if min(abs(p[0] - SHELF.row_centre(r)) for r in range(SHELF.rows)) > 0.02
             or all(abs(p[1] - o[1]) > 0.02 or abs(p[0] - o[0]) > 0.02 for o in WORLD.objects)]
    assert len(extra) == 1


def test_a_false_trigger_makes_haptics_stop_a_free_push() -> None:
    def blocked(rate: float, seed: int) -> bool:
        sensing = SensingModel(false_trigger_rate=rate)
        arm = KinematicArm(ArmConfig(SHELF, initial="x....,.....", seed=seed, sensing=sensing))
        push = arm.start_push(ArmCommand(1, "push", 0, SHELF.row_centre(0), 0.03, distance=0.06))
        detector = BlockDetector()
        while (sample := push.step()) is not None:
            if detector.update(sample[1]).blocked:
                return True
        return False

    assert not any(blocked(0.0, seed) for seed in range(5))  # free: nothing behind the object
    assert all(blocked(1.0, seed) for seed in range(5))
