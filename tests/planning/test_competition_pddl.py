"""What the planning competitions' STRIPS and action-cost tracks need beyond plain STRIPS:
``(either ...)`` types and action costs from static functions (transport's road lengths)."""

from __future__ import annotations

import pytest

from syrepoe.planning.grounding import ground
from syrepoe.planning.pddl import PddlError, UnsupportedFeature, parse_domain, parse_problem
from syrepoe.planning.solver import solve
from syrepoe.planning.validate import validate
from tests.planning.conftest import check_plan

# zenotravel's way: one predicate for people and aircraft
EITHER = """(define (domain ferry)
  (:requirements :typing)
  (:types person plane city)
  (:predicates (at ?x - (either person plane) ?c - city) (in ?p - person ?a - plane))
  (:action board :parameters (?p - person ?a - plane ?c - city)
    :precondition (and (at ?p ?c) (at ?a ?c)) :effect (and (not (at ?p ?c)) (in ?p ?a)))
  (:action debark :parameters (?p - person ?a - plane ?c - city)
    :precondition (and (in ?p ?a) (at ?a ?c)) :effect (and (not (in ?p ?a)) (at ?p ?c)))
  (:action fly :parameters (?x - (either plane) ?from ?to - city)
    :precondition (at ?x ?from) :effect (and (not (at ?x ?from)) (at ?x ?to))))"""
EITHER_PROBLEM = """(define (problem p) (:domain ferry)
  (:objects ann - person jet - plane rome oslo - city)
  (:init (at ann rome) (at jet oslo))
  (:goal (at ann oslo)))"""

# transport's way: the cost of a drive is the road's length, given in :init
ROADS = """(define (domain roads)
  (:requirements :typing :action-costs)
  (:types place truck)
  (:predicates (road ?a ?b - place) (at ?t - truck ?p - place))
  (:functions (road-length ?a ?b - place) - number (total-cost) - number)
  (:action drive :parameters (?t - truck ?a ?b - place)
    :precondition (and (at ?t ?a) (road ?a ?b))
    :effect (and (not (at ?t ?a)) (at ?t ?b) (increase (total-cost) (road-length ?a ?b)))))"""
ROADS_PROBLEM = """(define (problem p) (:domain roads)
  (:objects x y z - place t - truck)
  (:init (at t x) (road x y) (road y z) (road x z)
         (= (road-length x y) 2) (= (road-length y z) 3) (= (road-length x z) 9) (= (total-cost) 0))
  (:goal (at t z)) (:metric minimize (total-cost)))"""


def test_either_types_bind_objects_of_each_type() -> None:
    d = parse_domain(EITHER)
    assert d.predicates["at"] == ("(either person plane)", "city")
    p = parse_problem(EITHER_PROBLEM, d)
    task = ground(d, p)
    # board/debark/fly with the right types only: ann never flies, jet is never boarded
    names = {a.name for a in task.actions}
    assert "(fly jet oslo rome)" in names and not any(n.startswith("(fly ann") for n in names)
    r = solve(EITHER, EITHER_PROBLEM)
    assert r.plan == ["(fly jet oslo rome)", "(board ann jet rome)", "(fly jet rome oslo)", "(debark ann jet oslo)"]
    check_plan(EITHER, EITHER_PROBLEM, r.plan, r.cost)
    assert not validate(d, p, ["(fly ann rome oslo)"]).valid  # a person is not a plane


def test_either_with_an_unknown_type_and_either_objects_are_refused() -> None:
    with pytest.raises(PddlError, match="unknown type '\\(either plane boat\\)'"):
        parse_domain(EITHER.replace("(?x - (either plane)", "(?x - (either plane boat)"))
    with pytest.raises(UnsupportedFeature, match=r"objects of an \(either \.\.\.\) type"):
        parse_problem(EITHER_PROBLEM.replace("jet - plane", "jet - (either plane person)"), parse_domain(EITHER))


def test_action_costs_from_a_static_function() -> None:
    d = parse_domain(ROADS)
    p = parse_problem(ROADS_PROBLEM, d)
    assert p.values[("road-length", "x", "z")] == 9
    costs = {a.name: a.cost for a in ground(d, p).actions}
    assert costs == {"(drive t x y)": 2, "(drive t y z)": 3, "(drive t x z)": 9}
    r = solve(ROADS, ROADS_PROBLEM)  # optimal: the two short roads (5) before the long one (9)
    assert r.plan == ["(drive t x y)", "(drive t y z)"] and r.cost == 5 and r.optimal and r.general_cost
    check_plan(ROADS, ROADS_PROBLEM, r.plan, r.cost)
    assert validate(d, p, ["(drive t x z)"]).cost == 9


def test_a_road_without_a_length_is_no_action() -> None:
    # Fast Downward's reading too: an action whose cost term has no value is not applicable
    problem = ROADS_PROBLEM.replace("(= (road-length x y) 2) ", "")
    costs = {a.name: a.cost for a in ground(parse_domain(ROADS), parse_problem(problem, parse_domain(ROADS))).actions}
    assert "(drive t x y)" not in costs
    assert solve(ROADS, problem).cost == 9


@pytest.mark.parametrize(("domain", "problem", "message"), [
    (ROADS.replace("(increase (total-cost) (road-length ?a ?b))", "(increase (total-cost) (fuel ?a))"), ROADS_PROBLEM,
     "the cost must be a whole number or a term of a declared function"),
    (ROADS.replace("(road-length ?a ?b))", "(road-length ?a))"), ROADS_PROBLEM, "takes 2"),
    (ROADS, ROADS_PROBLEM.replace("(road-length x z) 9", "(road-length x z) 2.5"), "must be a whole number >= 0"),
    (ROADS, ROADS_PROBLEM.replace("(= (road-length x z) 9)", "(= (speed x z) 9)"), "undeclared functions"),
    (ROADS.replace(" (total-cost) - number", ""), ROADS_PROBLEM, "(total-cost) is not declared"),
])
def test_cost_errors_say_what_is_wrong(domain: str, problem: str, message: str) -> None:
    with pytest.raises(PddlError, match=message.replace("(", r"\(").replace(")", r"\)").replace(".", r"\.")) as e:
        parse_problem(problem, parse_domain(domain))
    assert ":" in str(e.value).split(" ")[0]  # FILE:LINE:COL
