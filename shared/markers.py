"""Where the ArUco markers are: the layout the camera renders and perception reads.

One marker at the shelf's front-left corner (id 0) defines the shelf frame for
perception; every object carries a marker centred on its front face. Markers do not
identify objects (paper Sec. IV-C): perception uses their poses only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from syrepoe.shared.messages import ObjectType

SHELF_MARKER_ID = 0


@dataclass(frozen=True)
class MarkerLayout:
    """Marker sizes and the shelf marker's place, in metres (shelf frame)."""

    dictionary: int = 0  # cv2.aruco.DICT_4X4_50
    shelf_marker_size: float = 0.05
    # centre of the shelf marker: on the shelf's front edge, left, just below the floor
    shelf_marker_centre: tuple[float, float, float] = (0.03, 0.0, -0.03)
    object_marker_fraction: float = 0.7  # of the smaller of the front face's width and height

    def object_marker_size(self, t: ObjectType) -> float:
        return self.object_marker_fraction * min(t.width, t.height)

    def object_marker_centre(self, t: ObjectType, x: float, y: float) -> tuple[float, float, float]:
        """The marker's centre on the front face of an object centred at (x, y)."""
        return x, y - t.depth / 2, t.height / 2


# A marker's own frame (OpenCV's convention): x right, y up, z out of the marker towards
# the viewer. On the shelf every marker faces the open front (-y), upright:
MARKER_TO_SHELF: NDArray[np.float64] = np.array([[1.0, 0.0, 0.0],
                                                 [0.0, 0.0, -1.0],
                                                 [0.0, 1.0, 0.0]])
"""Rotation of a front-facing marker's frame in the shelf frame (columns: the marker's axes)."""


def marker_corners(centre: tuple[float, float, float], size: float) -> NDArray[np.float64]:
    """The 4 corners of a front-facing marker in the shelf frame, in ArUco's order:
    top-left, top-right, bottom-right, bottom-left (as seen from the front)."""
    cx, cy, cz = centre
    h = size / 2
    return np.array([[cx - h, cy, cz + h], [cx + h, cy, cz + h], [cx + h, cy, cz - h], [cx - h, cy, cz - h]])
