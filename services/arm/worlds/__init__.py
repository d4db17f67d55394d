"""The arm's worlds: the backend protocol and config (:mod:`.base`), the shelf's geometry that
every world shares (:mod:`.geometry`: lanes, pushes as physics, the thesis generator, SPEC
strings), the kinematic world (:mod:`.kinematic`, with its camera :mod:`.camera`) and the
PyBullet world with a Franka Panda (:mod:`.pybullet`, loaded only when asked for)."""

from __future__ import annotations

from syrepoe.services.arm.worlds.base import ArmBackend, ArmConfig, PushMotion, WorldName
from syrepoe.services.arm.worlds.kinematic import KinematicArm

__all__ = ["ArmBackend", "ArmConfig", "PushMotion", "WorldName", "make_backend"]


def make_backend(config: ArmConfig) -> ArmBackend:
    """The backend ``config.world`` names, with its initial configuration; ValueError (saying
    why) for a SPEC that does not fit the shelf, or a shelf the world's robot cannot reach."""
    if config.world == "pybullet":
        from syrepoe.services.arm.worlds.pybullet import PyBulletArm  # pybullet loads only when asked for

        return PyBulletArm(config)
    return KinematicArm(config)
