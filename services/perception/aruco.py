"""Object poses from a camera image: ArUco detection and poses relative to the shelf marker.

As on the real robot (thesis Sec. 4.4.2): every marker's pose is computed relative
to the marker at the shelf's front-left corner, so the camera's own pose does not
matter; the markers' ids are not used to identify objects, only to tell the shelf
marker apart. An object's pose is its marker's centre moved half an object depth
back (the marker is on the front face).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import NDArray

from syrepoe.shared.markers import MARKER_TO_SHELF, SHELF_MARKER_ID, MarkerLayout
from syrepoe.shared.messages import ObjectType


class NoShelfMarker(ValueError):
    """The shelf marker is not in the image: no pose can be put in the shelf frame."""


@dataclass(frozen=True)
class Detection:
    """What one image gave: object poses (x, y) in the shelf frame (with the id of the marker
    each came from), and every marker found with its corners in the image."""

    poses: tuple[tuple[float, float], ...]
    marker_ids: tuple[int, ...]
    corners: tuple[NDArray[np.float32], ...]
    pose_markers: tuple[int, ...] = ()  # the marker of each pose, in the order of ``poses``
    distances: tuple[float, ...] = ()  # how far each pose's marker was from the camera (m), in that order


def _square(size: float) -> NDArray[np.float64]:
    h = size / 2
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


@dataclass
class MarkerPerception:
    """Detects markers and turns them into object poses on the shelf."""

    object_type: ObjectType
    layout: MarkerLayout = field(default_factory=MarkerLayout)

    def __post_init__(self) -> None:
        params = cv2.aruco.DetectorParameters()
        # sub-pixel corners: measured 12.6 mm -> 1.6 mm camera-frame error in the PyBullet world
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        # two adaptive-threshold passes (windows 3 and 13 px) instead of three (3, 13, 23): the
        # same markers at the same poses on the stack's images, in 60-70% of the time
        params.adaptiveThreshWinSizeMax = 13
        self._detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(self.layout.dictionary), params)

    def warm_up(self) -> None:
        """Runs detection and pose estimation once on a made-up image with two markers (the
        first call of each is several times slower than the next)."""
        dictionary = cv2.aruco.getPredefinedDictionary(self.layout.dictionary)
        img = np.full((480, 640), 255, dtype=np.uint8)
        img[300:380, 100:180] = cv2.aruco.generateImageMarker(dictionary, SHELF_MARKER_ID, 80)
        img[150:230, 300:380] = cv2.aruco.generateImageMarker(dictionary, 1, 80)
        k = np.array([[620.0, 0.0, 319.5], [0.0, 620.0, 239.5], [0.0, 0.0, 1.0]])
        self.detect(img, k)

    def _pose(self, corners: NDArray[np.float32], size: float, camera_matrix: NDArray[np.float64]
              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        ok, rvec, tvec = cv2.solvePnP(_square(size), corners.reshape(4, 2).astype(np.float64), camera_matrix, None,
                                      flags=cv2.SOLVEPNP_IPPE_SQUARE)
        if not ok:
            raise ValueError("solvePnP found no pose for a marker")
        rot, _ = cv2.Rodrigues(rvec)
        return np.asarray(rot, dtype=np.float64), np.asarray(tvec, dtype=np.float64).reshape(3)

    def detect(self, image: NDArray[np.uint8], camera_matrix: NDArray[np.float64]) -> Detection:
        """Object poses in the shelf frame; raises NoShelfMarker when the shelf marker is not seen."""
        if image.ndim != 2 or image.dtype != np.uint8:
            raise ValueError(f"expected a grey uint8 image, got shape {image.shape} of {image.dtype}")
        corners, ids, _ = self._detector.detectMarkers(image)
        found = [] if ids is None else [int(i) for i in ids.reshape(-1)]
        if SHELF_MARKER_ID not in found:
            raise NoShelfMarker(f"the shelf marker (id {SHELF_MARKER_ID}) is not in the image "
                                f"({len(found)} other markers found)")
        quads = [np.asarray(c, dtype=np.float32) for c in corners]
        k = found.index(SHELF_MARKER_ID)
        r_cs, t_cs = self._pose(quads[k], self.layout.shelf_marker_size, camera_matrix)
        # camera -> shelf: undo the shelf marker's pose in the camera, then place it on the shelf
        centre = np.array(self.layout.shelf_marker_centre)
        poses: list[tuple[tuple[float, float], int, float]] = []
        size = self.layout.object_marker_size(self.object_type)
        for j, marker_id in enumerate(found):
            if marker_id == SHELF_MARKER_ID:
                continue
            _, t_co = self._pose(quads[j], size, camera_matrix)
            in_marker = r_cs.T @ (t_co - t_cs)          # the object marker in the shelf marker's frame
            p = MARKER_TO_SHELF @ in_marker + centre     # ... in the shelf frame
            poses.append(((float(p[0]), float(p[1] + self.object_type.depth / 2)), marker_id,
                          max(1e-3, float(np.linalg.norm(t_co)))))
        poses.sort()
        return Detection(poses=tuple(p for p, _, _ in poses), marker_ids=tuple(found), corners=tuple(quads),
                         pose_markers=tuple(m for _, m, _ in poses), distances=tuple(r for _, _, r in poses))
