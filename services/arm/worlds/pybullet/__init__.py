"""The PyBullet world: a Franka Panda at a shelf open only at the front (thesis Sec. 4.3-4.4).

By concern: :mod:`.scene` (the client, the shelf, the objects and their markers), :mod:`.camera`,
:mod:`.panda` (the robot and its motions), :mod:`.push` (a push, sample by sample, and its
ground truth), :mod:`.arm` (the backend: the actions).

Headless (DIRECT), stepped at the arm's effort sample rate (``arm.sample_rate_hz``, 240 Hz).
The shelf (floor, back, sides, top) stands in front of the robot, centred on its x axis, front
at x = 0.45 m and floor at z = 0.30 m (the knowledge base's shelf pose, when it has one).
Cuboid objects of the shelf's object type carry an ArUco marker on the front face (a textured
quad: a texture on a box shows only a corner of the image on each face), the shelf a marker
at its front-left corner. A camera in front of the shelf, above the robot, renders with
TinyRenderer while the arm waits out of view.

Actions (thesis Sec. 4.3.1 / 4.4.1), each from waypoints through inverse kinematics in
position control with the Panda's force limits (87 / 12 Nm). Transits in free space that
decide nothing are jumps, since they touch nothing (:meth:`.panda.Panda.jump_to`): out of view
after an action, to 5 cm in front of the row before a place or a sideways push. A push's
approach is simulated (:meth:`.panda.Panda.approach_to_push`): its end posture decides the
torques that haptics judges.
- place: the hand holds a new object by its front face (a fixed constraint stands in for the
  gripper) 2 cm in front of the row and slides it into the front slot. It fails when an
  object stands in the front slot.
- push: the hand, fingers into the shelf and the finger axis vertical so that it fits
  between rows, pushes the row's front object back by one object depth at 4 cm/s,
  ``push_height`` above the floor. Every simulation step is one effort sample (the applied
  joint torques); the arm service stops the push on the first blocked verdict.
- sideways push: the side of the hand moves an object along x.

Shelf frame: x from the shelf's left edge (seen from the front), y from the front into the
shelf, z up from the floor. World: the robot's base frame.
"""

from syrepoe.services.arm.worlds.base import GRAZING
from syrepoe.services.arm.worlds.pybullet.arm import PyBulletArm, reach_problem
from syrepoe.services.arm.worlds.pybullet.scene import PyBulletSettings

__all__ = ["GRAZING", "PyBulletArm", "PyBulletSettings", "reach_problem"]
