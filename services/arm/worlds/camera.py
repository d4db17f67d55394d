"""The kinematic world's camera: a pinhole image of the shelf front with ArUco markers.

It renders the front faces of the objects (far ones first), then the markers of the
objects the thesis' perception would see (at least half the front face in line of
sight, Sec. 4.3.2) and the shelf marker, so that the perception service runs real
marker detection on a real image. Pixel noise is drawn from the given generator.
"""

from __future__ import annotations

import functools
import math
import random
from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import NDArray

from syrepoe.services.arm.worlds.geometry import KinematicWorld
from syrepoe.shared.markers import SHELF_MARKER_ID, MarkerLayout, marker_corners
from syrepoe.shared.messages import Pose7, ShelfSpec

FLAT_HEIGHT = 0.1  # m: products lower than this are seen from above, at FLAT_PITCH
FLAT_PITCH = math.radians(20.0)


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics and the camera's place, looking into the shelf along +y (no roll)."""

    width: int = 640
    height: int = 480
    fx: float = 620.0
    fy: float = 620.0
    position: tuple[float, float, float] = (0.15, -0.45, 0.10)  # in the shelf frame
    pitch: float = 0.0  # radians, positive looks down

    @staticmethod
    def facing(shelf: ShelfSpec, layout: MarkerLayout | None = None, width: int | None = None,
               height: int | None = None, fx: float | None = None) -> PinholeCamera:
        """A camera centred in front of ``shelf``, far enough back to frame its whole width
        and height and the shelf marker below its floor, with a margin.

        By default the image grows with the shelf (640 x 480 up to a 0.4 m wide shelf),
        so that markers keep their size in pixels: a marker's depth from its pixel size
        gets worse with distance, and on a 0.75 m shelf at 640 px it was off by 9 mm
        (median) to 50 mm.
        """
        layout = layout or MarkerLayout()
        scale = max(1.0, (shelf.width + 0.1) / 0.4)
        width = width or round(640 * scale / 16) * 16
        height = height or round(480 * scale / 16) * 16
        fx = fx or 620.0 * scale
        low = layout.shelf_marker_centre[2] - layout.shelf_marker_size / 2 - 0.01
        top = shelf.object_type.height
        distance = max(0.3, fx * (shelf.width + 0.1) / (0.9 * width), fx * (top - low + 0.05) / (0.9 * height))
        # Flat products (under 10 cm): the camera looks down on them from above. Level with a
        # marker, the camera sees it face on, where a square's pose is ambiguous: the shelf
        # marker's pose came out ~3 degrees off and every object 8 mm too deep (sd 7 mm) on
        # 5 cm sponges; 20 degrees down, 0.5 mm (sd 1.6 mm). Tall products keep the level view.
        pitch = FLAT_PITCH if top < FLAT_HEIGHT else 0.0
        return PinholeCamera(width, height, fx, fx,
                             (shelf.width / 2, -distance, (top + low) / 2 + distance * math.tan(pitch)), pitch)

    @property
    def matrix(self) -> NDArray[np.float64]:
        return np.array([[self.fx, 0.0, (self.width - 1) / 2], [0.0, self.fy, (self.height - 1) / 2],
                         [0.0, 0.0, 1.0]])

    def rotation(self) -> NDArray[np.float64]:
        """Shelf frame -> OpenCV camera frame (x right, y down, z forward)."""
        c, s = np.cos(self.pitch), np.sin(self.pitch)
        level = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # z forward = shelf +y
        tilt = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
        return np.asarray(tilt @ level, dtype=np.float64)

    def project(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Shelf-frame points (N x 3) -> pixel coordinates (N x 2)."""
        cam = (points - np.array(self.position)) @ self.rotation().T
        uv = cam[:, :2] / cam[:, 2:3]
        pixels = uv * np.array([self.fx, self.fy]) + np.array([(self.width - 1) / 2, (self.height - 1) / 2])
        return np.asarray(pixels, dtype=np.float64)


def pose7(position: Sequence[float], rotation: NDArray[np.float64]) -> Pose7:
    """A frame at ``position`` whose axes are the rows of ``rotation`` (a rotation matrix from the
    parent frame into this one), as (x, y, z, qx, qy, qz, qw): the quaternion of its transpose, the
    rotation from this frame into the parent (Shepperd's method: the largest of the four first)."""
    m = rotation.T
    trace = float(m[0, 0] + m[1, 1] + m[2, 2])
    if trace > 0.0:
        k = 2.0 * math.sqrt(trace + 1.0)
        q = (float(m[2, 1] - m[1, 2]) / k, float(m[0, 2] - m[2, 0]) / k, float(m[1, 0] - m[0, 1]) / k, 0.25 * k)
    else:
        i = int(np.argmax(np.diag(m)))
        j, n = (i + 1) % 3, (i + 2) % 3
        k = 2.0 * math.sqrt(max(0.0, 1.0 + float(m[i, i] - m[j, j] - m[n, n])))
        v = [0.0, 0.0, 0.0]
        v[i], v[j], v[n] = 0.25 * k, float(m[j, i] + m[i, j]) / k, float(m[n, i] + m[i, n]) / k
        q = (v[0], v[1], v[2], float(m[n, j] - m[j, n]) / k)
    norm = math.sqrt(sum(c * c for c in q))
    x, y, z = (float(c) for c in position)
    return (x, y, z, *(c / norm for c in q))  # type: ignore[return-value]


def shelf_pose(shelf: ShelfSpec) -> Pose7:
    """The shelf frame in the world's: the knowledge base's location (x, y, z, theta about the
    vertical), or the world's origin."""
    x, y, z, theta = shelf.location or (0.0, 0.0, 0.0, 0.0)
    return (x, y, z, 0.0, 0.0, math.sin(theta / 2), math.cos(theta / 2))


@functools.cache
def _noise_bank(pixels: int, sigma: float) -> tuple[NDArray[np.uint8], NDArray[np.uint8]]:
    """Gaussian pixel noise for images of ``pixels`` pixels: twice that many values, drawn once
    per process (a world, and so a renderer, is made anew for every episode), as its positive
    and its negative part."""
    noise = np.clip(np.rint(np.random.default_rng(0).normal(0.0, sigma, 2 * pixels)), -255, 255).astype(np.int16)
    return np.maximum(noise, 0).astype(np.uint8), np.maximum(-noise, 0).astype(np.uint8)


def add_pixel_noise(image: NDArray[np.uint8], sigma: float, rng: random.Random) -> NDArray[np.uint8]:
    """``image`` with Gaussian pixel noise of ``sigma`` grey levels: a window of a bank of noise
    drawn once, at an offset from ``rng`` (drawing 300k normals per image cost 4-10 ms, most of
    a kinematic image's time)."""
    if sigma <= 0:
        return image
    n = image.size
    offset = rng.getrandbits(32) % n
    up, down = _noise_bank(n, sigma)
    # saturating adds in OpenCV: the same as clip(image + noise) (a pixel's noise is either up or down)
    noisy = cv2.add(image, up[offset:offset + n].reshape(image.shape))
    return np.asarray(cv2.subtract(noisy, down[offset:offset + n].reshape(image.shape)), dtype=np.uint8)


@dataclass
class CameraRenderer:
    """Draws images of a kinematic world."""

    camera: PinholeCamera = field(default_factory=PinholeCamera)
    layout: MarkerLayout = field(default_factory=MarkerLayout)
    noise_sigma: float = 2.0  # grey levels
    supersample: int = 2      # draw at this multiple of the resolution, then shrink (smooth edges)

    def __post_init__(self) -> None:
        self._dictionary = cv2.aruco.getPredefinedDictionary(self.layout.dictionary)
        self._markers: dict[int, NDArray[np.uint8]] = {}

    def _marker(self, marker_id: int) -> NDArray[np.uint8]:
        if marker_id not in self._markers:
            self._markers[marker_id] = np.asarray(cv2.aruco.generateImageMarker(self._dictionary, marker_id, 120),
                                                  dtype=np.uint8)
        return self._markers[marker_id]

    def _paste(self, img: NDArray[np.uint8], marker_id: int, corners_px: NDArray[np.float64]) -> None:
        m = self._marker(marker_id)
        n = m.shape[0] - 1
        # warp only into the marker's bounding box (the whole image cost ~20x as much)
        x0, y0 = (max(0, int(np.floor(v)) - 1) for v in corners_px.min(axis=0))
        x1, y1 = (int(np.ceil(v)) + 2 for v in corners_px.max(axis=0))
        x1, y1 = min(x1, img.shape[1]), min(y1, img.shape[0])
        if x1 <= x0 or y1 <= y0:
            return  # out of the image
        src = np.array([[0, 0], [n, 0], [n, n], [0, n]], dtype=np.float32)
        h = cv2.getPerspectiveTransform(src, (corners_px - (x0, y0)).astype(np.float32))
        size = (x1 - x0, y1 - y0)
        warped = cv2.warpPerspective(m, h, size, flags=cv2.INTER_LINEAR, borderValue=255)
        mask = cv2.warpPerspective(np.full_like(m, 255), h, size, flags=cv2.INTER_NEAREST)
        roi = img[y0:y1, x0:x1]
        roi[mask > 0] = warped[mask > 0]

    def render(self, world: KinematicWorld, rng: random.Random) -> NDArray[np.uint8]:
        """A grey image of the shelf front (H x W, uint8)."""
        k = self.supersample
        cam = self.camera
        big = PinholeCamera(cam.width * k, cam.height * k, cam.fx * k, cam.fy * k, cam.position, cam.pitch)
        img = np.full((big.height, big.width), 90, dtype=np.uint8)  # the shelf's dark inside
        t = world.shelf.object_type
        # the shelf's front edge (light), below which the shelf marker sits
        low = self.layout.shelf_marker_centre[2] - self.layout.shelf_marker_size / 2 - 0.01  # a quiet zone below
        edge = np.array([[0, 0, 0], [world.shelf.width, 0, 0], [world.shelf.width, 0, low], [0, 0, low]])
        cv2.fillConvexPoly(img, np.round(big.project(edge)).astype(np.int32), 235)
        # front faces, far ones first, each with a dark outline (all of them: the camera looks down
        # on the shelf, so it sees the top of a face that the one in front hides from the front),
        # projected at once
        order = sorted(range(len(world.objects)), key=lambda i: -world.objects[i][1])
        if order:
            xy = np.array([world.objects[i] for i in order])
            xs, front = xy[:, :1], xy[:, 1:] - t.depth / 2
            corners = np.stack([np.hstack([xs + dx, front, np.full_like(xs, z)])
                                for dx, z in ((-t.width / 2, t.height), (t.width / 2, t.height), (t.width / 2, 0.0),
                                              (-t.width / 2, 0.0))], axis=1)
            polys = np.round(big.project(corners.reshape(-1, 3))).astype(np.int32).reshape(-1, 4, 2)
            for poly in polys:
                cv2.fillConvexPoly(img, poly, 225)
                cv2.polylines(img, [poly], True, 60, max(1, k))
        # markers: the objects in line of sight (Sec. 4.3.2), each its own id, and the shelf's
        # far ones first, each on its white quiet zone (a module wide, as printed markers have): on a
        # wide shelf seen from close by, a farther marker can meet a nearer one in the image, and two
        # markers that touch are found as neither
        size = self.layout.object_marker_size(t)
        for n, i in enumerate(sorted(world.visible(), key=lambda i: -world.objects[i][1])):
            centre = self.layout.object_marker_centre(t, *world.objects[i])
            quiet = np.round(big.project(marker_corners(centre, size * 8 / 6))).astype(np.int32)
            cv2.fillConvexPoly(img, quiet, 250)
            self._paste(img, 1 + n, big.project(marker_corners(centre, size)))
        shelf_corners = marker_corners(self.layout.shelf_marker_centre, self.layout.shelf_marker_size)
        self._paste(img, SHELF_MARKER_ID, big.project(shelf_corners))
        out = np.asarray(cv2.resize(img, (cam.width, cam.height), interpolation=cv2.INTER_AREA) if k > 1 else img,
                         dtype=np.uint8)
        return add_pixel_noise(out, self.noise_sigma, rng)
