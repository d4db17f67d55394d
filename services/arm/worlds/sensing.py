"""The sensing model: what a real camera and a real force signal get wrong, in either world.

Applied to a world's image before it leaves the arm, so that every error reaches the reasoner
through perception's own marker detection and pose estimate:

- ``pose_noise``: each object marker is drawn displaced from where it is, by a Gaussian error
  of ``pose_noise`` mm standard deviation per axis at 1 m from the camera, growing in
  proportion to the distance (what a marker's pose error does: its pixels scale with 1/r);
- ``miss_rate``: each object marker is left out of the image with this probability (glare, a
  label torn, motion blur);
- ``spurious_rate``: with this probability an image holds a false marker, at a plausible place
  (where a neighbouring product's face would be, or one standing between two rows: half a row,
  one or two rows to the side of a real marker, clear of every marker in the image);
- ``false_trigger_rate`` (the worlds' pushes): the chance that a push's effort signal shows a
  spike with nothing behind it (a bump, a cable); haptics then stops it as blocked.

Markers are found in the world's clean image (ArUco, as perception does) and redrawn: the model
needs no knowledge of the renderer, so the kinematic and the PyBullet world share it. Every draw
comes from the world's generator, and none is made with a rate of 0: the defaults (all 0) leave
a run exactly as it was.
"""

from __future__ import annotations

import functools
import random
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from syrepoe.shared.config import DEFAULTS
from syrepoe.shared.markers import SHELF_MARKER_ID, MarkerLayout

QUIET = 1.25  # the part of a marker's side that is erased around it (its white quiet zone)


@dataclass(frozen=True)
class SensingModel:
    """The sensing errors of a simulated world (all 0: a perfect marker detector's input)."""

    pose_noise: float = DEFAULTS.arm.pose_noise  # mm at 1 m, per axis
    miss_rate: float = DEFAULTS.arm.miss_rate
    spurious_rate: float = DEFAULTS.arm.spurious_rate
    false_trigger_rate: float = DEFAULTS.arm.false_trigger_rate

    @property
    def touches_images(self) -> bool:
        return self.pose_noise > 0 or self.miss_rate > 0 or self.spurious_rate > 0

    def apply(self, image: NDArray[np.uint8], camera: NDArray[np.float64], marker_size: float, row_pitch: float,
              rng: random.Random, layout: MarkerLayout | None = None) -> NDArray[np.uint8]:
        """``image`` as this model's camera would have taken it (a new array; ``image`` as it is
        without any rate set). ``marker_size``: the object markers' side (m); ``row_pitch``: how far
        apart two rows' faces are (m), for a false marker's place."""
        if not self.touches_images:
            return image
        layout = layout or MarkerLayout()
        out = image.copy()
        corners, ids, _ = _detector(layout.dictionary).detectMarkers(image)
        found = [] if ids is None else [int(i) for i in ids.reshape(-1)]
        quads = [np.asarray(c, dtype=np.float64).reshape(4, 2) for c in corners]
        objects = [(i, q) for i, q in zip(found, quads, strict=True) if i != SHELF_MARKER_ID]
        placed: list[NDArray[np.float64]] = [q for i, q in zip(found, quads, strict=True) if i == SHELF_MARKER_ID]
        poses = []
        for marker_id, quad in objects:
            pose = _pose(quad, marker_size, camera)
            if self.miss_rate > 0 and rng.random() < self.miss_rate:
                _erase(out, quad)
                continue
            if pose is not None and self.pose_noise > 0:
                rot, t = pose
                sigma = self.pose_noise / 1000.0 * float(np.linalg.norm(t))
                moved = t + np.array([rng.gauss(0.0, sigma) for _ in range(3)])
                new = _project(_square(marker_size) @ rot.T + moved, camera)
                _erase(out, quad)
                _paste(out, marker_id, new, layout)
                quad, pose = new, (rot, moved)
            placed.append(quad)
            if pose is not None:
                poses.append((marker_id, pose))
        if poses and self.spurious_rate > 0 and rng.random() < self.spurious_rate:
            _spurious(out, poses, placed, marker_size, row_pitch, camera, rng, layout)
        return out


def _spurious(image: NDArray[np.uint8], poses: list[tuple[int, tuple[NDArray[np.float64], NDArray[np.float64]]]],
              placed: list[NDArray[np.float64]], size: float, pitch: float, camera: NDArray[np.float64],
              rng: random.Random, layout: MarkerLayout) -> None:
    """A false marker half a row, one or two rows beside a real one, where it meets no marker in the image."""
    h, w = image.shape
    used = {marker_id for marker_id, _ in poses}
    free_ids = [i for i in range(1, 50) if i not in used] or [1]
    for _ in range(12):  # a few tries for a free place
        _, (rot, t) = poses[rng.randrange(len(poses))]
        shift = rng.choice((-2.0, -1.0, -0.5, 0.5, 1.0, 2.0)) * pitch
        quad = _project(_square(size) @ rot.T + t + rot[:, 0] * shift, camera)
        inside = bool(np.all(quad >= 2) and np.all(quad[:, 0] < w - 2) and np.all(quad[:, 1] < h - 2))
        if inside and not any(_overlap(quad, q) for q in placed):
            _paste(image, rng.choice(free_ids), quad, layout)
            return


@functools.cache
def _detector(dictionary: int) -> cv2.aruco.ArucoDetector:
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    return cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(dictionary), params)


@functools.cache
def _marker_image(dictionary: int, marker_id: int) -> NDArray[np.uint8]:
    return np.asarray(cv2.aruco.generateImageMarker(cv2.aruco.getPredefinedDictionary(dictionary), marker_id, 120),
                      dtype=np.uint8)


def _square(size: float) -> NDArray[np.float64]:
    s = size / 2
    return np.array([[-s, s, 0.0], [s, s, 0.0], [s, -s, 0.0], [-s, -s, 0.0]])


def _pose(quad: NDArray[np.float64], size: float, camera: NDArray[np.float64]
          ) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    ok, rvec, tvec = cv2.solvePnP(_square(size), quad, camera, None, flags=cv2.SOLVEPNP_IPPE_SQUARE)
    if not ok:
        return None
    rot, _ = cv2.Rodrigues(rvec)
    return np.asarray(rot, dtype=np.float64), np.asarray(tvec, dtype=np.float64).reshape(3)


def _project(points: NDArray[np.float64], camera: NDArray[np.float64]) -> NDArray[np.float64]:
    uvw = points @ camera.T
    return np.asarray(uvw[:, :2] / uvw[:, 2:3], dtype=np.float64)


def _grown(quad: NDArray[np.float64], factor: float) -> NDArray[np.float64]:
    centre = quad.mean(axis=0)
    return np.asarray(centre + (quad - centre) * factor, dtype=np.float64)


def _overlap(a: NDArray[np.float64], b: NDArray[np.float64]) -> bool:
    """Whether two quads' bounding boxes (with their quiet zones) meet."""
    a, b = _grown(a, QUIET * 1.2), _grown(b, QUIET * 1.2)
    return bool(np.all(a.min(axis=0) <= b.max(axis=0)) and np.all(b.min(axis=0) <= a.max(axis=0)))


def _erase(image: NDArray[np.uint8], quad: NDArray[np.float64]) -> None:
    """The marker painted over in its quiet zone's grey (what is around it)."""
    zone = np.round(_grown(quad, QUIET)).astype(np.int32)
    mask = np.zeros_like(image)
    cv2.fillConvexPoly(mask, zone, 255)
    ring = (np.asarray(cv2.dilate(mask, np.ones((3, 3), np.uint8))) > 0) & (mask == 0)
    grey = int(np.median(image[ring])) if np.any(ring) else 255
    cv2.fillConvexPoly(image, zone, grey)


def _paste(image: NDArray[np.uint8], marker_id: int, quad: NDArray[np.float64], layout: MarkerLayout) -> None:
    """Marker ``marker_id`` drawn with its corners at ``quad``, on a white quiet zone."""
    cv2.fillConvexPoly(image, np.round(_grown(quad, QUIET)).astype(np.int32), 250)
    marker = _marker_image(layout.dictionary, marker_id)
    n = marker.shape[0] - 1
    h, w = image.shape
    x0, y0 = (max(0, int(np.floor(v)) - 1) for v in quad.min(axis=0))
    x1, y1 = min(w, int(np.ceil(quad[:, 0].max())) + 2), min(h, int(np.ceil(quad[:, 1].max())) + 2)
    if x1 <= x0 or y1 <= y0:
        return
    src = np.array([[0, 0], [n, 0], [n, n], [0, n]], dtype=np.float32)
    homography = cv2.getPerspectiveTransform(src, (quad - (x0, y0)).astype(np.float32))
    size = (x1 - x0, y1 - y0)  # only the marker's box is warped (the whole image costs ~20x as much)
    warped = cv2.warpPerspective(marker, homography, size, flags=cv2.INTER_LINEAR, borderValue=255)
    mask = cv2.warpPerspective(np.full_like(marker, 255), homography, size, flags=cv2.INTER_NEAREST)
    roi = image[y0:y1, x0:x1]
    roi[mask > 0] = warped[mask > 0]
