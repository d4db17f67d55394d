"""The row abstraction: the generated problems, and optimal plans for them at every size."""

from __future__ import annotations

import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from syrepoe.planning.solver import solve
from syrepoe.services.planner.rows import DOMAIN_FILES, Row, optimal_cost, problem
from syrepoe.shared.messages import RowState
from tests.planning.conftest import check_plan

STRIPS = DOMAIN_FILES["strips"].read_text()
PLAIN = DOMAIN_FILES["plain"].read_text()


@st.composite
def rows(draw: st.DrawFn, max_rows: int = 6, max_capacity: int = 5) -> list[Row]:
    k = draw(st.integers(1, max_rows))
    cap = draw(st.integers(1, max_capacity))
    out = []
    for _ in range(k):
        n = draw(st.integers(0, cap))
        occ = n > 0 and draw(st.booleans())
        out.append(Row(n, occ, occ and draw(st.booleans()), cap))
    return out


@settings(max_examples=60, deadline=None)
@given(rows())
def test_optimal_plans_on_random_rows(rs: list[Row]) -> None:
    p = problem(rs)
    r = solve(STRIPS, p)
    assert r.plan is not None and r.optimal and r.general_cost
    assert r.cost == optimal_cost(rs)
    check_plan(STRIPS, p, r.plan, r.cost)


@settings(max_examples=25, deadline=None)
@given(rows(max_rows=3, max_capacity=3))
def test_hand_optimum_agrees_with_blind_search_on_the_whole_task(rs: list[Row]) -> None:
    # An independent check of Row.optimal_cost: breadth-first search, no decomposition.
    r = solve(STRIPS, problem(rs), "bfs", "blind", decomposed=False)
    assert r.cost == optimal_cost(rs)


@settings(max_examples=25, deadline=None)
@given(rows())
def test_plain_encoding_has_the_same_optimum(rs: list[Row]) -> None:
    p = problem(rs, "plain")
    r = solve(PLAIN, p)
    assert r.plan is not None and r.cost == optimal_cost(rs) and not r.general_cost
    check_plan(PLAIN, p, r.plan, r.cost)


@pytest.mark.parametrize(("k", "m"), [(2, 3), (5, 5), (10, 10), (20, 5), (50, 10)])
def test_benchmark_sizes_are_solved_optimally(k: int, m: int) -> None:
    rng = random.Random(k * 100 + m)
    rs = []
    for _ in range(k):
        n = rng.randint(0, m)
        occ = n > 0 and rng.random() < 0.7
        rs.append(Row(n, occ, occ and rng.random() < 0.3, m))
    r = solve(STRIPS, problem(rs))
    assert r.optimal and r.cost == optimal_cost(rs)
    check_plan(STRIPS, problem(rs), r.plan or [], r.cost)


def test_blocked_rows_get_no_goal_and_empty_shelf_needs_every_place() -> None:
    done = [Row(1, True, True, 3), Row(3, False, False, 3)]
    assert "(:goal (and (holds row1 c3)))" in problem(done)  # row 0 (front blocked) has none
    assert solve(STRIPS, problem(done)).plan == []
    empty = [Row(0, False, False, 3)] * 2
    assert solve(STRIPS, problem(empty)).cost == 10  # 2 x (place push place push place)


def test_numeric_encoding_keeps_the_thesis_goal() -> None:
    text = problem([Row(1, True, False, 3)], "numeric")
    assert "(or (= (count row0) (capacity row0)) (and (front-occupied row0) (front-blocked row0)))" in text
    assert "(= (capacity row0) 3)" in text and "(:metric minimize (total-cost))" in text


def test_only_the_strips_encoding_counts_the_cost() -> None:
    # :action-costs: the strips task starts its total-cost at 0; the plain one (pyperplan) has no costs
    strips, plain = problem([Row(1, True, False, 3)], "strips"), problem([Row(1, True, False, 3)], "plain")
    assert "(= (total-cost) 0)" in strips and "(:metric minimize (total-cost))" in strips
    assert "total-cost" not in plain


def test_row_validation_and_from_reasoner_state() -> None:
    with pytest.raises(ValueError, match=r"a row's capacity must be >= 1, got 0"):
        Row(0, False, False, 0)
    with pytest.raises(ValueError, match=r"count must be in 0\.\.3"):
        Row(4, False, False, 3)
    with pytest.raises(ValueError, match="only be blocked when it is occupied"):
        Row(1, False, True, 3)
    r = Row.from_state(RowState(index=0, x=0.1, count=5, capacity=3, front_occupied=True, front_blocked=True))
    assert (r.count, r.front_blocked) == (3, True)
    with pytest.raises(ValueError, match="unknown encoding"):
        problem([Row(0, False, False, 1)], "adl")
