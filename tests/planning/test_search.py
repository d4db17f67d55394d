"""The searches on small standard STRIPS problems: every plan is replayed by the lifted
validator; optimality is checked where the search claims it."""

from __future__ import annotations

import time

import pytest

from syrepoe.planning.grounding import ground
from syrepoe.planning.pddl import parse_domain, parse_problem
from syrepoe.planning.search import ALGORITHMS, SearchTimeout, search
from syrepoe.planning.solver import solve
from tests.planning.conftest import check_plan, load

PROBLEMS = [("blocksworld", "blocksworld-sussman.pddl", 6), ("blocksworld", "blocksworld-4.pddl", 8),
            ("gripper", "gripper-4.pddl", 11), ("logistics", "logistics-2.pddl", 13)]
COMBINATIONS = [(s, h) for s in ALGORITHMS for h in ("blind", "hmax", "lmcut", "hadd", "hff")
                if not (s == "bfs" and h != "blind") and not (s == "lama" and h != "hff")]  # lama: its own


@pytest.mark.parametrize(("domain", "problem", "optimum"), PROBLEMS)
@pytest.mark.parametrize(("search", "heuristic"), COMBINATIONS)
def test_plans_are_valid(domain: str, problem: str, optimum: int, search: str, heuristic: str) -> None:
    d, p = load(domain, problem)
    r = solve(d, p, search, heuristic)
    assert r.plan is not None and not r.unsolvable
    check_plan(d, p, r.plan, r.cost)
    assert r.cost >= optimum
    assert r.optimal == ((search == "astar" and heuristic in ("blind", "hmax", "lmcut")) or search == "bfs")
    if r.optimal:
        assert r.cost == optimum
    assert r.expanded > 0 and r.generated >= r.expanded


@pytest.mark.parametrize(("domain", "problem", "optimum"), PROBLEMS)
def test_known_optima_agree_with_breadth_first_search(domain: str, problem: str, optimum: int) -> None:
    d, p = load(domain, problem)
    assert solve(d, p, "bfs", "blind").cost == optimum


@pytest.mark.parametrize("search", ALGORITHMS)
def test_unsolvable_is_proven(search: str) -> None:
    d, _ = load("gripper", "gripper-4.pddl")
    p = load("gripper", "unsolvable-gripper.pddl")[1]
    r = solve(d, p, search, "hff" if search != "bfs" else "blind")
    assert r.plan is None and r.unsolvable


def test_relaxed_reachable_but_unsolvable_goal_is_proven_by_search() -> None:
    # (on a a): stacking a on itself is relaxed-reachable (holding a, clear a) but never
    # possible; the search exhausts the states and proves it.
    d, _ = load("blocksworld", "blocksworld-sussman.pddl")
    p = """(define (problem x) (:domain blocksworld) (:objects a - block)
             (:init (ontable a) (clear a) (handempty)) (:goal (on a a)))"""
    r = solve(d, p)
    assert r.plan is None and r.unsolvable and r.expanded > 0


def test_goal_fact_no_action_adds_is_unsolvable_without_search() -> None:
    d, _ = load("logistics", "logistics-2.pddl")
    p = load("logistics", "logistics-2.pddl")[1].replace("(at pkg2 apt1)", "(in-city pos1 city2)")
    r = solve(d, p)
    assert r.plan is None and r.unsolvable and r.expanded == 0


def test_goal_already_true_is_the_empty_plan() -> None:
    d, _ = load("blocksworld", "blocksworld-sussman.pddl")
    p = "(define (problem x) (:domain blocksworld) (:objects a - block) (:init (ontable a) (clear a) (handempty))" \
        " (:goal (ontable a)))"
    r = solve(d, p)
    assert r.plan == [] and r.cost == 0 and r.optimal


def test_negative_goals_and_preconditions() -> None:
    d = """(define (domain switches) (:requirements :strips :negative-preconditions)
      (:predicates (on ?x) (broken ?x))
      (:action toggle-on :parameters (?x) :precondition (and (not (on ?x)) (not (broken ?x))) :effect (on ?x))
      (:action toggle-off :parameters (?x) :precondition (on ?x) :effect (not (on ?x))))"""
    p = """(define (problem s) (:domain switches) (:objects a b c)
      (:init (on a) (broken c)) (:goal (and (not (on a)) (on b) (not (on c)))))"""
    r = solve(d, p, "astar", "hmax")
    assert r.plan is not None and r.optimal and r.cost == 2
    check_plan(d, p, r.plan, r.cost)


def test_decomposition_keeps_the_optimum() -> None:
    d, p = load("gripper", "gripper-4.pddl")
    a = solve(d, p, decomposed=True)
    b = solve(d, p, decomposed=False)
    assert a.cost == b.cost == 11 and a.components == 1  # one robot couples every ball


def test_time_limit() -> None:
    from syrepoe.planning.search import SearchTimeout

    d, p = load("logistics", "logistics-2.pddl")
    with pytest.raises(SearchTimeout):
        solve(d, p, "bfs", "blind", time_limit=1e-9)


@pytest.mark.parametrize(("domain", "problem", "optimum"), PROBLEMS)
def test_lmcut_lies_between_hmax_and_the_true_cost(domain: str, problem: str, optimum: int) -> None:
    """Admissible and at least h^max, on the states of a random walk (each state's true cost by
    A* with the blind heuristic from it)."""
    import dataclasses
    import random

    from syrepoe.planning import heuristics
    from syrepoe.planning.grounding import ground
    from syrepoe.planning.pddl import parse_domain, parse_problem
    from syrepoe.planning.search import search
    from syrepoe.planning.successors import SuccessorGenerator

    d, p = load(domain, problem)
    dom = parse_domain(d)
    task = ground(dom, parse_problem(p, dom))
    lmcut, hmax = heuristics.make("lmcut", task), heuristics.make("hmax", task)
    h0 = lmcut(task.init)
    assert h0 is not None and h0 <= optimum
    gen, rng, state = SuccessorGenerator(task), random.Random(3), task.init
    tighter = 0
    for _ in range(12):
        true = search(dataclasses.replace(task, init=state), "astar", "blind").cost
        h_lm, h_max = lmcut(state), hmax(state)
        assert h_lm is not None and h_max is not None
        assert h_max <= h_lm <= true, (state, h_max, h_lm, true)
        tighter += h_lm > h_max
        state = rng.choice(gen.successors(state))[1]
    assert tighter > 0  # it is worth its cost: closer to the truth than h^max somewhere


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_a_deadline_already_passed_stops_the_search_at_its_first_expansion(algorithm: str) -> None:
    """The search reads the clock at its first expansion and every 256th after it (the timer of
    ``syrepoe plan --time-limit`` covers what lies between): gripper-4 is solved in fewer than 256
    expansions by every search, so a deadline passed before it starts must end it at the first."""
    d, p = load("gripper", "gripper-4.pddl")
    domain = parse_domain(d)
    task = ground(domain, parse_problem(p, domain))
    assert search(task, algorithm, "hff" if algorithm == "lama" else "blind").expanded < 256
    with pytest.raises(SearchTimeout):
        search(task, algorithm, "hff" if algorithm == "lama" else "blind", deadline=time.monotonic() - 1.0)


LINE = """(define (domain line) (:requirements :strips)
  (:predicates (at ?p) (next ?p ?q))
  (:action move :parameters (?p ?q) :precondition (and (at ?p) (next ?p ?q)) :effect (and (at ?q) (not (at ?p)))))"""
LINE_3 = """(define (problem three) (:domain line) (:objects p0 p1 p2)
  (:init (at p0) (next p0 p1) (next p1 p0) (next p1 p2)) (:goal (at p2)))"""


@pytest.mark.parametrize(("algorithm", "evaluated"), [
    ("astar", 3), ("gbfs", 3),  # eager: p0, then p1 when generated, p2 when generated (p0 again: seen)
    ("lazy-gbfs", 2), ("lama", 2),  # lazy: p0 and p1 when taken; p2 is the goal when taken, not evaluated
    ("bfs", 0),  # blind: no heuristic
])
def test_the_counts_are_those_of_a_search_by_hand(algorithm: str, evaluated: int) -> None:
    # p0 <-> p1 -> p2: expand p0 (generates p1), expand p1 (generates p0 and p2), take p2
    d = parse_domain(LINE)
    r = search(ground(d, parse_problem(LINE_3, d)), algorithm, "blind" if algorithm == "bfs" else "hff")
    assert r.plan is not None and len(r.plan) == 2
    assert (r.expanded, r.generated, r.evaluated) == (2, 3, evaluated)
