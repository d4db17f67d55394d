"""Search on a ground task: breadth-first, A*, greedy best-first (eager and lazy), and LAMA's
kind of lazy greedy search (``lama``), with duplicate detection and statistics, as Fast
Downward offers them."""

from __future__ import annotations

import heapq
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from syrepoe.planning import heuristics
from syrepoe.planning.grounding import Task
from syrepoe.planning.landmarks import LandmarkCount, PreferredFF
from syrepoe.planning.successors import SuccessorGenerator

Successors = Callable[[int], list[tuple[int, int]]]

ALGORITHMS = ("astar", "gbfs", "lazy-gbfs", "lama", "bfs")


class SearchTimeout(Exception):
    """The time limit ran out before the search ended."""


@dataclass
class SearchResult:
    """``plan`` holds action indices of the task (None: no plan); counts as Fast Downward reports them."""

    plan: list[int] | None
    cost: float
    optimal: bool          # the search proves the plan cheapest
    unsolvable: bool       # the search proves there is no plan
    expanded: int = 0
    generated: int = 0
    evaluated: int = 0
    seconds: float = 0.0


def _path(parents: dict[int, tuple[int, int]], state: int) -> list[int]:
    plan = []
    while state in parents:
        state, ai = parents[state]
        plan.append(ai)
    plan.reverse()
    return plan


def search(task: Task, algorithm: str = "astar", heuristic: str = "lmcut",
           deadline: float | None = None) -> SearchResult:
    """Runs ``algorithm`` with ``heuristic``; ``deadline`` is a time.monotonic() value."""
    start = time.perf_counter()
    if algorithm not in ALGORITHMS:
        raise ValueError(f"unknown search {algorithm!r}: expected one of {', '.join(ALGORITHMS)}")
    if not task.goal_reachable:
        return SearchResult(None, 0.0, optimal=False, unsolvable=True, seconds=time.perf_counter() - start)
    h = heuristics.make(heuristic, task) if algorithm in ("astar", "gbfs", "lazy-gbfs") else None
    succ = SuccessorGenerator(task).successors
    if algorithm == "bfs":
        r = _bfs(task, succ, deadline)
        r.optimal = r.plan is not None and task.unit_cost()
    elif algorithm == "astar":
        assert h is not None
        r = _astar(task, succ, h, deadline)
        r.optimal = r.plan is not None and heuristic in heuristics.ADMISSIBLE
    elif algorithm == "gbfs":
        assert h is not None
        r = _gbfs(task, succ, h, deadline)
    elif algorithm == "lama":
        r = _lama(task, succ, deadline)
    else:
        assert h is not None
        r = _lazy_gbfs(task, succ, h, deadline)
    r.seconds = time.perf_counter() - start
    return r


def _check(deadline: float | None, expanded: int) -> None:
    """SearchTimeout once ``deadline`` has passed: read at the first expansion and every 256th
    after it (a deadline passed before the search began ends it at once)."""
    if deadline is not None and expanded & 255 == 1 and time.monotonic() > deadline:
        raise SearchTimeout


def _visit(task: Task, parent: int, ai: int, closed: set[int], parents: dict[int, tuple[int, int]]) -> int | None:
    """A lazy search's entry (parent, action; parent < 0: the initial state) taken: the state it
    reaches, now closed and with its parent recorded; None if it was closed already."""
    if parent < 0:
        state = task.init
    else:
        a = task.actions[ai]
        state = (parent & ~a.delete) | a.add if task.simple else task.apply(parent, ai)
    if state in closed:
        return None
    closed.add(state)
    if parent >= 0:
        parents[state] = (parent, ai)
    return state


def _cost(task: Task, plan: list[int]) -> float:
    return float(sum(task.actions[i].cost for i in plan))


def _bfs(task: Task, succ: Successors, deadline: float | None) -> SearchResult:
    parents: dict[int, tuple[int, int]] = {}
    seen = {task.init}
    queue = deque([task.init])
    expanded = generated = 0
    while queue:
        state = queue.popleft()
        if task.is_goal(state):
            plan = _path(parents, state)
            return SearchResult(plan, _cost(task, plan), False, False, expanded, generated)
        expanded += 1
        _check(deadline, expanded)
        for ai, nxt in succ(state):
            generated += 1
            if nxt not in seen:
                seen.add(nxt)
                parents[nxt] = (state, ai)
                queue.append(nxt)
    return SearchResult(None, 0.0, False, True, expanded, generated)


def _astar(task: Task, succ: Successors, h: heuristics.Heuristic, deadline: float | None) -> SearchResult:
    h0 = h(task.init)
    if h0 is None:
        return SearchResult(None, 0.0, False, True, 0, 0, 1)
    g: dict[int, float] = {task.init: 0.0}
    hs: dict[int, float] = {task.init: h0}
    parents: dict[int, tuple[int, int]] = {}
    closed: set[int] = set()
    counter = 0
    # ties on f go to the lower h (closer to the goal), then first in
    open_list: list[tuple[float, float, int, int]] = [(h0, h0, counter, task.init)]
    expanded = generated = 0
    evaluated = 1
    while open_list:
        f, _, _, state = heapq.heappop(open_list)
        if state in closed or f > g[state] + hs[state]:
            continue
        if task.is_goal(state):
            plan = _path(parents, state)
            return SearchResult(plan, g[state], False, False, expanded, generated, evaluated)
        closed.add(state)
        expanded += 1
        _check(deadline, expanded)
        gs = g[state]
        for ai, nxt in succ(state):
            generated += 1
            ng = gs + task.actions[ai].cost
            if ng >= g.get(nxt, float("inf")):
                continue
            hn = hs.get(nxt)
            if hn is None:
                if nxt in hs:
                    continue
                hv2 = h(nxt)
                evaluated += 1
                if hv2 is None:
                    hs[nxt] = float("inf")
                    continue
                hn = hs[nxt] = hv2
            if hn == float("inf"):
                continue
            g[nxt] = ng
            parents[nxt] = (state, ai)
            closed.discard(nxt)  # reopen if a cheaper path turns up
            counter += 1
            heapq.heappush(open_list, (ng + hn, hn, counter, nxt))
    return SearchResult(None, 0.0, False, True, expanded, generated, evaluated)


def _gbfs(task: Task, succ: Successors, h: heuristics.Heuristic, deadline: float | None) -> SearchResult:
    h0 = h(task.init)
    if h0 is None:
        return SearchResult(None, 0.0, False, True, 0, 0, 1)
    parents: dict[int, tuple[int, int]] = {}
    seen = {task.init}
    counter = 0
    open_list: list[tuple[float, int, int]] = [(h0, counter, task.init)]
    expanded = generated = 0
    evaluated = 1
    while open_list:
        _, _, state = heapq.heappop(open_list)
        if task.is_goal(state):
            plan = _path(parents, state)
            return SearchResult(plan, _cost(task, plan), False, False, expanded, generated, evaluated)
        expanded += 1
        _check(deadline, expanded)
        for ai, nxt in succ(state):
            generated += 1
            if nxt in seen:
                continue
            seen.add(nxt)
            hn = h(nxt)
            evaluated += 1
            if hn is None:
                continue
            parents[nxt] = (state, ai)
            counter += 1
            heapq.heappush(open_list, (hn, counter, nxt))
    return SearchResult(None, 0.0, False, True, expanded, generated, evaluated)


def _lazy_gbfs(task: Task, succ: Successors, h: heuristics.Heuristic, deadline: float | None) -> SearchResult:
    # Successors are queued with their parent's value and evaluated only when taken.
    parents: dict[int, tuple[int, int]] = {}
    closed: set[int] = set()
    counter = 0
    open_list: list[tuple[float, int, int, int]] = [(0.0, counter, -1, -1)]  # (h of parent, tie, parent, action)
    expanded = generated = evaluated = 0
    while open_list:
        _, _, parent, ai = heapq.heappop(open_list)
        state = _visit(task, parent, ai, closed, parents)
        if state is None:
            continue
        if task.is_goal(state):
            plan = _path(parents, state)
            return SearchResult(plan, _cost(task, plan), False, False, expanded, generated, evaluated)
        hv = h(state)
        evaluated += 1
        if hv is None:
            continue
        expanded += 1
        _check(deadline, expanded)
        for ai2, nxt in succ(state):
            generated += 1
            if nxt not in closed:
                counter += 1
                heapq.heappush(open_list, (hv, counter, state, ai2))
    return SearchResult(None, 0.0, False, True, expanded, generated, evaluated)


def _lama(task: Task, succ: Successors, deadline: float | None) -> SearchResult:
    """LAMA's first search (Fast Downward's ``lama-first``): lazy greedy best-first on h^FF and the
    landmark count, both with unit costs, alternating between four queues (each heuristic's,
    and each one's preferred successors only: the actions of h^FF's relaxed plan), the preferred
    queues boosted by 1000 turns whenever a heuristic reaches a new best value. Successors are
    queued with their parent's values and evaluated when taken; no state is expanded twice."""
    ff, count = PreferredFF(task), LandmarkCount(task)
    queues: list[list[tuple[float, int, int, int]]] = [[], [], [], []]  # ff, ff preferred, lm, lm preferred
    priority = [0, 0, 0, 0]
    best = [float("inf"), float("inf")]
    parents: dict[int, tuple[int, int]] = {}
    accepted: dict[int, int] = {}
    closed: set[int] = set()
    counter = 0
    heapq.heappush(queues[0], (0.0, 0, -1, -1))  # (parent's value, tie, parent, action): the initial state
    expanded = generated = evaluated = 0
    while True:
        live = [q for q in range(4) if queues[q]]
        if not live:
            return SearchResult(None, 0.0, False, True, expanded, generated, evaluated)
        q = min(live, key=lambda i: priority[i])
        priority[q] += 1
        _, _, parent, ai = heapq.heappop(queues[q])
        state = _visit(task, parent, ai, closed, parents)
        if state is None:
            continue
        reached = accepted[state] = count.accept(state, accepted.get(parent, 0))
        if task.is_goal(state):
            plan = _path(parents, state)
            return SearchResult(plan, _cost(task, plan), False, False, expanded, generated, evaluated)
        ev = ff(state)
        evaluated += 1
        if ev.value is None:  # a dead end of the relaxation: of the task too
            continue
        h_lm = float(count.value(state, reached))
        progress = False
        for i, v in enumerate((ev.value, h_lm)):
            if v < best[i]:
                best[i], progress = v, True
        if progress:
            priority[1] -= 1000
            priority[3] -= 1000
        expanded += 1
        _check(deadline, expanded)
        for ai2, nxt in succ(state):
            generated += 1
            if nxt in closed:
                continue
            counter += 1
            heapq.heappush(queues[0], (ev.value, counter, state, ai2))
            heapq.heappush(queues[2], (h_lm, counter, state, ai2))
            if ai2 in ev.preferred:
                heapq.heappush(queues[1], (ev.value, counter, state, ai2))
                heapq.heappush(queues[3], (h_lm, counter, state, ai2))
