"""A push in the PyBullet world, one effort sample (simulation step) at a time, with the ground
truth of what the world did (blocked or not, when the chain met the block, when it stopped)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from syrepoe.services.arm.worlds.base import GRAZING
from syrepoe.services.arm.worlds.pybullet.panda import FINGERTIPS, Panda
from syrepoe.services.arm.worlds.pybullet.scene import Scene
from syrepoe.shared.messages import ArmCommand, PushResult

LOOK_AHEAD = 48  # samples (0.2 s) simulated ahead for haptics to judge in one batch


@dataclass
class PushRecord:
    """Ground truth about one push, for the benchmark: whether the world blocked it (None: it
    stopped the chain less than GRAZING short of the push's end, so either verdict is right),
    when the chain met the block (simulated seconds) and when the push stopped."""

    should_block: bool | None  # None: the chain stops within GRAZING of the push's end
    blocked: bool
    contact_t: float | None
    stop_t: float


@dataclass
class PyBulletPush:
    """A push of the row's front object: the fingertips go to ``clearance`` in front of the face
    the command names, then move ``clearance + distance`` at ``speed``, one sample per step.
    What the world did goes to ``records`` when it finishes."""

    scene: Scene
    panda: Panda
    cmd: ArmCommand
    speed: float
    records: list[PushRecord]
    k: int = 0
    steps: int = 0
    contact_t: float | None = None
    stop_t: float = 0.0
    front: int | None = None
    free_travel: float = math.inf
    true_y0: float = 0.0
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    face_x: float = 0.0
    saved: tuple[int, int, float, float | None] | None = None  # state, k, clock, contact_t before a preview
    ahead: int = 0  # samples of the last preview
    bump_at: int | None = None  # the sensing model's false trigger: a bump's first sample (None: none)

    def __post_init__(self) -> None:
        a, s, t = self.scene, self.scene.settings, self.scene.shelf.object_type
        z = min(s.push_height, 0.7 * t.height)
        self.face_x = a.to_world(self.cmd.x, self.cmd.y - t.depth / 2, z)[0] - FINGERTIPS  # TCP at the face
        self.start = a.to_world(self.cmd.x, self.cmd.y - t.depth / 2 - s.clearance - FINGERTIPS, z)
        self.panda.approach_to_push(self.start)
        # ground truth, for the benchmark: the row's front object and how far it can go
        w = a.model()
        front = w.front_object(self.cmd.row)
        if front is not None:
            self.free_travel = w.free_travel(front, {})
            on_shelf = w.objects[front]
            poses = a.positions()
            self.front = min(range(len(poses)), key=lambda i: abs(poses[i][0] - on_shelf[0])
                             + abs(poses[i][1] - on_shelf[1]))
            self.true_y0 = on_shelf[1]
        travel = s.clearance + self.cmd.distance
        self.steps = max(1, math.ceil(travel / (self.speed * s.time_step)))

    def step(self) -> tuple[float, tuple[float, ...]] | None:
        a, s = self.scene, self.scene.settings
        if self.k >= self.steps:
            return None
        self.k += 1
        x = self.start[0] + (s.clearance + self.cmd.distance) * self.k / self.steps
        self.panda.hold(self.panda.ik((x, self.start[1], self.start[2]), 50))  # as precise as the approach
        a.step()
        if self.contact_t is None and self.front is not None:
            # the block meets the push when the hand is on the front object and that has gone as
            # far as the chain behind it lets it (true geometry at the push's start)
            body = a.objects[self.front].body
            moved = a.to_shelf(a.p.getBasePositionAndOrientation(body)[0])[1] - self.true_y0
            if moved >= self.free_travel - 0.0003 and a.p.getContactPoints(self.panda.body, body):
                self.contact_t = a.clock
        efforts = self.panda.efforts()
        if self.bump_at is not None and 0 <= (into := self.k - self.bump_at) < 0.1 / s.time_step:
            # the load of a press (250 Nm/s) along the posture's load, for 0.1 s
            norm = math.sqrt(sum(e * e for e in efforts)) or 1.0
            extra = min(15.0, 250.0 * into * s.time_step)
            efforts = tuple(e + extra * e / norm for e in efforts)
        return a.clock, efforts

    def preview(self) -> list[tuple[float, tuple[float, ...]]]:
        """The next ``LOOK_AHEAD`` samples, simulated from a state saved first (the world goes
        back to it unless :meth:`advance` carries the whole stretch out)."""
        if self.saved is None:
            self.saved = (self.scene.p.saveState(), self.k, self.scene.clock, self.contact_t)
        else:
            self._back()
        ahead: list[tuple[float, tuple[float, ...]]] = []
        while len(ahead) < LOOK_AHEAD and (sample := self.step()) is not None:
            ahead.append(sample)
        self.ahead = len(ahead)
        return ahead

    def advance(self, samples: int) -> None:
        """The world stays where the preview left it if the push went through it; else it goes
        back to the saved state and replays ``samples`` steps (bit for bit what the preview did)."""
        if self.saved is None:
            raise RuntimeError("advance without a preview")
        if samples < self.ahead:
            self._back()
            for _ in range(samples):
                self.step()
        self.scene.p.removeState(self.saved[0])
        self.saved = None

    def _back(self) -> None:
        """The world and the push as they were before the preview."""
        assert self.saved is not None
        state, self.k, self.scene.clock, self.contact_t = self.saved
        self.scene.p.restoreState(state)

    def finish(self, blocked: bool) -> PushResult:
        a, panda = self.scene, self.panda
        if self.saved is not None:  # stopped while a preview was being judged: it did not happen
            self.advance(0)
        self.stop_t = a.clock
        panda.hold(panda.joints())  # stop where the hand is
        travel = min(self.cmd.distance, max(0.0, panda.tcp()[0] - self.face_x))
        # the push aims the face the command names ``distance`` back; the true front object
        # would have to go that far from where it really is
        needed = self.cmd.distance + (self.cmd.y - self.true_y0)
        # a chain that stops within GRAZING of the push's end is neither: the hand only grazes the block
        short = needed - self.free_travel
        should_block = True if short > GRAZING else False if short < 0.0005 else None
        self.records.append(PushRecord(should_block, blocked, self.contact_t if should_block else None, self.stop_t))
        a.run(0.05)
        panda.leave()
        return PushResult(a.clock, self.cmd.x, self.cmd.y, self.cmd.distance, success=not blocked,
                          travel=travel if blocked else None)
