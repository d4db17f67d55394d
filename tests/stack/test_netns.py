"""The stack across three network namespaces (router | robot: arm, haptics | server:
perception, reasoner, planner) with mutual TLS and the access control on: episodes succeed on a
clean link and with 5% loss and +20 ms each way on the robot's link. Root only (CI runs as root);
the namespaces are the test's own and are removed at the end. The figures: bench/bench_netns.py."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from bench.bench_netns import ROBOT_LINK, SERVER_LINK, lossy, namespaces, run_condition
from syrepoe.shared.security import create_certificates


def test_episodes_succeed_across_namespaces_on_a_clean_and_a_bad_link(tmp_path: Path) -> None:
    assert os.geteuid() == 0, "network namespaces need root (CI runs as root)"
    assert shutil.which("nft"), "nftables is missing: scripts/setup.sh installs it"
    tls = tmp_path / "tls"
    create_certificates(tls, ["robot1"], hosts=(ROBOT_LINK[0], SERVER_LINK[0]))
    with namespaces():
        clean = run_condition("clean", 2, 2, 3, tls, tmp_path / "clean", None)
        lossy(5)
        bad = run_condition("bad", 2, 2, 3, tls, tmp_path / "bad", 0.020)
    assert clean.success == bad.success == 2, (clean, bad)
    # the delay is real: the robot's processes reached the router through the relay that holds each
    # chunk 20 ms (how much slower a decision is: bench/bench_netns.py, not an assert)
    relayed = (tmp_path / "bad" / "relay.log").read_text(encoding="utf-8").splitlines()
    assert len([line for line in relayed if line.endswith("each chunk held 20 ms")]) >= 2, relayed  # arm, haptics
    assert not (tmp_path / "clean" / "relay.log").exists()
    assert not any(Path(f"/run/netns/{ns}").exists() for ns in ("syr-router", "syr-robot", "syr-server"))
