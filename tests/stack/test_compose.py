"""compose.yaml and the launcher agree (Docker does not run on these machines: the file is
checked, not run), and the liveliness probe its health checks use works."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import yaml

from syrepoe.compose import COMPOSE_JOURNALS, COMPOSE_ROUTER, compose_yaml
from syrepoe.launch import ORDER, commands
from tests.processes import router

ROOT = Path(__file__).resolve().parents[2]


def test_compose_file_is_valid_and_generated_from_the_launcher() -> None:
    text = (ROOT / "compose.yaml").read_text()
    assert text == compose_yaml(), "compose.yaml is stale: regenerate it with `syrepoe compose > compose.yaml`"
    doc = yaml.safe_load(text)
    assert list(doc["services"]) == list(ORDER)
    cmds = commands(COMPOSE_ROUTER, "robot1", "shelf1", 2, 3, ".xx,x..", 1, listen="tcp/0.0.0.0:7447",
                    journal_dir=COMPOSE_JOURNALS)
    for name, svc in doc["services"].items():
        assert svc["command"] == cmds[name]
        assert svc["build"] == "." and svc["image"] == "syrepoe:latest"
        assert svc["healthcheck"]["test"][:3] == ["CMD", "syrepoe-alive", name]
        if name != "router":
            assert svc["depends_on"]["router"]["condition"] == "service_healthy"
    for argv in cmds.values():  # every command is an installed console script
        assert (Path(sys.executable).parent / argv[0]).exists(), argv[0]
    assert "scripts/setup.sh" in (ROOT / "Dockerfile").read_text()


def test_liveliness_probe() -> None:
    alive = Path(sys.executable).parent / "syrepoe-alive"
    with router() as stack:
        up = subprocess.run([str(alive), "router", "--router", stack.endpoint, "--timeout", "20"],
                            capture_output=True, text=True, check=False)
        assert up.returncode == 0, up.stderr
        down = subprocess.run([str(alive), "haptics", "--router", stack.endpoint, "--timeout", "1"],
                              capture_output=True, text=True, check=False)
        assert down.returncode == 1 and "no liveliness token from haptics" in down.stderr
