"""``syrepoe plan``: Fast Downward's plan format and its driver's exit codes."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest

from syrepoe.cli import build_parser as cli_parser
from syrepoe.planning import returncodes
from syrepoe.services.planner.rows import DOMAIN_FILES, Row, problem
from tests.planning.conftest import PDDL, check_plan

ROOT = Path(__file__).resolve().parents[2]


def plan(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "syrepoe.cli", "plan", *args], cwd=ROOT, capture_output=True,
                          text=True, check=False, timeout=300)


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
                   "--time-limit", "0.000001")  # out before parsing is done: the translate phase's code
    assert timeout.returncode == returncodes.TRANSLATE_OUT_OF_TIME == 21 and "time limit" in timeout.stderr
    # a formula nested thousands deep: before, a RecursionError traceback and exit 1
    deep = tmp_path / "deep.pddl"
    deep.write_text("(define (domain d) (:predicates (p)) (:action a :parameters () :precondition "
                    + "(and " * 3000 + "(p)" + ")" * 3000 + " :effect (p)))")
    problem = tmp_path / "p.pddl"
    problem.write_text("(define (problem q) (:domain d) (:init) (:goal (p)))")
    nested = plan(str(deep), str(problem))
    assert nested.returncode == returncodes.TRANSLATE_INPUT_ERROR and "Traceback" not in nested.stderr
    assert "a formula nested too deeply" in nested.stderr


CUBE = """(define (domain cube) (:requirements :strips)
  (:predicates (p ?a ?b ?c) (q ?a))
  (:action a :parameters (?a ?b ?c) :precondition (and (q ?a) (q ?b) (q ?c)) :effect (p ?a ?b ?c)))"""


def _cube_problem(n: int) -> str:
    """One action of three parameters over ``n`` objects: n^3 ground actions (the issue's case: 8 million)."""
    objs = " ".join(f"o{i}" for i in range(n))
    init = " ".join(f"(q o{i})" for i in range(n))
    return f"(define (problem c) (:domain cube) (:objects {objs}) (:init {init}) (:goal (p o0 o1 o2)))"


def _gripper_problem(n: int) -> str:
    """Gripper with ``n`` balls to carry from room a to room b (a blind search of it grows without end)."""
    balls = " ".join(f"b{i}" for i in range(n))
    return (f"(define (problem g{n}) (:domain gripper) (:objects rooma roomb - room {balls} - ball left right - "
            "gripper) (:init (at-robby rooma) (free left) (free right) "
            + " ".join(f"(at b{i} rooma)" for i in range(n)) + ") (:goal (and "
            + " ".join(f"(at b{i} roomb)" for i in range(n)) + ")))")


def test_the_time_limit_holds_in_grounding_and_in_the_search(tmp_path: Path) -> None:
    # each would run for minutes (grounding 8 million actions; a blind breadth-first search of
    # gripper with 40 balls): the limit ends them within a second of it, with the phase's code
    (tmp_path / "cube.pddl").write_text(CUBE)
    (tmp_path / "cube-200.pddl").write_text(_cube_problem(200))
    # (how long they take is bench/'s business: test_the_timer_is_armed_with_the_limit_and_disarmed
    # and the search tests check the mechanism)
    grounding = plan(str(tmp_path / "cube.pddl"), str(tmp_path / "cube-200.pddl"), "--time-limit", "2")
    assert grounding.returncode == returncodes.TRANSLATE_OUT_OF_TIME, grounding.stderr
    assert "ran out in grounding the task" in grounding.stderr
    (tmp_path / "gripper-40.pddl").write_text(_gripper_problem(40))
    search = plan(str(PDDL / "gripper-domain.pddl"), str(tmp_path / "gripper-40.pddl"), "--search", "bfs",
                  "--no-decompose", "--time-limit", "2")
    assert search.returncode == returncodes.SEARCH_OUT_OF_TIME, search.stderr
    assert "ran out in the search" in search.stderr


@pytest.mark.parametrize(("search", "heuristic"), [("gbfs", "hff"), ("astar", "lmcut"), ("lama", "hff")])
def test_the_time_limit_holds_inside_one_expansion(tmp_path: Path, search: str, heuristic: str) -> None:
    """The overshoot the competition benchmark found (57 s for --time-limit 10: the clock was read
    every 256 expansions, and one expansion evaluated h^FF on hundreds of successors): on gripper
    with 250 balls one eager expansion evaluates h^FF on 502 successors of a 2,004-action task, about
    a second of work (256 of them: minutes). The timer ends it inside the expansion all the same
    (without it the run would go on for minutes and fail on the subprocess's 300 s timeout)."""
    (tmp_path / "gripper-250.pddl").write_text(_gripper_problem(250))
    run = plan(str(PDDL / "gripper-domain.pddl"), str(tmp_path / "gripper-250.pddl"), "--search", search,
               "--heuristic", heuristic, "--no-decompose", "--time-limit", "2")
    assert run.returncode == returncodes.SEARCH_OUT_OF_TIME, run.stderr


def test_the_timer_is_armed_with_the_limit_and_disarmed(monkeypatch: pytest.MonkeyPatch,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    """What stops a run inside an expansion is the real-time timer: armed with the whole limit as
    the run starts (not later, not longer) and disarmed before anything is reported."""
    armed: list[tuple[int, float]] = []
    real = signal.setitimer

    def setitimer(which: int, seconds: float, interval: float = 0.0) -> tuple[float, float]:
        armed.append((which, seconds))
        return real(which, seconds, interval)

    monkeypatch.setattr(signal, "setitimer", setitimer)
    args = cli_parser().parse_args(["plan", str(PDDL / "gripper-domain.pddl"), str(PDDL / "gripper-4.pddl"),
                                    "--time-limit", "7"])
    assert args.func(args) == returncodes.SUCCESS
    assert armed == [(signal.ITIMER_REAL, 7.0), (signal.ITIMER_REAL, 0)]
    assert "; cost = 11" in capsys.readouterr().out


def test_a_binary_file_and_a_missing_plan_folder_are_one_line_errors(tmp_path: Path) -> None:
    binary = tmp_path / "x.pddl"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff")
    p = plan(str(binary), str(PDDL / "gripper-4.pddl"))
    assert p.returncode == returncodes.TRANSLATE_INPUT_ERROR and p.stderr.strip() == (
        f"error: {binary}: not a PDDL text file (byte 1 is not UTF-8)")
    p = plan(str(PDDL / "gripper-domain.pddl"), str(PDDL / "gripper-4.pddl"), "--plan-file",
             str(tmp_path / "no" / "plan"))
    assert p.returncode == returncodes.USAGE_ERROR and p.stdout == "" and "does not exist" in p.stderr


def test_the_bundled_example_problem_plans() -> None:
    # the README's example: the paper's real shelf with rows of 2 and 1 objects, fronts occupied
    p = plan(str(DOMAIN_FILES["strips"]), str(ROOT / "examples/rows-2x3.pddl"))
    assert p.returncode == returncodes.SUCCESS, p.stderr
    lines = p.stdout.splitlines()
    assert lines[-1] == "; cost = 6 (general cost)"  # per row 2 x missing - 1, plus 1 for the occupied front
    check_plan(DOMAIN_FILES["strips"].read_text(), (ROOT / "examples/rows-2x3.pddl").read_text(), lines[:-1], 6)


def test_the_memory_limit_holds_in_grounding_and_in_the_search(tmp_path: Path) -> None:
    # the case took 5 GB grounding; a blind breadth-first search of gripper with 40 balls
    # grows without end: each ends with its phase's code once it reaches the limit
    (tmp_path / "cube.pddl").write_text(CUBE)
    (tmp_path / "cube-200.pddl").write_text(_cube_problem(200))
    grounding = plan(str(tmp_path / "cube.pddl"), str(tmp_path / "cube-200.pddl"), "--memory-limit", "250",
                     "--time-limit", "60")
    assert grounding.returncode == returncodes.TRANSLATE_OUT_OF_MEMORY, grounding.stderr
    assert "the memory limit of 250 MiB ran out in grounding the task" in grounding.stderr
    (tmp_path / "gripper-40.pddl").write_text(_gripper_problem(40))
    search = plan(str(PDDL / "gripper-domain.pddl"), str(tmp_path / "gripper-40.pddl"), "--search", "bfs",
                  "--no-decompose", "--memory-limit", "300", "--time-limit", "120")
    assert search.returncode == returncodes.SEARCH_OUT_OF_MEMORY, search.stderr
    assert "ran out in the search" in search.stderr


def test_a_plan_found_under_a_memory_limit_is_the_same(tmp_path: Path) -> None:
    args = [str(PDDL / "gripper-domain.pddl"), str(PDDL / "gripper-4.pddl")]
    free, limited = plan(*args), plan(*args, "--memory-limit", "1024", "--statistics")
    assert limited.returncode == free.returncode == returncodes.SUCCESS, limited.stderr
    assert limited.stdout == free.stdout and "expanded" in limited.stderr
    for bad in ("10", "lots"):
        p = plan(*args, "--memory-limit", bad)
        assert p.returncode == returncodes.USAGE_ERROR and "--memory-limit" in p.stderr
