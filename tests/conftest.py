"""Shared fixtures: the knowledge-base shelves and small helpers for building scenes."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator

import pytest

from syrepoe.services.reasoner.world_model import WorldModel
from syrepoe.shared.messages import ObjectState, Observation, ShelfSpec
from syrepoe.shared.shelves import knowledge_base_shelf

# The run's caches in a folder of its own (the knowledge base's parse, shared/shelves.py), not the
# user's ~/.cache/syrepoe: set when this file is imported, before the test modules (some read a
# shelf when imported), so that every process the tests start inherits it; removed at the end.
_CACHE = tempfile.mkdtemp(prefix="syrepoe-test-cache-")
os.environ["XDG_CACHE_HOME"] = _CACHE


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    shutil.rmtree(_CACHE, ignore_errors=True)


@pytest.fixture
def real_shelf() -> ShelfSpec:
    """The paper's real shelf: 2 rows x 3 milk cartons (w = d = 0.07, G = 0.08)."""
    return knowledge_base_shelf("real_shelf")


@pytest.fixture
def sim_shelf() -> ShelfSpec:
    """The paper's simulated shelf: 2 rows x 5 boxes (w = d = 0.06, G = 0.09)."""
    return knowledge_base_shelf("simulated_shelf")


def slot(shelf: ShelfSpec, row: int, depth_index: int) -> tuple[float, float]:
    """The grid pose of a slot: row from the left, depth_index from the front."""
    return shelf.row_centre(row), (depth_index + 0.5) * shelf.object_type.depth


def seen(model: WorldModel, t: float, *poses: tuple[float, float]) -> None:
    model.observe(Observation(t=t, poses=tuple(poses)))


def by_pose(model: WorldModel) -> list[tuple[float, float]]:
    return sorted((round(o.x, 4), round(o.y, 4)) for o in model.objects())


def at(model: WorldModel, x: float, y: float, tol: float = 1e-6) -> ObjectState:
    matches = [o for o in model.objects() if abs(o.x - x) <= tol and abs(o.y - y) <= tol]
    assert len(matches) == 1, f"expected one object at ({x}, {y}), found {model.objects()}"
    return matches[0]


@pytest.fixture
def paper_rule() -> Iterator[None]:
    """The paper's rule for seen poses (the last one replaces the stored one, association within
    the pose margin) instead of the Kalman filter, for the world models made in the test."""
    from syrepoe.services.reasoner.world_model import PoseFilter, use_pose_filter

    use_pose_filter(PoseFilter(mode="last"))
    try:
        yield
    finally:
        use_pose_filter(PoseFilter())
