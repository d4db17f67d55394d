"""The Franka Panda of ``pybullet_data`` and its motions: inverse kinematics, position control
with the Panda's force limits (87 / 12 Nm), straight lines and joint moves between waypoints."""

from __future__ import annotations

import math

import numpy as np

from syrepoe.services.arm.worlds.pybullet.scene import Scene, pb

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


class Panda:
    """The robot in ``scene``: loaded when made (before the shelf: the bodies' order is the scene's)."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        # without its meshes (0.25 s to load): the camera does not draw the robot (see .camera)
        self.body = scene.p.loadURDF("franka_panda/panda.urdf", useFixedBase=True, flags=pb.URDF_IGNORE_VISUAL_SHAPES)
        self.limits = [tuple(scene.p.getJointInfo(self.body, j)[8:10]) for j in ARM_JOINTS]
        self._ready: list[float] | None = None  # the posture the joint move from out of view reaches

    def park(self) -> None:
        """Out of the camera's view, fingers closed."""
        for j, q in zip(ARM_JOINTS, AWAY, strict=True):
            self.scene.p.resetJointState(self.body, j, q)
        for j in FINGERS:
            self.scene.p.resetJointState(self.body, j, 0.0)
        self.hold(AWAY)

    def hold(self, q: tuple[float, ...] | list[float]) -> None:
        """Position control towards the joint positions ``q``, fingers closed."""
        self.scene.p.setJointMotorControlArray(self.body, ARM_JOINTS, pb.POSITION_CONTROL, targetPositions=list(q),
                                         forces=FORCE_LIMITS)
        self.scene.p.setJointMotorControlArray(self.body, FINGERS, pb.POSITION_CONTROL, targetPositions=[0.0, 0.0],
                                         forces=[20.0, 20.0])

    def ik(self, pos: tuple[float, float, float], iterations: int = 10) -> list[float]:
        """Joint positions that put the hand at ``pos``, fingers into the shelf. A motion's next
        step is a fraction of a millimetre from where the arm is: 10 iterations reach it (the
        solver's cost is its iterations: 50 cost 0.17 ms, four times a physics step)."""
        q = self.scene.p.calculateInverseKinematics(self.body, TCP, pos, HAND_DOWN_THE_SHELF, lowerLimits=LOWER,
                                                    upperLimits=UPPER, jointRanges=RANGES, restPoses=REST,
                                                    maxNumIterations=iterations, residualThreshold=1e-4)
        return list(q[:7])

    def ik_from(self, seed: tuple[float, ...] | list[float], pos: tuple[float, float, float]) -> list[float]:
        """An IK solution found from the posture ``seed``, which puts the arm there (the joints are
        reset: for the checks before the episode, and for :meth:`jump_to`). From an arbitrary
        posture the IK can land on a twisted branch on which the hand cannot follow lines at the shelf."""
        for j, q0 in zip(ARM_JOINTS, seed, strict=True):
            self.scene.p.resetJointState(self.body, j, q0)
        for _ in range(10):
            q = self.ik(pos, iterations=50)
            for j, qj in zip(ARM_JOINTS, q, strict=True):
                self.scene.p.resetJointState(self.body, j, qj)
        return q

    def check_reach(self) -> None:
        """ValueError unless the hand can reach every row's front and its back less one object
        depth (where a push ends) at the push height."""
        sh, s, t = self.scene.shelf, self.scene.settings, self.scene.shelf.object_type
        z = min(s.push_height, 0.7 * t.height)
        for row in range(sh.rows):
            for y in (-s.clearance, sh.depth - t.depth):
                goal = self.scene.to_world(sh.row_centre(row), y, z)
                self.ik_from(REST, goal)
                error = float(np.linalg.norm(np.array(self.tcp()) - np.array(goal)))
                if error > 0.005:
                    raise ValueError(f"the {sh.name} shelf ({sh.rows} x {sh.row_capacity}) is out of the Panda's "
                                     f"reach: row {row} at {y:.2f} m into the shelf is {error * 100:.0f} cm beyond "
                                     f"what the hand reaches (the PyBullet world takes the paper's 2 x 3 and 2 x 5 "
                                     "shelves)")

    def joints(self) -> list[float]:
        """The arm's joint positions."""
        return [float(st[0]) for st in self.scene.p.getJointStates(self.body, ARM_JOINTS)]

    def tcp(self) -> tuple[float, float, float]:
        """Where the hand is (between the fingertips), in the world."""
        pos = self.scene.p.getLinkState(self.body, TCP, computeForwardKinematics=True)[4]
        return float(pos[0]), float(pos[1]), float(pos[2])

    def efforts(self) -> tuple[float, ...]:
        """The applied joint torques (Nm) of the 7 arm joints (index 3 of the joint state: the
        force-torque sensors' reaction moments do not track a push)."""
        return tuple(float(st[3]) for st in self.scene.p.getJointStates(self.body, ARM_JOINTS))

    def move_line(self, goal: tuple[float, float, float], speed: float | None = None,
                  tolerance: float = 0.002, iterations: int = 10) -> None:
        """The hand along a straight line to ``goal`` (one IK solution of ``iterations`` per step),
        until it is within ``tolerance`` (m) of it or a second after the line's end."""
        start = np.array(self.tcp())
        end = np.array(goal)
        n = max(1, math.ceil(float(np.linalg.norm(end - start)) / ((speed or self.scene.settings.move_speed)
                                                                     * self.scene.settings.time_step)))
        for k in range(1, n + 1):
            p = start + (end - start) * k / n
            self.hold(self.ik((float(p[0]), float(p[1]), float(p[2])), iterations))
            self.scene.step()
        for _ in range(round(1.0 / self.scene.settings.time_step)):  # position control lags: let it arrive
            if float(np.linalg.norm(np.array(self.tcp()) - end)) < tolerance:
                break
            self.hold(self.ik(goal, iterations))
            self.scene.step()

    def jump_to(self, pos: tuple[float, float, float]) -> None:
        """The hand at ``pos`` at once, at rest. For transits in free space only (out of view, in
        front of the shelf): they touch nothing, so simulating them would change no outcome and
        cost most of an action's time. The posture must be one from which the hand can follow
        lines at the shelf: converged and within the joint limits. It is searched from REST, then
        along a straight line from the ready pose (IK without physics); if neither gives one, the
        transit is simulated: a line from the ready posture (:meth:`to_ready`)."""
        for from_line in (False, True):
            q = self._ik_along_line(pos) if from_line else self.ik_from(REST, pos)
            if self._reached(pos, q):
                self.hold(q)  # a joint reset leaves the arm at rest
                return
        self.to_ready()
        self.move_line(pos)

    def to_ready(self) -> None:
        """The arm at rest in the ready posture: the one the joint move from out of view always
        reaches (simulated the first time: it touches nothing)."""
        if self._ready is None:  # from out of view, where every action leaves the arm
            self.move_joints(self.ik_from(REST, self.ready()))
            self._ready = self.joints()
            self.park()
        for j, q in zip(ARM_JOINTS, self._ready, strict=True):
            self.scene.p.resetJointState(self.body, j, q)
        self.hold(self._ready)

    def _ik_along_line(self, pos: tuple[float, float, float]) -> list[float]:
        """The posture at ``pos`` that IK without physics reaches along a line from the ready pose."""
        self.ik_from(REST, self.ready())
        start, end = np.array(self.tcp()), np.array(pos)
        for k in range(1, 41):
            p = start + (end - start) * k / 40
            for j, qj in zip(ARM_JOINTS, self.ik((float(p[0]), float(p[1]), float(p[2])), 50), strict=True):
                self.scene.p.resetJointState(self.body, j, qj)
        return self.ik_from(self.joints(), pos)

    def _reached(self, pos: tuple[float, float, float], q: list[float]) -> bool:
        """Whether the posture ``q`` (the arm's now) puts the hand at ``pos`` within the URDF's joint
        limits (0.1 rad to spare: the position control settles the joint on its limit)."""
        inside = all(lo - 0.1 <= v <= hi + 0.1 for v, (lo, hi) in zip(q, self.limits, strict=True))
        return inside and float(np.linalg.norm(np.array(self.tcp()) - np.array(pos))) < 0.001

    def ready(self) -> tuple[float, float, float]:
        """Where the hand waits between the out-of-view pose and the shelf: well in front of it."""
        s = self.scene.settings
        return s.shelf_front - 0.25, 0.0, s.shelf_floor + 0.25

    def move_joints(self, q: tuple[float, ...] | list[float], seconds: float = 1.0) -> None:
        """The joints to ``q`` in ``seconds``, smoothly."""
        q0 = self.joints()
        n = max(1, round(seconds / self.scene.settings.time_step))
        for k in range(1, n + 1):
            a = 0.5 - 0.5 * math.cos(math.pi * k / n)  # smooth start and stop
            self.hold([a0 + a * (a1 - a0) for a0, a1 in zip(q0, q, strict=True)])
            self.scene.step()
        self.scene.run(0.1)

    def approach(self, goal: tuple[float, float, float]) -> None:
        """From out of view to ``goal``: a jump to 5 cm in front of the shelf (or of ``goal``),
        then the last straight line, simulated."""
        near = (max(MIN_REACH, min(goal[0], self.scene.settings.shelf_front) - 0.05), goal[1], goal[2])
        self.jump_to(near)
        self.move_line(goal, tolerance=0.004)  # the place that follows starts from its own waypoints

    def approach_to_push(self, goal: tuple[float, float, float]) -> None:
        """From out of view to ``goal``, all of it simulated as the posture at a push's start decides
        the joint torques that haptics judges (a jumped posture, on another branch of the arm's
        redundancy, missed blocks and made false ones): from the ready posture, which the joint
        move from out of view always reaches (simulated once per scene), straight lines in front
        of the shelf (at twice the speed) and to ``goal``, with IK at its full 50 iterations."""
        self.to_ready()
        near = (min(goal[0], self.scene.settings.shelf_front) - 0.05, goal[1], goal[2])
        if near[0] > MIN_REACH:  # in free space: at twice the speed
            self.move_line(near, 2 * self.scene.settings.move_speed, iterations=50)
        self.move_line(goal, iterations=50)

    def leave(self) -> None:
        """Out of the shelf along -x (simulated: the hand may still touch an object), then a jump
        out of the camera's view. Away from the objects, at twice the speed: only clearing the
        shelf matters, not where exactly the hand ends (within 2 cm of 10 cm in front of it)."""
        x, y, z = self.tcp()
        self.move_line((min(x, self.scene.settings.shelf_front) - 0.10, y, z), 2 * self.scene.settings.move_speed,
                       tolerance=0.02)
        for j, q in zip(ARM_JOINTS, AWAY, strict=True):
            self.scene.p.resetJointState(self.body, j, q)
        self.hold(AWAY)
