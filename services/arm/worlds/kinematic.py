"""The kinematic world's arm: the shelf's geometry as physics (Eq. 4-5), its camera, and an
effort model of a push: the load rises against a block, so that haptics has a real signal."""

from __future__ import annotations

import math
import random

import rerun as rr

from services.arm.worlds.base import ArmConfig, PushMotion
from services.arm.worlds.camera import CameraRenderer, PinholeCamera
from services.arm.worlds.geometry import KinematicWorld, from_spec, generate
from shared.messages import ArmCommand, CameraFrame, GroundTruth, PushResult

BASE_EFFORTS = (4.0, -12.0, 2.0, 9.0, 0.5, 1.5, 0.2)  # a Panda-like posture's gravity load, Nm


class KinematicArm:
    """The kinematic world (Eq. 4-5 as physics), its camera, and an effort model of a push."""

    def __init__(self, config: ArmConfig) -> None:
        self.config = config
        self.rng = random.Random(config.seed)
        self.world: KinematicWorld = (from_spec(config.shelf, config.initial) if config.initial is not None
                                      else generate(config.shelf, self.rng))
        self.camera = CameraRenderer(PinholeCamera.facing(config.shelf))
        self.clock = 0.0

    def efforts(self, pressing_for: float, moving: int) -> tuple[float, ...]:
        """Joint efforts: the posture's load, a little more per object moved, the press against a block."""
        c = self.config
        extra = 0.05 * moving + min(c.press_limit, c.press_rate * max(0.0, pressing_for))
        norm = math.sqrt(sum(b * b for b in BASE_EFFORTS))
        return tuple(b + extra * b / norm + self.rng.gauss(0.0, c.effort_noise) for b in BASE_EFFORTS)

    def start_push(self, cmd: ArmCommand) -> PushMotion:
        return KinematicPush(self, cmd)

    def place(self, row: int) -> bool:
        self.clock += 3.0
        return self.world.place(row)

    def push_sideways(self, x: float, y: float, dx: float) -> bool:
        self.clock += 3.0
        return self.world.push_sideways(x, y, dx)

    def pass_time(self, seconds: float) -> None:
        self.clock += seconds

    def frame(self, action_id: int) -> CameraFrame:
        img = self.camera.render(self.world, self.rng)
        k = self.camera.camera.matrix
        return CameraFrame(action_id, self.clock, img.shape[1], img.shape[0], float(k[0, 0]), float(k[1, 1]),
                           float(k[0, 2]), float(k[1, 2]), img.tobytes())

    def ground_truth(self) -> GroundTruth:
        return GroundTruth(tuple(self.world.objects), tuple(self.world.row_counts()), self.world.is_full(),
                           round(self.clock, 4))

    def show(self, rec: rr.RecordingStream) -> None:
        pass  # the world model view shows this world well enough

    def close(self) -> None:
        pass


class KinematicPush:
    """Steps of ``push_speed / sample_rate``; against a block the load rises at ``press_rate``."""

    def __init__(self, arm: KinematicArm, cmd: ArmCommand) -> None:
        c = arm.config
        self.arm, self.cmd = arm, cmd
        self.first = arm.world.front_object(cmd.row)
        self.limit = arm.world.free_travel(self.first, {}) if self.first is not None else math.inf
        self.step_length = c.push_speed / c.sample_rate_hz
        self.steps = max(1, math.ceil(cmd.distance / self.step_length))
        self.k = 0
        self.travel = 0.0

    def step(self) -> tuple[float, tuple[float, ...]] | None:
        c = self.arm.config
        if self.k >= self.steps:
            return None
        self.k += 1
        self.travel = min(self.k * self.step_length, self.cmd.distance)
        pressing = (self.travel - self.limit) / c.push_speed if self.travel > self.limit else -1.0
        return self.arm.clock + self.k / c.sample_rate_hz, self.arm.efforts(pressing, 1)

    def preview(self) -> list[tuple[float, tuple[float, ...]]]:
        """Every sample to the push's end, then the generator and the push as they were: the
        samples the push then carries out are these, drawn again (the same run as stepping)."""
        state, k, travel = self.arm.rng.getstate(), self.k, self.travel
        samples = []
        while (sample := self.step()) is not None:
            samples.append(sample)
        self.arm.rng.setstate(state)
        self.k, self.travel = k, travel
        return samples

    def advance(self, samples: int) -> None:
        for _ in range(samples):
            self.step()

    def finish(self, blocked: bool) -> PushResult:
        arm = self.arm
        arm.clock += self.k / arm.config.sample_rate_hz
        if self.first is not None:
            arm.world.push(self.cmd.row, self.travel)  # the chain moves as far as it can, at most this far
        # a blocked push reports how far the pusher got (its own odometry, the filter's lag included)
        return PushResult(arm.clock, self.cmd.x, self.cmd.y, self.cmd.distance, success=not blocked,
                          travel=self.travel if blocked else None)
