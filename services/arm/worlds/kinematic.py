"""The kinematic world's arm: the shelf's geometry as physics (Eq. 4-5), its camera, and an
effort model of a push: the load rises against a block, so that haptics has a real signal."""

from __future__ import annotations

import math
import random
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # rerun costs ~0.4 s to import: only a recorded run loads it
    from syrepoe.shared.recording import Recording

from syrepoe.services.arm.worlds.base import GRAZING, JOINT_RATE, PANDA_JOINTS, ArmConfig, PushMotion
from syrepoe.services.arm.worlds.camera import CameraRenderer, PinholeCamera, pose7, shelf_pose
from syrepoe.services.arm.worlds.geometry import KinematicWorld
from syrepoe.shared.messages import ArmCommand, CameraFrame, GroundTruth, JointTrajectory, PushResult, PushTruth

BASE_EFFORTS = (4.0, -12.0, 2.0, 9.0, 0.5, 1.5, 0.2)  # a Panda-like posture's gravity load, Nm


class KinematicArm:
    """The kinematic world (Eq. 4-5 as physics), its camera, and an effort model of a push."""

    def __init__(self, config: ArmConfig) -> None:
        self.config = config
        self.rng = random.Random(config.seed)
        self.world: KinematicWorld = config.start_world(self.rng)
        self.camera = CameraRenderer(PinholeCamera.facing(config.world_shelf()))
        self.clock = config.start_time
        self.pushes: list[PushTruth] = []  # what the world knows of each push (the ground truth has them)
        self.joint_samples: list[tuple[float, tuple[float, ...]]] = []  # (t, efforts) since the last joints()

    def load(self, pressing_for: NDArray[np.float64], moving: int) -> NDArray[np.float64]:
        """The effort model, without noise, for each time pressing against a block (< 0: not
        pressing): the posture's load, a little more per object moved, and the press, which rises
        at ``press_rate`` up to the force limit. One row of joint efforts (Nm) per time."""
        c = self.config
        extra = 0.05 * moving + np.minimum(c.press_limit, c.press_rate * np.maximum(0.0, pressing_for))
        base = np.asarray(BASE_EFFORTS)
        rows: NDArray[np.float64] = base + extra[:, None] * (base / np.linalg.norm(base))
        return rows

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
        k = self.camera.camera.matrix
        img = self.config.sensed(self.camera.render(self.world, self.rng), k, self.rng)
        cam = self.camera.camera
        return CameraFrame(action_id, self.clock, img.shape[1], img.shape[0], float(k[0, 0]), float(k[1, 1]),
                           float(k[0, 2]), float(k[1, 2]), img.tobytes(), pose7(cam.position, cam.rotation()),
                           shelf_pose(self.config.world_shelf()))

    def joints(self, action_id: int) -> JointTrajectory | None:
        """The efforts it modelled during the push since the last call (no positions: this world
        models no joints' motion)."""
        samples, self.joint_samples = self.joint_samples, []
        if not samples:
            return None
        return JointTrajectory(action_id, PANDA_JOINTS, tuple(t for t, _ in samples),
                               efforts=tuple(e for _, e in samples))

    def ground_truth(self) -> GroundTruth:
        return GroundTruth(tuple(self.world.objects), tuple(self.world.row_counts()), self.world.is_full(),
                           round(self.clock, 4), tuple(self.pushes))

    def show(self, rec: Recording) -> None:
        pass  # the world model view shows this world well enough

    def close(self) -> None:
        pass


class KinematicPush:
    """Steps of ``push_speed / sample_rate``; against a block the load rises at ``press_rate``.

    The whole push is known when it starts (its samples do not depend on being stopped), so
    its samples are computed at once, with noise from a generator of its own seeded from the
    world's: stepping it and foreseeing it (:meth:`preview`, :meth:`advance`) are the same push.
    """

    def __init__(self, arm: KinematicArm, cmd: ArmCommand) -> None:
        c = arm.config
        self.arm, self.cmd = arm, cmd
        arm.world.make_way(cmd.row)  # before the block is known: a neighbour that only grazes the lane gives way
        self.first = arm.world.front_object(cmd.row)
        self.limit = arm.world.free_travel(self.first, {}) if self.first is not None else math.inf
        self.step_length = c.push_speed / c.sample_rate_hz
        self.steps = max(1, math.ceil(cmd.distance / self.step_length))
        self.k = 0
        self.travel = 0.0
        k = np.arange(1, self.steps + 1)
        travel = np.minimum(k * self.step_length, cmd.distance)
        pressing = np.where(travel > self.limit, (travel - self.limit) / c.push_speed, -1.0)
        noise = np.random.default_rng(arm.rng.getrandbits(32)).normal(0.0, c.effort_noise, (self.steps, 7))
        if c.sensing.false_trigger_rate > 0 and arm.rng.random() < c.sensing.false_trigger_rate:
            # a bump with nothing behind it: the load of a press for 0.1 s, somewhere in the push
            start = arm.rng.randrange(self.steps)
            bump = np.arange(self.steps) - start
            pressing = np.where((bump >= 0) & (bump < 0.1 * c.sample_rate_hz), bump / c.sample_rate_hz, pressing)
        self._times = (arm.clock + k / c.sample_rate_hz).tolist()
        self._efforts = [tuple(row) for row in (arm.load(pressing, 1) + noise).tolist()]

    def step(self) -> tuple[float, tuple[float, ...]] | None:
        if self.k >= self.steps:
            return None
        self.k += 1
        self.travel = min(self.k * self.step_length, self.cmd.distance)
        return self._times[self.k - 1], self._efforts[self.k - 1]

    def preview(self) -> list[tuple[float, tuple[float, ...]]]:
        """Every sample from here to the push's end; nothing moves."""
        return list(zip(self._times[self.k:], self._efforts[self.k:], strict=True))

    def advance(self, samples: int) -> None:
        self.k = min(self.steps, self.k + samples)
        self.travel = min(self.k * self.step_length, self.cmd.distance)

    def finish(self, blocked: bool) -> PushResult:
        arm = self.arm
        every = max(1, round(arm.config.sample_rate_hz / JOINT_RATE))  # the samples that happened, at JOINT_RATE
        arm.joint_samples += [(self._times[i], self._efforts[i]) for i in range(self.k)
                              if i % every == 0 or i == self.k - 1]
        arm.clock += self.k / arm.config.sample_rate_hz
        # as PyBullet's: a chain that stops within GRAZING of the push's end may count either way;
        # contact to stop in simulated time (the arm waits for every verdict: a slow link cannot lengthen it)
        short = self.cmd.distance - self.limit
        should_block = True if short > GRAZING else False if short < 0.0005 else None
        contact = None if not should_block or self.travel <= self.limit else round(
            1000.0 * (self.travel - self.limit) / arm.config.push_speed, 3)
        arm.pushes.append(PushTruth(should_block, blocked, contact))
        if self.first is not None:
            arm.world.push(self.cmd.row, self.travel)  # the chain moves as far as it can, at most this far
        # a blocked push reports how far the pusher got (its own odometry, the filter's lag included)
        return PushResult(arm.clock, self.cmd.x, self.cmd.y, self.cmd.distance, success=not blocked,
                          travel=self.travel if blocked else None)
