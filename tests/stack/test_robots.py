"""Many robots through one secure router (the fleet benchmark's run, small): every robot stocks
its own shelf at the same time. That no message crosses robots is tests/shared/test_security.py's."""

from __future__ import annotations

from pathlib import Path

from bench.bench_robots import fleet
from syrepoe.shared.security import create_certificates


def test_two_robots_stock_their_shelves_through_one_router(tmp_path: Path) -> None:
    tls = tmp_path / "tls"
    create_certificates(tls, ["robot1", "robot2"])
    reports, _ = fleet(2, 2, 2, 3, tmp_path / "logs", tls, timeout=180)
    assert len(reports) == 4 and all(r["success"] for r in reports), [r["error"] for r in reports]
    assert all(r["model_exact"] for r in reports)
