"""What the arm service needs of a world: the backend protocol, a push under way, the config.

A backend carries out the actions (thesis Sec. 4.3.1): place a new object at the
front of a row, push the front object of a row back, push an object sideways; it
takes camera images and knows the ground truth. A push runs as a :class:`PushMotion`
that the service steps one effort sample at a time, so that it can stop the push on
the first blocked verdict of the haptics service.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Literal, Protocol, runtime_checkable

if TYPE_CHECKING:  # rerun costs ~0.4 s to import: only a recorded run loads it
    from syrepoe.shared.recording import Recording

import numpy as np
from numpy.typing import NDArray

from syrepoe.services.arm.worlds.customers import CustomerModel
from syrepoe.services.arm.worlds.geometry import KinematicWorld, from_spec, generate
from syrepoe.services.arm.worlds.sensing import SensingModel
from syrepoe.shared.config import DEFAULTS, StackConfig
from syrepoe.shared.markers import MarkerLayout
from syrepoe.shared.messages import XY, ArmCommand, CameraFrame, GroundTruth, JointTrajectory, PushResult, ShelfSpec

WorldName = Literal["kinematic", "pybullet"]
GRAZING = 0.003  # m: a push whose chain stops this little short of its end may count as blocked or not


@dataclass(frozen=True)
class ArmConfig:
    """How the arm and its world behave. ``shelf`` None: the arm was started without one and has
    no world until a work order names a shelf (``EpisodeReset.shelf``)."""

    shelf: ShelfSpec | None
    initial: str | None = None      # a SPEC; None: the thesis generator
    seed: int = 0
    world: WorldName = DEFAULTS.arm.world
    sample_rate_hz: float = DEFAULTS.arm.sample_rate_hz
    push_speed: float = DEFAULTS.arm.push_speed  # m/s
    press_rate: float = 250.0       # Nm/s: how fast the load grows against a block (kinematic)
    press_limit: float = 15.0       # Nm above the free load: the force limit (kinematic)
    effort_noise: float = 0.05      # Nm (kinematic)
    verdict_timeout: float = DEFAULTS.arm.verdict_timeout  # s: haptics must answer every sample
    journal: Path | None = None     # the world's log of what it executed (syrepoe.services.arm.journal)
    objects: tuple[XY, ...] | None = None  # the objects the world starts with (a store visit's); before initial
    start_time: float = 0.0         # s on the world's clock at its start (a store visit goes on from the last)
    customers: CustomerModel = field(default_factory=CustomerModel)  # between two store visits
    sensing: SensingModel = field(default_factory=SensingModel)  # what the camera and the force signal get wrong

    @classmethod
    def of(cls, settings: StackConfig, shelf: ShelfSpec | None, initial: str | None = None, seed: int = 0,
           journal: Path | None = None) -> ArmConfig:
        """The arm the stack's configuration gives, at ``shelf`` (its customers use the reasoner's
        pose margin: a misplaced product is off by more)."""
        a = settings.arm
        customers = CustomerModel(a.customer_takes, a.customer_misplace, settings.reasoner.pose_margin,
                                  a.customer_interval)
        sensing = SensingModel(a.pose_noise, a.miss_rate, a.spurious_rate, a.false_trigger_rate)
        return cls(shelf, initial, seed, a.world, a.sample_rate_hz, a.push_speed, verdict_timeout=a.verdict_timeout,
                   journal=journal, customers=customers, sensing=sensing)

    def sensed(self, image: NDArray[np.uint8], camera: NDArray[np.float64], rng: random.Random) -> NDArray[np.uint8]:
        """A world's clean image as the sensing model's camera gives it (drawn from ``rng``)."""
        shelf = self.world_shelf()
        return self.sensing.apply(image, camera, MarkerLayout().object_marker_size(shelf.object_type),
                                  shelf.row_pitch, rng)

    def world_shelf(self) -> ShelfSpec:
        """The shelf; ValueError if there is none (no world can be built yet)."""
        if self.shelf is None:
            raise ValueError("the arm has no shelf: it was started without one and no work order has named one "
                             "yet (an episode reset with a shelf)")
        return self.shelf

    def start_world(self, rng: random.Random) -> KinematicWorld:
        """The objects the world starts with: ``objects``, else the SPEC ``initial``, else the thesis
        generator drawing from ``rng``."""
        shelf = self.world_shelf()
        if self.objects is not None:  # as a world left them (a physics world's contacts may overlap by a hair)
            world = KinematicWorld(shelf)
            world.objects = list(self.objects)
            return world
        return from_spec(shelf, self.initial) if self.initial is not None else generate(shelf, rng)


class PushMotion(Protocol):
    """A push under way, one effort sample at a time."""

    def step(self) -> tuple[float, tuple[float, ...]] | None:
        """Moves on by one sample: (simulated time, joint efforts), or None once the push
        has covered its distance."""

    def finish(self, blocked: bool) -> PushResult:
        """Ends the push (``blocked``: haptics stopped it) and says what happened."""


@runtime_checkable
class ForeseeablePush(PushMotion, Protocol):
    """A push whose next samples the world can tell before it carries them out, so that haptics
    can judge them in one batch: the kinematic world knows the whole push (its efforts do not
    depend on being stopped); PyBullet simulates a stretch ahead and goes back if the push stops
    inside it (its replay is bit for bit the same)."""

    def preview(self) -> list[tuple[float, tuple[float, ...]]]:
        """The next samples the push would give (all of them, or the world's stretch ahead);
        empty once it has covered its distance. Until :meth:`advance`, the push is where it was."""

    def advance(self, samples: int) -> None:
        """Carries the push out for the first ``samples`` samples of the last preview (as that
        many ``step`` calls)."""


JOINT_RATE = 30.0  # Hz: how often a world samples its joints for arm/joints (a viewer's frame rate)
PANDA_JOINTS = tuple(f"panda_joint{k}" for k in range(1, 8))  # the Panda's arm joints, as its URDF names them


class ArmBackend(Protocol):
    """A world the arm acts in."""

    @property
    def clock(self) -> float:
        """Simulated seconds."""

    def start_push(self, cmd: ArmCommand) -> PushMotion: ...

    def place(self, row: int) -> bool: ...

    def push_sideways(self, x: float, y: float, dx: float) -> bool: ...

    def pass_time(self, seconds: float) -> None:
        """Lets simulated time pass (the motion between actions)."""

    def frame(self, action_id: int) -> CameraFrame: ...

    def ground_truth(self) -> GroundTruth: ...

    def joints(self, action_id: int) -> JointTrajectory | None:
        """The joints' samples since the last call (action ``action_id``'s), None if there were none."""

    def show(self, rec: Recording) -> None:
        """Logs the simulated scene (where the backend has one)."""

    def close(self) -> None: ...
