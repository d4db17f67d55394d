"""Helpers for the planner tests: read the bundled PDDL, check plans independently."""

from __future__ import annotations

from pathlib import Path

from syrepoe.planning.pddl import Domain, Problem, parse_domain, parse_problem
from syrepoe.planning.validate import validate

PDDL = Path(__file__).with_name("pddl")


def load(domain: str, problem: str) -> tuple[str, str]:
    return (PDDL / f"{domain}-domain.pddl").read_text(), (PDDL / problem).read_text()


def parsed(domain_text: str, problem_text: str) -> tuple[Domain, Problem]:
    d = parse_domain(domain_text)
    return d, parse_problem(problem_text, d)


def check_plan(domain_text: str, problem_text: str, plan: list[str], cost: int) -> None:
    """The plan reaches the goal from the initial state and costs what the planner said."""
    d, p = parsed(domain_text, problem_text)
    v = validate(d, p, plan)
    assert v.valid, v.message
    assert v.cost == cost
