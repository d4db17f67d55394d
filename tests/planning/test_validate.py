"""The plan checker used to check every planner's plans."""

from __future__ import annotations

from syrepoe.planning.validate import validate
from tests.planning.conftest import load, parsed


def test_validator_rejects_what_is_wrong() -> None:
    d, p = parsed(*load("blocksworld", "blocksworld-sussman.pddl"))
    good = ["(unstack c a)", "(put-down c)", "(pick-up b)", "(stack b c)", "(pick-up a)", "(stack a b)"]
    assert validate(d, p, good).valid and validate(d, p, good).cost == 6
    assert "precondition (clear a) does not hold" in validate(d, p, ["(pick-up a)"]).message
    assert "goal (on a b) does not hold" in validate(d, p, good[:4]).message
    assert "unknown action" in validate(d, p, ["(fly a)"]).message
    assert "takes 2 arguments" in validate(d, p, ["(stack a)"]).message
    assert "unknown object 'z'" in validate(d, p, ["(pick-up z)"]).message
