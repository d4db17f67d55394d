"""Fact landmarks are true somewhere on every plan; the landmark count falls to 0 at the goal."""

from __future__ import annotations

import pytest

from syrepoe.planning.grounding import Task, bits, ground
from syrepoe.planning.landmarks import LandmarkCount, PreferredFF, landmarks
from syrepoe.planning.pddl import parse_domain, parse_problem
from syrepoe.planning.search import search
from tests.planning.conftest import load
from tests.planning.test_competition_pddl import ROADS, ROADS_PROBLEM


def _task(domain: str, problem: str) -> Task:
    d = parse_domain(domain)
    return ground(d, parse_problem(problem, d))


CASES = [load("blocksworld", "blocksworld-sussman.pddl"), load("blocksworld", "blocksworld-4.pddl"),
         load("gripper", "gripper-4.pddl"), load("logistics", "logistics-2.pddl"), (ROADS, ROADS_PROBLEM)]


@pytest.mark.parametrize("case", range(len(CASES)))
def test_every_landmark_is_reached_on_every_plan(case: int) -> None:
    task = _task(*CASES[case])
    marks = landmarks(task)
    assert marks & task.goal == task.goal  # the goal facts are landmarks
    count = LandmarkCount(task)
    for algorithm, heuristic in (("astar", "lmcut"), ("gbfs", "hff"), ("lama", "hff"), ("bfs", "blind")):
        plan = search(task, algorithm, heuristic).plan
        assert plan is not None
        state, seen, accepted = task.init, task.init, count.accept(task.init, 0)
        for ai in plan:
            a = task.actions[ai]
            state = (state & ~a.delete) | a.add
            seen |= state
            accepted = count.accept(state, accepted)
        missing = [task.facts[f] for f in bits(marks & ~seen)]
        assert not missing, f"{algorithm}: landmarks never true on its plan: {missing}"
        assert count.value(state, accepted) == 0
    assert count.value(task.init, count.accept(task.init, 0)) == (marks & ~task.init).bit_count()


def test_sussman_landmarks_include_holding_each_block_that_must_move() -> None:
    task = _task(*CASES[0])
    names = {task.facts[f] for f in bits(landmarks(task))}
    assert {"(holding a)", "(holding b)", "(clear a)"} <= names, names


def test_preferred_operators_are_applicable_relaxed_plan_actions() -> None:
    task = _task(*CASES[2])
    ev = PreferredFF(task)(task.init)
    assert ev.value is not None and ev.value > 0 and ev.preferred
    for ai in ev.preferred:
        a = task.actions[ai]
        assert task.init & a.pre == a.pre
