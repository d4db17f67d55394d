"""The PyBullet world: a Franka Panda at a shelf open only at the front (thesis Sec. 4.3-4.4).

Headless (DIRECT), stepped at 240 Hz. The shelf (floor, back, sides, top) stands in front
of the robot, centred on its x axis, front at x = 0.45 m and floor at z = 0.30 m (the
knowledge base's shelf pose, when it has one). Cuboid objects of the shelf's object type
carry an ArUco marker on the front face (a textured quad: FIELD-NOTES), the shelf a marker
at its front-left corner. A camera in front of the shelf, above the robot, renders with
TinyRenderer while the arm waits out of view.

Actions (thesis Sec. 4.3.1 / 4.4.1), each from waypoints through inverse kinematics in
position control with the Panda's force limits (87 / 12 Nm):
- place: a new object appears at the supply pose beside the robot; the hand takes it by its
  front face (a fixed constraint stands in for the gripper), carries it in front of the row
  and slides it into the front slot. It fails when an object stands in the front slot.
- push: the hand, fingers into the shelf and the finger axis vertical so that it fits
  between rows, pushes the row's front object back by one object depth at 4 cm/s,
  ``push_height`` above the floor. Every simulation step is one effort sample (the applied
  joint torques); the arm service stops the push on the first blocked verdict.
- sideways push: the side of the hand moves an object along x.

Shelf frame: x from the shelf's left edge (seen from the front), y from the front into the
shelf, z up from the floor. World: the robot's base frame.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import os
import random
import shutil
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np
import rerun as rr

from services.arm.backend import ArmConfig, PushMotion
from services.arm.kinematic import KinematicWorld, from_spec, generate
from shared.markers import SHELF_MARKER_ID, MarkerLayout
from shared.messages import ArmCommand, CameraFrame, GroundTruth, PushResult, PushTruth, ShelfSpec


@contextlib.contextmanager
def _c_stdout_to_stderr() -> Iterator[None]:
    """PyBullet's C code prints banners ("pybullet build time", "argv[0]=") on stdout, where
    ``syrepoe episode --json`` writes its report: send them to stderr instead."""
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    try:
        yield
    finally:
        # C's stdout is buffered when it is not a terminal: flush it while it still goes to stderr
        ctypes.CDLL(None).fflush(None)
        os.dup2(saved, 1)
        os.close(saved)


with _c_stdout_to_stderr():
    import pybullet as pb
    import pybullet_data
    from pybullet_utils.bullet_client import BulletClient


ARM_JOINTS = tuple(range(7))
FINGERS = (9, 10)
TCP = 11  # panda_grasptarget: between the fingertips
FORCE_LIMITS = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
LOWER = (-2.9, -1.8, -2.9, -3.07, -2.9, -0.08, -2.9)
UPPER = (2.9, 1.8, 2.9, -0.07, 2.9, 3.8, 2.9)
RANGES = tuple(u - lo for lo, u in zip(LOWER, UPPER, strict=True))
REST = (0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8)          # the IK's preferred posture at the shelf
AWAY = (-1.6, -1.0, 0.0, -2.6, 0.0, 1.8, 0.8)         # swung to the right, out of the camera's view
# hand frame in the world: approach axis (z) into the shelf (+x), finger axis (y) vertical
HAND_DOWN_THE_SHELF = (0.5, 0.5, 0.5, 0.5)  # quaternion (x, y, z, w) of [[0,0,1],[1,0,0],[0,1,0]]
FINGERTIPS = 0.0075  # how far the fingertips reach beyond the TCP along the approach axis (measured: first contact)
FINGER_HALF_WIDTH = 0.012  # of the closed fingers across the hand (the side that pushes sideways)
MIN_REACH = 0.34  # x below which the hand, fingers forward, cramps the arm (joint 4 at its limit)
GRAZING = 0.003  # m: a push whose chain stops this little short of its end may count as blocked or not
QUAD_OBJ = """v -0.5 -0.5 0\nv 0.5 -0.5 0\nv 0.5 0.5 0\nv -0.5 0.5 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1
vn 0 0 1\nf 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n"""


@dataclass(frozen=True)
class PyBulletSettings:
    """The scene and the motions (metres, seconds, kilograms)."""

    time_step: float = 1.0 / 240.0
    shelf_front: float = 0.45          # x of the shelf's open front
    shelf_floor: float = 0.30          # z of the shelf's floor
    panel: float = 0.02                # thickness of the back, sides and top
    lip: float = 0.08                  # the floor's front face, below the floor, carries the shelf marker
    headroom: float = 0.10             # between the objects' tops and the shelf's top
    push_height: float = 0.105         # of the hand above the floor (FIELD-NOTES)
    clearance: float = 0.03            # the hand stops this far in front of a face before a push
    move_speed: float = 0.15           # m/s of the hand between waypoints
    object_mass: float = 0.5
    friction: float = 0.3              # objects and shelf floor (PyBullet multiplies the two)
    supply: tuple[float, float] = (0.42, 0.30)  # (x, y) of a new object on the supply table, left of the shelf
    image_width: int = 640
    image_height: int = 480
    fov: float = 50.0                  # vertical, degrees
    pixel_noise: float = 2.0           # grey levels
    nudge: float = 0.2                 # a place pushes an object that overlaps its slot by up to this many depths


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
class _Object:
    body: int
    marker: int


def check_reach(shelf: ShelfSpec) -> None:
    """ValueError (saying why) if the Panda cannot reach every row of ``shelf`` (an empty one is
    built to find out, without objects)."""
    PyBulletArm(ArmConfig(shelf, ",".join("." * shelf.row_capacity for _ in range(shelf.rows)), 0,
                          world="pybullet")).close()


class PyBulletArm:
    """The PyBullet backend of the arm service (see the module docstring)."""

    def __init__(self, config: ArmConfig, settings: PyBulletSettings | None = None) -> None:
        self.config = config
        self.settings = s = settings or PyBulletSettings()
        self.shelf: ShelfSpec = config.shelf
        self.rng = random.Random(config.seed)
        start = (from_spec(self.shelf, config.initial) if config.initial is not None
                 else generate(self.shelf, self.rng))
        if self.shelf.location is not None:  # the knowledge base's shelf pose: front and floor
            s = self.settings = replace(s, shelf_front=self.shelf.location[0], shelf_floor=self.shelf.location[2])
        self.layout = MarkerLayout()
        self.clock = 0.0
        self.pushes: list[PushRecord] = []
        self._tmp = Path(tempfile.mkdtemp(prefix="syrepoe-pybullet-"))
        (self._tmp / "quad.obj").write_text(QUAD_OBJ, encoding="utf-8")
        self._textures: dict[int, int] = {}
        self._dictionary = cv2.aruco.getPredefinedDictionary(self.layout.dictionary)
        with _c_stdout_to_stderr():
            self.p = BulletClient(connection_mode=pb.DIRECT)
        self.p.setAdditionalSearchPath(pybullet_data.getDataPath())
        self.p.setPhysicsEngineParameter(fixedTimeStep=s.time_step, deterministicOverlappingPairs=1,
                                     numSolverIterations=200)  # stiff chains: a full row blocks like a wall
        self.p.setGravity(0.0, 0.0, -9.81)
        self.p.loadURDF("plane.urdf")
        self.panda = self.p.loadURDF("franka_panda/panda.urdf", useFixedBase=True)
        self._check_reach()
        self._build_shelf()
        self.objects: list[_Object] = []
        for x, y in start.objects:
            self._spawn(*self.to_world(x, y, self.shelf.object_type.height / 2 + 0.0005))
        self._ready_q = self._ik_from_rest(self._ready())
        for j, q in zip(ARM_JOINTS, AWAY, strict=True):
            self.p.resetJointState(self.panda, j, q)
        for j in FINGERS:
            self.p.resetJointState(self.panda, j, 0.0)
        self._hold(AWAY)
        self._run(0.3)  # settle
        self.target: tuple[float, float, float] | None = None  # of the current action, for the 3D view
        self._camera = self._camera_matrices()

    # --- frames -------------------------------------------------------------------------------

    def to_world(self, x: float, y: float, z: float) -> tuple[float, float, float]:
        """Shelf frame -> world."""
        s = self.settings
        return s.shelf_front + y, self.shelf.width / 2 - x, s.shelf_floor + z

    def to_shelf(self, p: tuple[float, float, float] | list[float]) -> tuple[float, float, float]:
        """World -> shelf frame."""
        s = self.settings
        return self.shelf.width / 2 - p[1], p[0] - s.shelf_front, p[2] - s.shelf_floor

    # --- the scene ----------------------------------------------------------------------------

    def _box(self, half: tuple[float, float, float], centre: tuple[float, float, float],
             colour: tuple[float, float, float, float], mass: float = 0.0) -> int:
        col = self.p.createCollisionShape(pb.GEOM_BOX, halfExtents=half)
        vis = self.p.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=colour)
        return int(self.p.createMultiBody(mass, col, vis, centre))

    def _build_shelf(self) -> None:
        s, sh = self.settings, self.shelf
        h = sh.object_type.height + s.headroom
        wood, light = (0.55, 0.45, 0.35, 1.0), (0.92, 0.92, 0.92, 1.0)
        c = self.to_world
        self.panels = [  # (half extents in the world, centre in the world) for the 3D view
            ((sh.depth / 2, sh.width / 2 + s.panel, s.lip / 2), c(sh.width / 2, sh.depth / 2, -s.lip / 2)),
            ((s.panel / 2, sh.width / 2 + s.panel, h / 2), c(sh.width / 2, sh.depth + s.panel / 2, h / 2)),
            ((sh.depth / 2, s.panel / 2, h / 2), c(-s.panel / 2, sh.depth / 2, h / 2)),
            ((sh.depth / 2, s.panel / 2, h / 2), c(sh.width + s.panel / 2, sh.depth / 2, h / 2)),
            ((sh.depth / 2, sh.width / 2 + s.panel, s.panel / 2), c(sh.width / 2, sh.depth / 2, h + s.panel / 2)),
        ]
        self.floor = self._box(*self.panels[0], light)
        self.back = self._box(*self.panels[1], wood)
        for half, centre in self.panels[2:]:
            self._box(half, centre, wood)
        self.p.changeDynamics(self.floor, -1, lateralFriction=s.friction)
        # the supply table beside the robot, its top level with the shelf floor
        sx, sy = s.supply
        self._box((0.08, 0.08, s.shelf_floor / 2), (sx, sy, s.shelf_floor / 2), wood)
        mx, my, mz = self.layout.shelf_marker_centre
        self._quad(self.layout.shelf_marker_size, c(mx, my - 0.0005, mz), SHELF_MARKER_ID)

    def _texture(self, marker_id: int) -> int:
        if marker_id not in self._textures:
            img = cv2.aruco.generateImageMarker(self._dictionary, marker_id, 240)
            path = self._tmp / f"marker{marker_id}.png"
            cv2.imwrite(str(path), img)
            self._textures[marker_id] = int(self.p.loadTexture(str(path)))
        return self._textures[marker_id]

    def _quad(self, size: float, centre: tuple[float, float, float], marker_id: int) -> None:
        """A marker facing the open front (-x), upright."""
        vis = self.p.createVisualShape(pb.GEOM_MESH, fileName=str(self._tmp / "quad.obj"), meshScale=[size, size, 1])
        body = self.p.createMultiBody(0, -1, vis, centre, pb.getQuaternionFromEuler([math.pi / 2, 0, -math.pi / 2]))
        self.p.changeVisualShape(body, -1, textureUniqueId=self._texture(marker_id))

    def _spawn(self, x: float, y: float, z: float) -> _Object:
        """An object of the shelf's type at world (x, y, z), its marker on the face towards -x."""
        t, s = self.shelf.object_type, self.settings
        half = (t.depth / 2, t.width / 2, t.height / 2)
        size = self.layout.object_marker_size(t)
        col = self.p.createCollisionShape(pb.GEOM_BOX, halfExtents=half)
        vis = self.p.createVisualShapeArray(
            [pb.GEOM_BOX, pb.GEOM_MESH], halfExtents=[half, [0, 0, 0]], fileNames=["", str(self._tmp / "quad.obj")],
            meshScales=[[1, 1, 1], [size, size, 1]], rgbaColors=[[0.95, 0.95, 0.92, 1], [1, 1, 1, 1]],
            visualFramePositions=[[0, 0, 0], [-t.depth / 2 - 0.0005, 0, 0]],
            visualFrameOrientations=[[0, 0, 0, 1], pb.getQuaternionFromEuler([math.pi / 2, 0, -math.pi / 2])])
        body = int(self.p.createMultiBody(s.object_mass, col, vis, (x, y, z)))
        self.p.changeDynamics(body, -1, lateralFriction=s.friction)
        marker = 1 + len(self.objects) % 49  # DICT_4X4_50 has 50 ids; 0 is the shelf's, ids need not be unique
        self.p.changeVisualShape(body, -1, shapeIndex=1, textureUniqueId=self._texture(marker))
        o = _Object(body, marker)
        self.objects.append(o)
        return o

    # --- motion -------------------------------------------------------------------------------

    def _step(self) -> None:
        self.p.stepSimulation()
        self.clock += self.settings.time_step

    def _run(self, seconds: float) -> None:
        for _ in range(max(1, round(seconds / self.settings.time_step))):
            self._step()

    def _hold(self, q: tuple[float, ...] | list[float]) -> None:
        self.p.setJointMotorControlArray(self.panda, ARM_JOINTS, pb.POSITION_CONTROL, targetPositions=list(q),
                                         forces=FORCE_LIMITS)
        self.p.setJointMotorControlArray(self.panda, FINGERS, pb.POSITION_CONTROL, targetPositions=[0.0, 0.0],
                                         forces=[20.0, 20.0])

    def _ik(self, pos: tuple[float, float, float]) -> list[float]:
        q = self.p.calculateInverseKinematics(self.panda, TCP, pos, HAND_DOWN_THE_SHELF, lowerLimits=LOWER,
                                              upperLimits=UPPER, jointRanges=RANGES, restPoses=REST,
                                              maxNumIterations=50, residualThreshold=1e-4)
        return list(q[:7])

    def _ik_from_rest(self, pos: tuple[float, float, float]) -> list[float]:
        """An IK solution found from the REST posture (before the episode starts: it moves the
        arm there). From an arbitrary posture the IK can land on a twisted branch on which the
        hand cannot follow lines at the shelf."""
        for j, q0 in zip(ARM_JOINTS, REST, strict=True):
            self.p.resetJointState(self.panda, j, q0)
        for _ in range(10):
            q = self._ik(pos)
            for j, qj in zip(ARM_JOINTS, q, strict=True):
                self.p.resetJointState(self.panda, j, qj)
        return q

    def _check_reach(self) -> None:
        """ValueError unless the hand can reach every row's front and its back less one object
        depth (where a push ends) at the push height."""
        sh, s, t = self.shelf, self.settings, self.shelf.object_type
        z = min(s.push_height, 0.7 * t.height)
        for row in range(sh.rows):
            for y in (-s.clearance, sh.depth - t.depth):
                goal = self.to_world(sh.row_centre(row), y, z)
                self._ik_from_rest(goal)
                error = float(np.linalg.norm(np.array(self.tcp()) - np.array(goal)))
                if error > 0.005:
                    self.close()
                    raise ValueError(f"the {sh.name} shelf ({sh.rows} x {sh.row_capacity}) is out of the Panda's "
                                     f"reach: row {row} at {y:.2f} m into the shelf is {error * 100:.0f} cm beyond "
                                     f"what the hand reaches (the PyBullet world takes the paper's 2 x 3 and 2 x 5 "
                                     "shelves)")

    def _joints(self) -> list[float]:
        return [float(st[0]) for st in self.p.getJointStates(self.panda, ARM_JOINTS)]

    def tcp(self) -> tuple[float, float, float]:
        pos = self.p.getLinkState(self.panda, TCP, computeForwardKinematics=True)[4]
        return float(pos[0]), float(pos[1]), float(pos[2])

    def efforts(self) -> tuple[float, ...]:
        """The applied joint torques (Nm) of the 7 arm joints (FIELD-NOTES: index 3 of the joint state)."""
        return tuple(float(st[3]) for st in self.p.getJointStates(self.panda, ARM_JOINTS))

    def _move_joints(self, q: tuple[float, ...] | list[float], seconds: float = 1.0) -> None:
        q0 = self._joints()
        n = max(1, round(seconds / self.settings.time_step))
        for k in range(1, n + 1):
            a = 0.5 - 0.5 * math.cos(math.pi * k / n)  # smooth start and stop
            self._hold([a0 + a * (a1 - a0) for a0, a1 in zip(q0, q, strict=True)])
            self._step()
        self._run(0.1)

    def _move_line(self, goal: tuple[float, float, float], speed: float | None = None) -> None:
        """The hand along a straight line to ``goal`` (one IK solution per step)."""
        start = np.array(self.tcp())
        end = np.array(goal)
        n = max(1, math.ceil(float(np.linalg.norm(end - start)) / ((speed or self.settings.move_speed)
                                                                     * self.settings.time_step)))
        for k in range(1, n + 1):
            p = start + (end - start) * k / n
            self._hold(self._ik((float(p[0]), float(p[1]), float(p[2]))))
            self._step()
        for _ in range(round(1.0 / self.settings.time_step)):  # position control lags: let it arrive
            if float(np.linalg.norm(np.array(self.tcp()) - end)) < 0.002:
                break
            self._hold(self._ik(goal))
            self._step()

    def _ready(self) -> tuple[float, float, float]:
        """Where the hand waits between the out-of-view pose and a waypoint: well in front of the shelf."""
        s = self.settings
        return s.shelf_front - 0.25, 0.0, s.shelf_floor + 0.25

    def _approach(self, goal: tuple[float, float, float]) -> None:
        """From out of view to ``goal``: joints to the ready pose, then straight lines that stay in
        front of the shelf until the last one."""
        self._move_joints(self._ready_q, 1.0)
        near = (min(goal[0], self.settings.shelf_front) - 0.05, goal[1], goal[2])
        if near[0] > MIN_REACH:
            self._move_line(near)
        self._move_line(goal)

    def _leave(self) -> None:
        """Out of the shelf along -x, to the ready pose, then out of the camera's view."""
        x, y, z = self.tcp()
        self._move_line((min(x, self.settings.shelf_front) - 0.10, y, z))
        self._move_line(self._ready())
        self._move_joints(AWAY, 1.0)

    # --- what is where ------------------------------------------------------------------------

    def positions(self) -> list[tuple[float, float, float]]:
        """Every object's centre in the shelf frame."""
        return [self.to_shelf(self.p.getBasePositionAndOrientation(o.body)[0]) for o in self.objects]

    def _on_shelf(self) -> list[tuple[float, float]]:
        sh = self.shelf
        return [(x, y) for x, y, z in self.positions()
                if -0.01 <= x <= sh.width + 0.01 and -0.01 <= y <= sh.depth + 0.01 and abs(z - sh.object_type.height
                                                                                        / 2) < 0.03]

    def _model(self) -> KinematicWorld:
        """The true poses as a kinematic world (for its geometry: lanes, free travel)."""
        w = KinematicWorld(self.shelf)
        w.objects = list(self._on_shelf())
        return w

    def ground_truth(self) -> GroundTruth:
        w = self._model()
        pushes = tuple(PushTruth(r.should_block, r.blocked, None if r.contact_t is None else
                                 round(1000.0 * (r.stop_t - r.contact_t), 3)) for r in self.pushes)
        return GroundTruth(tuple(w.objects), tuple(w.row_counts()), w.is_full(), round(self.clock, 4), pushes)

    # --- actions ------------------------------------------------------------------------------

    def start_push(self, cmd: ArmCommand) -> PushMotion:
        return _PyBulletPush(self, cmd)

    def place(self, row: int) -> bool:
        s, t = self.settings, self.shelf.object_type
        x = self.shelf.row_centre(row)
        w = self._model()
        in_slot = [y for ox, y in w.objects if abs(ox - x) < t.width and y - t.depth / 2 < t.depth * (1 - s.nudge)]
        self.target = self.to_world(x, t.depth / 2, t.height / 2)
        if in_slot:  # the hand feels the slot taken before it lets go
            self._run(1.0)
            return False
        sx, sy = s.supply
        new = self._spawn(sx, sy, s.shelf_floor + t.height / 2 + 0.0005)
        self._run(0.1)
        grip_z = s.shelf_floor + min(s.push_height, 0.7 * t.height)
        self._approach((sx - t.depth / 2 - FINGERTIPS - 0.001, sy, grip_z))
        hand = self.p.getLinkState(self.panda, TCP)
        body_pos, body_orn = self.p.getBasePositionAndOrientation(new.body)
        inv_pos, inv_orn = self.p.invertTransform(hand[4], hand[5])
        rel_pos, rel_orn = self.p.multiplyTransforms(inv_pos, inv_orn, body_pos, body_orn)
        grip = self.p.createConstraint(self.panda, TCP, new.body, -1, pb.JOINT_FIXED, [0, 0, 0], rel_pos, [0, 0, 0],
                                       rel_orn, [0, 0, 0, 1])
        self.p.changeConstraint(grip, maxForce=300)
        hand_links = (7, 8, *FINGERS, TCP)
        for link in hand_links:  # the constraint is the grip: the fingers must not fight it
            self.p.setCollisionFilterPair(self.panda, new.body, link, -1, 0)
        lift = 0.01
        self._move_line((sx - t.depth / 2 - FINGERTIPS - 0.001, sy, grip_z + lift))
        gx, gy, _ = self.to_world(x, 0.0, 0.0)
        # in front of the row with the carried object wholly in front of the shelf (2 cm to spare)
        self._move_line((max(MIN_REACH, gx - t.depth - FINGERTIPS - 0.02), gy, grip_z + lift))
        self._move_line((gx - FINGERTIPS - 0.001, gy, grip_z + lift), speed=0.1)
        self._move_line((gx - FINGERTIPS - 0.001, gy, grip_z + 0.002), speed=0.05)
        self.p.removeConstraint(grip)
        self._run(0.2)
        self._leave()
        for link in hand_links:
            self.p.setCollisionFilterPair(self.panda, new.body, link, -1, 1)
        ox, oy, oz = self.to_shelf(self.p.getBasePositionAndOrientation(new.body)[0])
        return abs(ox - x) < 0.01 and abs(oy - t.depth / 2) < 0.01 and abs(oz - t.height / 2) < 0.01

    def push_sideways(self, x: float, y: float, dx: float) -> bool:
        t, s = self.shelf.object_type, self.settings
        near = [(abs(ox - x) + abs(oy - y), i) for i, (ox, oy, _) in enumerate(self.positions())
                if abs(ox - x) < t.width / 2 and abs(oy - y) < t.depth / 2]
        if not near:
            self._run(1.0)
            return False
        body = self.objects[min(near)[1]].body
        before = self.to_shelf(self.p.getBasePositionAndOrientation(body)[0])
        side = -math.copysign(1.0, dx)  # the hand starts on the side away from the motion
        z = min(s.push_height, 0.7 * t.height)
        start = self.to_world(x + side * (t.width / 2 + FINGER_HALF_WIDTH + 0.005), y - t.depth / 2 + 0.025, z)
        self.target = self.to_world(x + dx, y, t.height / 2)
        self._approach((start[0] - 0.05, start[1], start[2]))
        self._move_line(start, speed=0.05)
        # the fingers' side ends where the object's side face should be
        self._move_line(self.to_world(x + dx + side * (t.width / 2 + FINGER_HALF_WIDTH), y - t.depth / 2 + 0.025, z),
                        speed=0.03)
        self._leave()
        after = self.to_shelf(self.p.getBasePositionAndOrientation(body)[0])
        return abs((after[0] - before[0]) - dx) < abs(dx) / 2

    def pass_time(self, seconds: float) -> None:
        self._run(seconds)

    # --- the camera ---------------------------------------------------------------------------

    def _camera_matrices(self) -> tuple[list[float], list[float], int, int]:
        s, sh = self.settings, self.shelf
        scale = max(1.0, (sh.width + 0.1) / 0.4)
        width, height = round(s.image_width * scale / 16) * 16, round(s.image_height * scale / 16) * 16
        cx = sh.width / 2
        eye = self.to_world(cx, -max(0.45, 1.1 * (sh.width + 0.1)), 0.32)
        target = self.to_world(cx, 0.05, 0.09)
        view = self.p.computeViewMatrix(eye, target, (0, 0, 1))
        proj = self.p.computeProjectionMatrixFOV(s.fov, width / height, 0.05, 4.0)
        return list(view), list(proj), width, height

    def frame(self, action_id: int) -> CameraFrame:
        view, proj, w, h = self._camera
        img = self.p.getCameraImage(w, h, view, proj, renderer=pb.ER_TINY_RENDERER)
        rgb = np.reshape(np.asarray(img[2], dtype=np.uint8), (h, w, 4))[:, :, :3]
        grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        if self.settings.pixel_noise > 0:
            noise = np.random.default_rng(self.rng.getrandbits(32)).normal(0.0, self.settings.pixel_noise, grey.shape)
            grey = np.clip(grey.astype(np.float64) + noise, 0, 255).astype(np.uint8)
        p = np.array(proj).reshape(4, 4).T  # column-major in the list
        return CameraFrame(action_id, self.clock, w, h, float(p[0, 0] * w / 2), float(p[1, 1] * h / 2),
                           (w - 1) / 2, (h - 1) / 2, grey.tobytes())

    # --- the 3D view --------------------------------------------------------------------------

    def show(self, rec: rr.RecordingStream) -> None:
        """The scene in 3D: shelf panels, objects, the Panda's links, the current action's target."""
        t = self.shelf.object_type
        rec.log("scene/shelf", rr.Boxes3D(centers=[c for _, c in self.panels], half_sizes=[h for h, _ in self.panels],
                                          colors=[(140, 115, 90)]))
        poses = [self.p.getBasePositionAndOrientation(o.body) for o in self.objects]
        rec.log("scene/objects", rr.Boxes3D(centers=[p for p, _ in poses],
                                            half_sizes=[[t.depth / 2, t.width / 2, t.height / 2]] * len(poses),
                                            quaternions=[rr.Quaternion(xyzw=q) for _, q in poses],
                                            colors=[(235, 235, 225)], fill_mode="solid"))
        links = [self.p.getBasePositionAndOrientation(self.panda)[0]]
        links += [self.p.getLinkState(self.panda, j)[4] for j in (*ARM_JOINTS, 8, TCP)]
        rec.log("scene/panda", rr.LineStrips3D([links], colors=[(250, 130, 30)], radii=0.02))
        if self.target is not None:
            rec.log("scene/target", rr.Points3D([self.target], colors=[(220, 30, 30)], radii=0.015))

    def close(self) -> None:
        if self.p is not None:
            self.p.disconnect()
        shutil.rmtree(self._tmp, ignore_errors=True)


@dataclass
class _PyBulletPush:
    """A push of the row's front object: the fingertips go to ``clearance`` in front of the face
    the command names, then move ``clearance + distance`` at the push speed, one sample per step."""

    arm: PyBulletArm
    cmd: ArmCommand
    k: int = 0
    steps: int = 0
    contact_t: float | None = None
    stop_t: float = 0.0
    front: int | None = None
    free_travel: float = math.inf
    true_y0: float = 0.0
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    face_x: float = 0.0

    def __post_init__(self) -> None:
        a, s, t = self.arm, self.arm.settings, self.arm.shelf.object_type
        z = min(s.push_height, 0.7 * t.height)
        self.face_x = a.to_world(self.cmd.x, self.cmd.y - t.depth / 2, z)[0] - FINGERTIPS  # TCP at the face
        self.start = a.to_world(self.cmd.x, self.cmd.y - t.depth / 2 - s.clearance - FINGERTIPS, z)
        a.target = a.to_world(self.cmd.x, self.cmd.y + self.cmd.distance, t.height / 2)
        a._approach(self.start)
        # ground truth, for the benchmark: the row's front object and how far it can go
        w = a._model()
        front = w.front_object(self.cmd.row)
        if front is not None:
            self.free_travel = w.free_travel(front, {})
            on_shelf = w.objects[front]
            poses = a.positions()
            self.front = min(range(len(poses)), key=lambda i: abs(poses[i][0] - on_shelf[0])
                             + abs(poses[i][1] - on_shelf[1]))
            self.true_y0 = on_shelf[1]
        travel = s.clearance + self.cmd.distance
        self.steps = max(1, math.ceil(travel / (a.config.push_speed * s.time_step)))

    def step(self) -> tuple[float, tuple[float, ...]] | None:
        a, s = self.arm, self.arm.settings
        if self.k >= self.steps:
            return None
        self.k += 1
        x = self.start[0] + (s.clearance + self.cmd.distance) * self.k / self.steps
        a._hold(a._ik((x, self.start[1], self.start[2])))
        a._step()
        if self.contact_t is None and self.front is not None:
            # the block meets the push when the hand is on the front object and that has gone as
            # far as the chain behind it lets it (true geometry at the push's start)
            body = a.objects[self.front].body
            moved = a.to_shelf(a.p.getBasePositionAndOrientation(body)[0])[1] - self.true_y0
            if moved >= self.free_travel - 0.0003 and a.p.getContactPoints(a.panda, body):
                self.contact_t = a.clock
        return a.clock, a.efforts()

    def finish(self, blocked: bool) -> PushResult:
        a = self.arm
        self.stop_t = a.clock
        a._hold(a._joints())  # stop where the hand is
        travel = min(self.cmd.distance, max(0.0, a.tcp()[0] - self.face_x))
        # the push aims the face the command names ``distance`` back; the true front object
        # would have to go that far from where it really is
        needed = self.cmd.distance + (self.cmd.y - self.true_y0)
        # a chain that stops within GRAZING of the push's end is neither: the hand only grazes the block
        short = needed - self.free_travel
        should_block = True if short > GRAZING else False if short < 0.0005 else None
        a.pushes.append(PushRecord(should_block, blocked, self.contact_t if should_block else None, self.stop_t))
        a._run(0.05)
        a._leave()
        return PushResult(a.clock, self.cmd.x, self.cmd.y, self.cmd.distance, success=not blocked,
                          travel=travel if blocked else None)
