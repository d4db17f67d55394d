"""The camera in front of the shelf, above the robot: TinyRenderer images, redrawn where
something moved.

TinyRenderer's cost is per pixel (0.12 s for 640 x 480) plus the meshes it draws (the
Panda's: 15 ms an image). So:
- the robot is not drawn (it is loaded without its meshes, and its base is moved under the
  floor while an image is rendered: the camera before a wide shelf stands behind the robot);
  frames are taken with the arm parked out of the shelf's view;
- the first image is rendered whole; each later one renders only the rectangle of the image
  that the objects which moved since the last image cover, at their old and their new poses
  (an off-axis projection of the same camera, pixel for pixel the same as a whole image's
  pixels there), into a copy of the last image. Without shadows, a pixel can change only if
  its ray meets a moved object: every image is the whole render's, bit for bit. (Every action
  shakes the objects it does not touch by ~0.2 mm, enough to flip pixels at marker edges, so
  they are redrawn too: the rectangle is that of the objects, 20-30 ms on 2 x 3.)
"""

from __future__ import annotations

import random
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import cv2
import numpy as np

from syrepoe.services.arm.worlds.camera import add_pixel_noise, pose7
from syrepoe.shared.messages import CameraFrame

if TYPE_CHECKING:
    from syrepoe.services.arm.worlds.pybullet.scene import Scene

Sensed = Callable[[np.ndarray, np.ndarray, random.Random], np.ndarray]
Pose = tuple[tuple[float, float, float], tuple[float, float, float, float]]
MARGIN = 0.003  # m around an object's box that a redraw covers as well (its marker stands 0.5 mm off its face)


class Camera:
    """The camera of ``scene``: its matrices, the last image and the poses it showed."""

    def __init__(self, scene: Scene, robot: int | None = None) -> None:
        s, sh = scene.settings, scene.shelf
        self.scene = scene
        self.robot = robot  # the body that is not drawn
        scale = max(1.0, (sh.width + 0.1) / 0.4)
        self.width, self.height = round(s.image_width * scale / 16) * 16, round(s.image_height * scale / 16) * 16
        cx = sh.width / 2
        eye_on_shelf, target_on_shelf = (cx, -max(0.45, 1.1 * (sh.width + 0.1)), 0.32), (cx, 0.05, 0.09)
        eye, target = scene.to_world(*eye_on_shelf), scene.to_world(*target_on_shelf)
        # where the camera is, for the frame: its optical axes (right, down, forward) in the shelf frame
        sight = np.subtract(target_on_shelf, eye_on_shelf)
        forward = sight / np.linalg.norm(sight)
        right = np.cross(forward, (0.0, 0.0, 1.0))
        right /= np.linalg.norm(right)
        self.pose = pose7(eye_on_shelf, np.array([right, np.cross(forward, right), forward]))
        # the shelf frame in the world's (the Panda's base): x across is the world's -y, y in its +x
        self.shelf_pose = pose7(scene.to_world(0.0, 0.0, 0.0), np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0],
                                                                          [0.0, 0.0, 1.0]]))
        self.view = list(scene.p.computeViewMatrix(eye, target, (0, 0, 1)))
        self.proj = list(scene.p.computeProjectionMatrixFOV(s.fov, self.width / self.height, 0.05, 4.0))
        self._camera = np.array(self.proj).reshape(4, 4).T @ np.array(self.view).reshape(4, 4).T  # column-major
        self.last: np.ndarray | None = None
        self.shown: dict[int, Pose] = {}  # body -> pose in the last image

    def _poses(self) -> dict[int, Pose]:
        p = self.scene.p
        return {o.body: p.getBasePositionAndOrientation(o.body) for o in self.scene.objects}

    def _box_pixels(self, pose: Pose) -> np.ndarray:
        """The image points (u, v) of the corners of the object's box at ``pose``, MARGIN around it."""
        t = self.scene.shelf.object_type
        half = np.array([t.depth / 2, t.width / 2, t.height / 2]) + MARGIN
        rotation = np.array(self.scene.p.getMatrixFromQuaternion(pose[1])).reshape(3, 3)
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        corners = (signs * half) @ rotation.T + np.array(pose[0])
        clip = np.hstack([corners, np.ones((8, 1))]) @ self._camera.T
        ndc = clip[:, :2] / clip[:, 3:4]
        return np.column_stack([(ndc[:, 0] + 1.0) / 2.0 * self.width, (1.0 - ndc[:, 1]) / 2.0 * self.height])

    def _render(self, proj: Sequence[float], width: int, height: int) -> np.ndarray:
        from syrepoe.services.arm.worlds.pybullet.scene import pb

        p = self.scene.p
        base = None if self.robot is None else p.getBasePositionAndOrientation(self.robot)
        if self.robot is not None:  # out of the picture (no physics step runs meanwhile: nothing else moves)
            p.resetBasePositionAndOrientation(self.robot, (0.0, 0.0, -10.0), (0.0, 0.0, 0.0, 1.0))
        try:
            img = p.getCameraImage(width, height, self.view, list(proj), renderer=pb.ER_TINY_RENDERER,
                                   flags=pb.ER_NO_SEGMENTATION_MASK)
        finally:
            if self.robot is not None and base is not None:
                p.resetBasePositionAndOrientation(self.robot, base[0], base[1])
        rgb = np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))[:, :, :3]
        return cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)

    def render_window(self, left: int, top: int, right: int, bottom: int) -> np.ndarray:
        """The pixels [top:bottom, left:right] of the whole image, rendered alone: the same
        camera with its image plane cut to the window (NDC x' = (x - c) * W / w, and y)."""
        w, h = right - left, bottom - top
        cx = (left + right) / self.width - 1.0
        cy = 1.0 - (top + bottom) / self.height
        crop = np.array([[self.width / w, 0.0, 0.0, -cx * self.width / w],
                         [0.0, self.height / h, 0.0, -cy * self.height / h],
                         [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
        proj = crop @ np.array(self.proj).reshape(4, 4).T
        return self._render(proj.T.reshape(-1).tolist(), w, h)

    def image(self) -> np.ndarray:
        """The grey image now, without noise (see the module docstring)."""
        now = self._poses()
        if self.last is None:
            self.last = self._render(self.proj, self.width, self.height)
            self.shown = now
            return self.last.copy()
        moved = [b for b, pose in now.items() if self.shown.get(b) != pose]
        if moved:
            points = np.vstack([self._box_pixels(pose) for b in moved
                                for pose in (now[b], *([self.shown[b]] if b in self.shown else []))])
            (u0, v0), (u1, v1) = points.min(axis=0), points.max(axis=0)
            left, top = max(0, int(np.floor(u0))), max(0, int(np.floor(v0)))
            right, bottom = min(self.width, int(np.ceil(u1))), min(self.height, int(np.ceil(v1)))
            if left < right and top < bottom:
                self.last[top:bottom, left:right] = self.render_window(left, top, right, bottom)
            for b in moved:
                self.shown[b] = now[b]
        return self.last.copy()

    def frame(self, action_id: int, rng: random.Random, sensed: Sensed | None = None) -> CameraFrame:
        """The image now, with pixel noise from ``rng``, and the camera's intrinsics; ``sensed``: the
        sensing model's errors, applied to the clean image first."""
        p = np.array(self.proj).reshape(4, 4).T
        w, h = self.width, self.height
        fx, fy = float(p[0, 0] * w / 2), float(p[1, 1] * h / 2)
        clean = self.image()
        if sensed is not None:
            clean = sensed(clean, np.array([[fx, 0.0, (w - 1) / 2], [0.0, fy, (h - 1) / 2], [0.0, 0.0, 1.0]]), rng)
        grey = add_pixel_noise(clean, self.scene.settings.pixel_noise, rng)
        return CameraFrame(action_id, self.scene.clock, w, h, fx, fy, (w - 1) / 2, (h - 1) / 2, grey.tobytes(),
                           self.pose, self.shelf_pose)
