"""The PDDL reader: what it accepts, and errors with line and column."""

from __future__ import annotations

import pytest

from syrepoe.planning.pddl import PddlError, UnsupportedFeature, parse_domain, parse_problem
from syrepoe.services.planner.rows import DOMAIN_FILES
from tests.planning.conftest import load

GOOD = """(define (domain d) (:requirements :strips)
  (:predicates (p) (q))
  (:action a :parameters () :precondition (p) :effect (and (q) (not (p)))))"""


def test_reads_the_bundled_domains() -> None:
    for name in ("blocksworld", "gripper", "logistics"):
        d = parse_domain(load(name, f"{name}-domain.pddl")[0])
        assert d.name == name and d.actions
    d = parse_domain(DOMAIN_FILES["strips"].read_text())
    assert d.uses_action_costs and {a.name for a in d.actions} == {"place", "push"}
    assert all(a.cost == 1 for a in d.actions)


@pytest.mark.parametrize(("text", "where", "message"), [
    (GOOD.replace("(q))", "(q)", 1), "1:1", "never closed"),
    (GOOD + ")", "3:76", "unexpected ')'"),                      # the extra ')' after column 75
    (GOOD.replace("(:predicates", "(:predicatez"), "2:4", "unknown domain section :predicatez"),
    (GOOD.replace(":effect (and (q)", ":effect (and (r)"), "3:61", "undeclared predicate 'r'"),
    (GOOD.replace(":precondition (p)", ":precondition (p ?x)"), "3:44", "(p ?x) has 1 arguments"),
    ("", "1:1", "empty file"),
    ("define", "1:1", "expected '('"),
    (GOOD.replace(":parameters ()", ":parameters (?x -)"), "3:30", "'-' must be followed by a type"),
])
def test_syntax_errors_have_line_and_column(text: str, where: str, message: str) -> None:
    with pytest.raises(PddlError) as e:
        parse_domain(text, "d.pddl")
    assert str(e.value).startswith(f"d.pddl:{where}:"), str(e.value)
    assert message in str(e.value)


@pytest.mark.parametrize(("text", "message"), [
    (GOOD.replace(":strips", ":strips :durative-actions"), "requirement :durative-actions is not supported"),
    (GOOD.replace(":effect (and (q)", ":effect (and (assign (f) 1)"), "(assign ...) effects are not supported"),
    (GOOD.replace(":strips", ":strips :action-costs").replace("(:predicates", "(:functions (total-cost))\n(:predicates")
     .replace(":effect (and (q)", ":effect (and (when (p) (increase (total-cost) 2))"),
     "a cost inside (forall ...) or (when ...) is not supported"),
])
def test_unsupported_features_are_named(text: str, message: str) -> None:
    with pytest.raises(UnsupportedFeature, match=message.replace("(", r"\(").replace(")", r"\)")):
        parse_domain(text)


def test_numeric_row_domain_is_refused_by_requirement() -> None:
    with pytest.raises(UnsupportedFeature, match=":numeric-fluents"):
        parse_domain(DOMAIN_FILES["numeric"].read_text())


def test_unknown_requirement_is_an_input_error() -> None:
    with pytest.raises(PddlError, match="unknown requirement ':stirps'") as e:
        parse_domain(GOOD.replace(":strips", ":stirps"))
    assert not isinstance(e.value, UnsupportedFeature)


def test_problem_errors() -> None:
    d = parse_domain(GOOD)
    with pytest.raises(PddlError, match="problem is for domain 'other'"):
        parse_problem("(define (problem x) (:domain other) (:init) (:goal (q)))", d)
    text = "(define (problem x) (:domain d) (:init (p)) (:goal (r)))"
    with pytest.raises(PddlError, match=f"p.pddl:1:{text.index('(r)') + 2}: undeclared predicate 'r'"):
        parse_problem(text, d, "p.pddl")
    with pytest.raises(PddlError, match="has no :goal"):
        parse_problem("(define (problem x) (:domain d) (:init (p)))", d)
    with pytest.raises(PddlError, match="'b' is not an object"):
        parse_problem("(define (problem x) (:domain d) (:init (p b)) (:goal (q)))", d)
