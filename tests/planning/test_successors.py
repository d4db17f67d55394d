"""The successor generator gives exactly the actions a scan of every action finds applicable."""

from __future__ import annotations

import random
from pathlib import Path

import pytest

from syrepoe.planning.grounding import Task, ground, to_mask
from syrepoe.planning.pddl import parse_domain, parse_problem
from syrepoe.planning.successors import SuccessorGenerator
from tests.planning.conftest import load
from tests.planning.test_competition_pddl import ROADS, ROADS_PROBLEM

ROOT = Path(__file__).resolve().parents[2]


def _scan(task: Task, state: int) -> list[int]:
    return [i for i, a in enumerate(task.actions) if state & a.pre == a.pre and not state & a.pre_neg]


def _task(domain: str, problem: str) -> Task:
    d = parse_domain(domain)
    return ground(d, parse_problem(problem, d))


NEGATIVE = """(define (domain lights) (:requirements :strips :negative-preconditions)
  (:predicates (on ?x) (lamp ?x) (fuse))
  (:action switch-on :parameters (?x) :precondition (and (lamp ?x) (not (on ?x)) (fuse)) :effect (on ?x))
  (:action switch-off :parameters (?x) :precondition (and (lamp ?x) (on ?x)) :effect (not (on ?x)))
  (:action blow :parameters () :precondition (not (fuse)) :effect (fuse)))"""
NEGATIVE_PROBLEM = """(define (problem p) (:domain lights) (:objects a b c)
  (:init (lamp a) (lamp b) (lamp c)) (:goal (and (on a) (on b))))"""


@pytest.mark.parametrize("scan_below", [0, 1000])  # the tree on every task; the scan on every task
@pytest.mark.parametrize("case", [("blocksworld", "blocksworld-4.pddl"), ("gripper", "gripper-4.pddl"),
                                  ("logistics", "logistics-2.pddl"), "roads", "negative"])
def test_the_applicable_actions_are_the_ones_a_scan_finds(case: object, scan_below: int,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("syrepoe.planning.successors.SCAN_BELOW", scan_below)
    if case == "roads":
        task = _task(ROADS, ROADS_PROBLEM)
    elif case == "negative":
        task = _task(NEGATIVE, NEGATIVE_PROBLEM)
    else:
        assert isinstance(case, tuple)
        task = _task(*load(case[0], case[1]))
    gen = SuccessorGenerator(task)
    rng = random.Random(7)
    n = len(task.facts)
    states = [task.init, 0, (1 << n) - 1]
    states += [to_mask(tuple(f for f in range(n) if rng.random() < p)) for p in (0.1, 0.3, 0.5, 0.8) for _ in range(50)]
    for state in states:
        assert sorted(gen.applicable(state)) == _scan(task, state)
    # and the successors are the scan's, in the same order (the searches' tie-breaking)
    assert [i for i, _ in gen.successors(task.init)] == _scan(task, task.init)
    some = next(i for i in range(len(task.actions)) if i in gen.applicable(task.init)) if gen.applicable(task.init) \
        else None
    if some is not None:
        a = task.actions[some]
        assert dict(gen.successors(task.init))[some] == (task.init & ~a.delete) | a.add


def test_grounding_gives_the_same_actions_in_the_same_order_in_every_process() -> None:
    """The searches break ties by action order: it must not follow Python's string hashing, which
    changes from process to process (the initial facts are a set)."""
    import subprocess
    import sys

    from tests.planning.conftest import PDDL

    code = ("import sys; from syrepoe.planning.pddl import parse_domain, parse_problem; "
            "from syrepoe.planning.grounding import ground; "
            f"d = parse_domain(open({str(PDDL / 'logistics-domain.pddl')!r}).read()); "
            f"t = ground(d, parse_problem(open({str(PDDL / 'logistics-2.pddl')!r}).read(), d)); "
            "print('|'.join(a.name for a in t.actions)); print('|'.join(t.facts))")
    outs = {subprocess.run([sys.executable, "-c", code], env={"PYTHONHASHSEED": str(seed), "PATH": ""},
                           capture_output=True, text=True, check=True, cwd=ROOT).stdout for seed in (1, 2, 3, 4)}
    assert len(outs) == 1
