"""The ADL fragment: its conditions and effects read in negation normal form, compiled by the
grounding (quantifiers expanded, disjunctions split or made derived facts, conditional effects,
stratified axioms), searched optimally and checked by the lifted validator."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from syrepoe.planning import grounding, returncodes
from syrepoe.planning.grounding import ground
from syrepoe.planning.heuristics import Unsupported, make_hmax, make_lmcut
from syrepoe.planning.pddl import And, Literal, Or, PddlError, Quantified, parse_domain, parse_problem
from syrepoe.planning.search import search
from syrepoe.planning.solver import solve
from syrepoe.planning.validate import validate
from tests.planning.conftest import check_plan

# Lamps in rooms: a switch flips every lamp of its room (a conditional effect each way); the goal
# says every lamp is on (a universal goal) and a room may be left only while none of its lamps
# is broken (an existential precondition, negated).
LAMPS = """(define (domain lamps) (:requirements :adl :typing)
  (:types room lamp)
  (:predicates (in ?l - lamp ?r - room) (on ?l - lamp) (broken ?l - lamp) (at ?r - room) (door ?a ?b - room))
  (:action flip :parameters (?r - room)
    :precondition (at ?r)
    :effect (forall (?l - lamp) (when (in ?l ?r) (and (when (on ?l) (not (on ?l))) (when (not (on ?l)) (on ?l))))))
  (:action walk :parameters (?a ?b - room)
    :precondition (and (at ?a) (door ?a ?b) (not (exists (?l - lamp) (and (in ?l ?a) (broken ?l)))))
    :effect (and (not (at ?a)) (at ?b)))
  (:action mend :parameters (?l - lamp ?r - room)
    :precondition (and (at ?r) (in ?l ?r) (imply (broken ?l) (not (on ?l))))
    :effect (not (broken ?l))))"""
LAMPS_PROBLEM = """(define (problem two) (:domain lamps)
  (:objects r1 r2 - room l1 l2 l3 - lamp)
  (:init (at r1) (door r1 r2) (door r2 r1) (in l1 r1) (in l2 r2) (in l3 r2) (broken l1))
  (:goal (forall (?l - lamp) (on ?l))))"""

# Reachability as a derived predicate (recursive), and its negation one layer up
GRAPH = """(define (domain graph) (:requirements :strips :derived-predicates :negative-preconditions)
  (:predicates (edge ?a ?b) (start ?a) (reach ?a) (cut ?a) (lost ?a) (node ?a))
  (:derived (reach ?x) (or (start ?x) (exists (?y) (and (reach ?y) (edge ?y ?x)))))
  (:derived (lost ?x) (and (node ?x) (not (reach ?x))))
  (:action link :parameters (?a ?b) :precondition (and (node ?a) (node ?b) (not (edge ?a ?b)))
    :effect (edge ?a ?b)))"""
GRAPH_PROBLEM = """(define (problem g) (:domain graph)
  (:objects a b c d)
  (:init (start a) (node a) (node b) (node c) (node d) (edge a b) (edge c d))
  (:goal (and (reach d) (not (lost c)))))"""


def test_conditions_are_read_in_negation_normal_form() -> None:
    d = parse_domain(LAMPS)
    walk = next(a for a in d.actions if a.name == "walk")
    # (not (exists ...)) is a forall of the negated body: (or (not (in ?l ?a)) (not (broken ?l)))
    assert walk.precondition[0].atom.predicate == "at" and len(walk.precondition) == 2
    q = walk.condition
    assert isinstance(q, Quantified) and q.universal and isinstance(q.body, Or)
    assert all(isinstance(x, Literal) and not x.positive for x in q.body.parts)
    mend = next(a for a in d.actions if a.name == "mend")
    assert mend.condition == Or((Literal(mend.condition.parts[0].atom, False),  # type: ignore[union-attr]
                                 Literal(mend.condition.parts[1].atom, False)))  # type: ignore[union-attr]
    flip = next(a for a in d.actions if a.name == "flip")
    assert len(flip.effects) == 2 and all(e.variables == (("?l", "lamp"),) for e in flip.effects)
    assert all(isinstance(e.condition, And) for e in flip.effects)
    p = parse_problem(LAMPS_PROBLEM, d)
    assert p.goal == () and isinstance(p.goal_condition, Quantified)


def test_conditional_effects_searched_and_validated() -> None:
    task = ground(*_parsed(LAMPS, LAMPS_PROBLEM))
    assert task.conditional and not task.axioms
    with pytest.raises(Unsupported, match="conditional effects"):
        make_lmcut(task)
    optimal = search(task, "bfs")  # every action costs 1: breadth-first is optimal, with no heuristic
    astar = search(task, "astar", "hmax")
    assert optimal.plan is not None and astar.plan is not None and astar.optimal
    assert astar.cost == optimal.cost == 4  # mend l1 (before it is on), flip r1, walk, flip r2
    plan = [task.actions[i].name for i in astar.plan]
    check_plan(LAMPS, LAMPS_PROBLEM, plan, 4)
    for heuristic in ("hadd", "hff"):
        r = search(task, "gbfs", heuristic)
        assert r.plan is not None
        check_plan(LAMPS, LAMPS_PROBLEM, [task.actions[i].name for i in r.plan], int(r.cost))
    lama = search(task, "lama")
    assert lama.plan is not None
    check_plan(LAMPS, LAMPS_PROBLEM, [task.actions[i].name for i in lama.plan], int(lama.cost))


def test_a_wrong_plan_is_refused_by_the_validator() -> None:
    d, p = _parsed(LAMPS, LAMPS_PROBLEM)
    # l1 is broken in r1: leaving r1 before mending it breaks walk's precondition
    v = validate(d, p, ["(walk r1 r2)"])
    assert not v.valid and "precondition" in v.message
    # flipping r2 twice leaves its lamps as they were: the goal does not hold
    v = validate(d, p, ["(mend l1 r1)", "(flip r1)", "(walk r1 r2)", "(flip r2)", "(flip r2)"])
    assert not v.valid and "goal" in v.message
    # mend's (imply (broken ?l) (not (on ?l))): l1 broken and on (after the flip) may not be mended
    v = validate(d, p, ["(flip r1)", "(mend l1 r1)"])
    assert not v.valid and "precondition" in v.message


def test_a_disjunctive_precondition_is_one_action_per_disjunct() -> None:
    d, p = _parsed(LAMPS, LAMPS_PROBLEM)
    task = ground(d, p)
    mends = [a for a in task.actions if a.name == "(mend l1 r1)"]
    assert len(mends) == 2  # (not (broken l1)) or (not (on l1))
    assert {frozenset(task.facts[f] for f in a.pre_neg_facts) for a in mends} == {
        frozenset({"(broken l1)"}), frozenset({"(on l1)"})}


def test_a_large_disjunction_becomes_derived_facts(monkeypatch: pytest.MonkeyPatch) -> None:
    d, p = _parsed(LAMPS, LAMPS_PROBLEM)
    split = search(ground(d, p), "astar", "hmax")
    monkeypatch.setattr(grounding, "DNF_LIMIT", 1)
    task = ground(d, p)
    assert task.axioms and any(f.startswith("(new-axiom@") for f in task.facts)
    r = search(task, "astar", "hmax")
    assert r.plan is not None and r.cost == split.cost
    check_plan(LAMPS, LAMPS_PROBLEM, [task.actions[i].name for i in r.plan], int(r.cost))


def test_derived_predicates_layer_by_layer() -> None:
    d, p = _parsed(GRAPH, GRAPH_PROBLEM)
    task = ground(d, p)
    assert len(task.axioms) == 2  # reach, then lost (it negates reach)
    held = {task.facts[i] for i in grounding.bits(task.init)}
    assert {"(reach a)", "(reach b)", "(lost c)", "(lost d)"} <= held and "(reach c)" not in held
    r = search(task, "astar", "lmcut")  # axioms cost 0: LM-cut stays admissible
    bfs = search(task, "bfs")
    assert r.plan is not None and r.optimal and r.cost == bfs.cost == 1  # link a c (or b c): c, then d reached
    assert make_lmcut(task)(task.init) == make_hmax(task)(task.init) == 1
    check_plan(GRAPH, GRAPH_PROBLEM, [task.actions[i].name for i in r.plan], int(r.cost))
    v = validate(d, p, ["(link d a)"])
    assert not v.valid and "goal" in v.message  # d is still not reached from a
    v = validate(d, p, ["(link c d)"])
    assert not v.valid and "precondition" in v.message  # the edge is there already


@pytest.mark.parametrize(("text", "message"), [
    (GRAPH.replace("(:action link", "(:action bad :parameters (?a) :effect (reach ?a))\n(:action link"),
     "reach is a derived predicate: no action may change it"),
    (GRAPH.replace("(:derived (lost ?x)", "(:derived (gone ?x)"), "derived predicate 'gone' is not declared"),
    (GRAPH.replace("(edge ?y ?x)", "(edge ?z ?x)"), "?z is not a parameter or a quantified variable"),
    (GRAPH.replace("(:action link :parameters (?a ?b) :precondition (and",
                   "(:action link :parameters (?a ?b) :precondition (and (forall (?q - nothing) (node ?q))"),
     "unknown type 'nothing'"),
])
def test_bad_adl_is_refused_where_it_is(text: str, message: str) -> None:
    with pytest.raises(PddlError, match=message.replace("(", r"\(").replace("?", r"\?")) as e:
        parse_domain(text, "g.pddl")
    assert str(e.value).startswith("g.pddl:")


def test_derived_facts_are_not_initial_facts_and_must_be_stratified() -> None:
    d = parse_domain(GRAPH)
    with pytest.raises(PddlError, match="reach is a derived predicate"):
        parse_problem(GRAPH_PROBLEM.replace("(start a)", "(start a) (reach c)"), d)
    loop = GRAPH.replace("(and (node ?x) (not (reach ?x)))", "(and (node ?x) (not (lost ?x)))")
    with pytest.raises(PddlError, match="not stratified: lost depends on its own negation"):
        ground(*_parsed(loop, GRAPH_PROBLEM))


def test_an_effect_that_changes_nothing_when_its_condition_fails_is_not_conditional() -> None:
    """Schedule's kind: (when (p ?x) (not (p ?x))) is a plain delete, (when (not (q)) (q)) a plain
    add; with no conditional effect left LM-cut applies."""
    text = """(define (domain s) (:requirements :adl)
      (:predicates (p ?x) (q) (done ?x) (obj ?x))
      (:action go :parameters (?x) :precondition (and (obj ?x) (not (done ?x)))
        :effect (and (done ?x) (when (not (q)) (q)) (forall (?y) (when (p ?y) (not (p ?y)))))))"""
    problem = """(define (problem s1) (:domain s) (:objects a b) (:init (obj a) (obj b) (p a))
      (:goal (and (done a) (done b) (q) (not (p a)))))"""
    task = ground(*_parsed(text, problem))
    assert not task.conditional and task.simple
    r = solve(text, problem)
    assert r.plan is not None and r.optimal and r.cost == 2 and r.heuristic == "lmcut"
    check_plan(text, problem, r.plan, 2)


def _parsed(domain: str, problem: str):  # type: ignore[no-untyped-def]
    d = parse_domain(domain)
    return d, parse_problem(problem, d)


def test_the_command_falls_back_from_lm_cut_and_says_so(tmp_path: Path) -> None:
    (tmp_path / "d.pddl").write_text(LAMPS)
    (tmp_path / "p.pddl").write_text(LAMPS_PROBLEM)
    run = [sys.executable, "-m", "syrepoe.cli", "plan", str(tmp_path / "d.pddl"), str(tmp_path / "p.pddl")]
    p = subprocess.run([*run, "--statistics"], capture_output=True, text=True, check=False, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "note: LM-cut does not handle conditional effects" in p.stderr and "heuristic hmax" in p.stderr
    assert "; optimal" in p.stderr and p.stdout.splitlines()[-1] == "; cost = 4 (unit cost)"
    check_plan(LAMPS, LAMPS_PROBLEM, p.stdout.splitlines()[:-1], 4)
    p = subprocess.run([*run, "--heuristic", "lmcut"], capture_output=True, text=True, check=False, timeout=120)
    assert p.returncode == returncodes.SEARCH_UNSUPPORTED
    assert p.stderr.strip() == ("error: unsupported: --heuristic lmcut: LM-cut does not handle conditional effects "
                                "(it would not be admissible)")
