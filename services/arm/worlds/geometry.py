"""The kinematic shelf world: the thesis' abstract environment (Sec. 4.2) made continuous.

Rows are tracks along y. A backward push moves the front object of a row and every
object it reaches (paper Eq. 4-5 taken as the physics); when the chain would pass
the back wall it stops there and the push is blocked. A place puts an object at the
front of a row, unless the front is taken. A sideways push moves an object along x.
What the camera sees follows thesis Sec. 4.3.2: an object is seen when at least half
of its front face is in line of sight from the open front.
"""

from __future__ import annotations

import bisect
import math
import random
from dataclasses import dataclass

from syrepoe.shared.messages import ShelfSpec

EPS = 1e-9
# A neighbour whose side reaches less than this into a lane is nudged aside by a product slid
# along the lane (placed or pushed), as real products give and slide: on a shelf whose rows are
# 0 mm apart, a product a fraction of a millimetre off its row's centre otherwise blocks its
# neighbour's row for good.
SIDE_GIVE = 0.002


@dataclass(frozen=True)
class PushOutcome:
    """What a push did: whether it was blocked, how far the pushed object moved, and
    the distance it had moved when the chain met the back (None if it never did)."""

    blocked: bool
    moved: float
    contact_at: float | None


class KinematicWorld:
    """Ground truth of a shelf: the object centres, in the shelf frame."""

    def __init__(self, shelf: ShelfSpec, objects: list[tuple[float, float]] | None = None) -> None:
        self.shelf = shelf
        self.objects: list[tuple[float, float]] = []
        for x, y in objects or []:
            self.add(x, y)

    # --- geometry ----------------------------------------------------------------------------

    @property
    def w(self) -> float:
        return self.shelf.object_type.width

    @property
    def d(self) -> float:
        return self.shelf.object_type.depth

    def _lane(self, x: float, exclude: int | None = None) -> list[int]:
        """Objects that overlap sideways with an object at x, front to back."""
        idx = [i for i, (ox, _) in enumerate(self.objects) if i != exclude and abs(ox - x) < self.w - EPS]
        return sorted(idx, key=lambda i: self.objects[i][1])

    def intersects(self, x: float, y: float, exclude: int | None = None) -> bool:
        return any(abs(ox - x) < self.w - EPS and abs(oy - y) < self.d - EPS
                   for i, (ox, oy) in enumerate(self.objects) if i != exclude)

    def add(self, x: float, y: float) -> None:
        """Puts an object at (x, y); it must be on the shelf and free of the others."""
        s = self.shelf
        if not (self.w / 2 - EPS <= x <= s.width - self.w / 2 + EPS and self.d / 2 - EPS <= y <= s.depth - self.d / 2
                + EPS):
            raise ValueError(f"an object at ({x:.4f}, {y:.4f}) does not fit on the shelf")
        if self.intersects(x, y):
            raise ValueError(f"an object at ({x:.4f}, {y:.4f}) would intersect another")
        self.objects.append((x, y))

    def front_object(self, row: int) -> int | None:
        """The object nearest the front among those in the row's track, if any."""
        lane = self._lane(self.shelf.row_centre(row))
        return lane[0] if lane else None

    def row_counts(self) -> list[int]:
        """Objects per row (each object counts for the nearest row)."""
        counts = [0] * self.shelf.rows
        for x, _ in self.objects:
            counts[max(0, min(self.shelf.rows - 1, math.floor(x / self.shelf.row_pitch)))] += 1
        return counts

    def is_full(self) -> bool:
        return len(self.objects) >= self.shelf.capacity

    # --- actions -------------------------------------------------------------------------------

    def place(self, row: int, nudge: float = 0.2) -> bool:
        """A new object at the front of ``row`` (y = d/2); False when the front is taken.

        An object that overlaps the place by at most ``nudge`` object depths is pushed
        back out of the way (as a gripper would), if the chain behind it can move.
        """
        x, y = self.shelf.row_centre(row), self.d / 2
        self._nudge_aside(x, -self.d, y + self.d)
        lane = [i for i in self._lane(x) if self.objects[i][1] < y + self.d - EPS]
        if lane:
            first = min(lane, key=lambda i: self.objects[i][1])
            overlap = y + self.d - self.objects[first][1]
            if overlap > nudge * self.d + EPS or self.free_travel(first, {}) < overlap - EPS:
                return False
            self._shove(first, overlap, set())
        if self.intersects(x, y):
            return False
        self.objects.append((x, y))
        return True

    def push(self, row: int, distance: float) -> PushOutcome:
        """Pushes the front object of ``row`` back by ``distance``; the chain it reaches moves with it."""
        first = self.front_object(row)
        if first is None:
            return PushOutcome(blocked=False, moved=0.0, contact_at=None)
        self.make_way(row)
        # How far the pusher can go before the chain it gathers is against the back wall:
        # walking back from the pushed object, each object in contact adds its depth.
        limit = self.free_travel(first, {})
        moved = min(distance, limit)
        self._shove(first, moved, set())
        blocked = limit < distance - EPS
        return PushOutcome(blocked=blocked, moved=moved, contact_at=limit if blocked else None)

    def make_way(self, row: int) -> None:
        """Before a push of ``row``: what only grazes the lane of its front object (at most
        :data:`SIDE_GIVE` into it), behind it, gives way: the neighbour where it has the room, else
        the pushed object itself (what the push then meets is the chain)."""
        first = self.front_object(row)
        if first is not None:
            x, y = self.objects[first]
            self._nudge_aside(x, y - self.d, self.shelf.depth, mover=first)

    def _fits(self, x: float, y: float, exclude: int) -> bool:
        return (self.w / 2 - EPS <= x <= self.shelf.width - self.w / 2 + EPS
                and not self.intersects(x, y, exclude=exclude))

    def _nudge_aside(self, x: float, y_from: float, y_to: float, mover: int | None = None) -> None:
        """Moves each object between ``y_from`` and ``y_to`` whose side reaches at most
        :data:`SIDE_GIVE` into the lane at ``x`` out of it, where it has the room; where it has not
        (a wall, its own neighbour), ``mover`` (the object that will slide along the lane) moves
        aside instead, where it has the room (see SIDE_GIVE)."""
        for j in range(len(self.objects)):
            ox, oy = self.objects[j]
            intrusion = self.w - abs(ox - x)
            if j == mover or not (EPS < intrusion <= SIDE_GIVE + EPS and y_from < oy < y_to):
                continue
            away = math.copysign(self.w, ox - x)
            if self._fits(x + away, oy, j):
                self.objects[j] = (x + away, oy)
            elif mover is not None and self._fits(ox - away, self.objects[mover][1], mover):
                x = ox - away
                self.objects[mover] = (x, self.objects[mover][1])

    def free_travel(self, i: int, memo: dict[int, float]) -> float:
        """How far object i can move back until it, or the chain it pushes, meets the back wall."""
        if i in memo:
            return memo[i]
        x, y = self.objects[i]
        behind = [j for j in self._lane(x, exclude=i) if self.objects[j][1] > y + EPS]
        room = self.shelf.depth - self.d / 2 - y
        for j in behind:
            gap = self.objects[j][1] - y - self.d  # free space before i reaches j
            room = min(room, max(0.0, gap) + self.free_travel(j, memo))
        memo[i] = max(0.0, room)
        return memo[i]

    def _shove(self, i: int, delta: float, moved: set[int]) -> None:
        # Each object moves once per push: a pusher that has passed the old place of the
        # object it pushed must not be found behind that object.
        if delta <= EPS:
            return
        moved.add(i)
        x, y = self.objects[i]
        y1 = y + delta
        self.objects[i] = (x, y1)
        for j in self._lane(x, exclude=i):
            yj = self.objects[j][1]
            if j not in moved and y < yj and y1 + self.d > yj + EPS:
                self._shove(j, y1 + self.d - yj, moved)

    def push_sideways(self, x: float, y: float, dx: float) -> bool:
        """Moves the object nearest (x, y) along x by dx; False if none is there or it would collide.
        A push that would take it at most :data:`SIDE_GIVE` into a wall or a neighbour stops against it."""
        near = [(abs(ox - x) + abs(oy - y), i) for i, (ox, oy) in enumerate(self.objects)
                if abs(ox - x) < self.w / 2 and abs(oy - y) < self.d / 2]
        if not near:
            return False
        _, i = min(near)
        ox, oy = self.objects[i]
        nx = ox + dx
        lo, hi = self.w / 2, self.shelf.width - self.w / 2
        if lo - SIDE_GIVE <= nx < lo or hi < nx <= hi + SIDE_GIVE:  # it stops against the wall
            nx = min(max(nx, lo), hi)
        ahead = [ox2 for j, (ox2, oy2) in enumerate(self.objects) if j != i and abs(oy2 - oy) < self.d - EPS
                 and 0 < self.w - abs(ox2 - nx) <= SIDE_GIVE + EPS and (ox2 - ox) * dx > 0]
        if ahead:  # or against the neighbour it meets
            nx = min(ahead, key=lambda a: abs(a - ox)) - math.copysign(self.w, dx)
        if not self._fits(nx, oy, i):
            return False
        self.objects[i] = (nx, oy)
        return True

    # --- what the camera can see ---------------------------------------------------------------------

    def visible_fraction(self, i: int, near: list[int] | None = None) -> float:
        """The part of object i's front face in line of sight from the open front (``near``: the
        objects that may hide it, if known; default all)."""
        x, y = self.objects[i]
        left, right = x - self.w / 2, x + self.w / 2
        spans = sorted((max(left, ox - self.w / 2), min(right, ox + self.w / 2))
                       for j, (ox, oy) in ((j, self.objects[j]) for j in (range(len(self.objects)) if near is None
                                                                           else near))
                       if j != i and oy < y - EPS)
        covered, reach = 0.0, left
        for a, b in spans:
            a = max(a, reach)
            if b > a:
                covered += b - a
                reach = b
        return max(0.0, 1.0 - covered / self.w)

    def visible(self) -> list[int]:
        """Thesis Sec. 4.3.2: the objects with at least half their front face in line of sight."""
        # only objects less than a width away along x can hide one: found by bisection (a 5 x 10
        # shelf's image would otherwise spend 1.6 ms here)
        by_x = sorted(range(len(self.objects)), key=lambda j: self.objects[j][0])
        xs = [self.objects[j][0] for j in by_x]
        return [i for i, (x, _) in enumerate(self.objects) if self.visible_fraction(
            i, by_x[bisect.bisect_left(xs, x - self.w):bisect.bisect_right(xs, x + self.w)]) >= 0.5 - EPS]


def generate(shelf: ShelfSpec, rng: random.Random) -> KinematicWorld:
    """Thesis Sec. 4.3.3: a semi-random initial configuration.

    Every grid pose holds an object with probability 0.5; every object is moved
    sideways by up to a tenth of its width (uniform; on a shelf whose rows are closer
    than that allows, by less than half the inter-row distance, so that neighbours do
    not intersect; never through a wall); every object that is not at the back and has no object behind it is
    moved back, with probability 0.8, by up to one object depth (uniform).
    """
    w, d = shelf.object_type.width, shelf.object_type.depth
    jitter = min(w / 10, 0.499 * shelf.inter_row_distance)
    grid = [[rng.random() < 0.5 for _ in range(shelf.row_capacity)] for _ in range(shelf.rows)]
    world = KinematicWorld(shelf)
    for r, slots in enumerate(grid):
        for k, occupied in enumerate(slots):
            if not occupied:
                continue
            x = shelf.row_centre(r) + rng.uniform(-jitter, jitter)
            x = min(max(x, w / 2), shelf.width - w / 2)  # a wall stops it (a row exactly one product wide)
            y = (k + 0.5) * d
            at_back = k == shelf.row_capacity - 1
            if not at_back and not slots[k + 1] and rng.random() < 0.8:
                y += rng.uniform(0.0, d)
            y = min(y, shelf.depth - d / 2)
            world.add(x, y)
    return world


def from_spec(shelf: ShelfSpec, spec: str) -> KinematicWorld:
    """A world from a SPEC: rows left to right, comma-separated, each as slots from the
    front: 'x' an object at that grid pose, '.' empty (e.g. 'x..,...,.xx')."""
    rows = spec.split(",")
    if len(rows) != shelf.rows:
        raise ValueError(f"SPEC {spec!r} has {len(rows)} rows, the shelf has {shelf.rows}")
    world = KinematicWorld(shelf)
    for r, slots in enumerate(rows):
        if len(slots) != shelf.row_capacity or set(slots) - {"x", "."}:
            raise ValueError(f"SPEC row {r} {slots!r}: expected {shelf.row_capacity} characters of 'x' or '.'")
        for k, c in enumerate(slots):
            if c == "x":
                world.add(shelf.row_centre(r), (k + 0.5) * shelf.object_type.depth)
    return world
