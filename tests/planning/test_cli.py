"""``syrepoe plan``: Fast Downward's plan format and its driver's exit codes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from planning import returncodes
from services.planner.rows import DOMAIN_FILES, Row, problem
from tests.planning.conftest import PDDL, check_plan

ROOT = Path(__file__).resolve().parents[2]


def plan(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "syrepoe.cli", "plan", *args], cwd=ROOT, capture_output=True,
                          text=True, check=False)


def test_plan_output_and_plan_file(tmp_path: Path) -> None:
    prob = tmp_path / "shelf.pddl"
    prob.write_text(problem([Row(1, True, False, 3), Row(3, False, False, 3)]))
    out = tmp_path / "sas_plan"
    p = plan(str(DOMAIN_FILES["strips"]), str(prob), "--plan-file", str(out))
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert lines == ["(push row0 c1 c3)", "(place row0 c1 c2)", "(push row0 c2 c3)", "(place row0 c2 c3)",
                     "; cost = 4 (general cost)"]
    assert out.read_text() == p.stdout
    check_plan(DOMAIN_FILES["strips"].read_text(), prob.read_text(), lines[:-1], 4)


def test_unit_cost_domains_say_unit_cost() -> None:
    p = plan(str(PDDL / "gripper-domain.pddl"), str(PDDL / "gripper-4.pddl"), "--search", "gbfs",
             "--heuristic", "hff", "--statistics")
    assert p.returncode == 0 and p.stdout.splitlines()[-1].endswith("(unit cost)")
    assert "expanded" in p.stderr and "generated" in p.stderr


def test_exit_statuses(tmp_path: Path) -> None:
    unsolvable = plan(str(PDDL / "gripper-domain.pddl"), str(PDDL / "unsolvable-gripper.pddl"))
    assert unsolvable.returncode == returncodes.SEARCH_UNSOLVABLE == 11 and "unsolvable" in unsolvable.stderr
    bad = tmp_path / "bad.pddl"
    bad.write_text("(define (domain x)\n  (:predicates (p)\n")
    syntax = plan(str(bad), str(PDDL / "gripper-4.pddl"))
    assert syntax.returncode == returncodes.TRANSLATE_INPUT_ERROR == 31
    assert f"{bad}:2:3: this '(' is never closed" in syntax.stderr
    unsupported = plan(str(DOMAIN_FILES["numeric"]), str(PDDL / "gripper-4.pddl"))
    assert unsupported.returncode == returncodes.SEARCH_UNSUPPORTED == 34 and ":numeric-fluents" in unsupported.stderr
    missing = plan("/nonexistent.pddl", str(PDDL / "gripper-4.pddl"))
    assert missing.returncode == returncodes.TRANSLATE_INPUT_ERROR and "cannot read /nonexistent.pddl" in missing.stderr
    usage = plan(str(PDDL / "gripper-domain.pddl"), str(PDDL / "gripper-4.pddl"), "--search", "dfs")
    assert usage.returncode == 2
    timeout = plan(str(PDDL / "logistics-domain.pddl"), str(PDDL / "logistics-2.pddl"), "--search", "bfs",
                   "--time-limit", "0.000001")
    assert timeout.returncode == returncodes.SEARCH_OUT_OF_TIME == 23 and "time limit" in timeout.stderr


def test_the_bundled_example_problem_plans() -> None:
    # the README's example: the paper's real shelf with rows of 2 and 1 objects, fronts occupied
    p = plan(str(DOMAIN_FILES["strips"]), str(ROOT / "examples/rows-2x3.pddl"))
    assert p.returncode == returncodes.SUCCESS, p.stderr
    lines = p.stdout.splitlines()
    assert lines[-1] == "; cost = 6 (general cost)"  # per row 2 x missing - 1, plus 1 for the occupied front
    check_plan(DOMAIN_FILES["strips"].read_text(), (ROOT / "examples/rows-2x3.pddl").read_text(), lines[:-1], 6)
