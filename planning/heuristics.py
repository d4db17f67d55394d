"""Heuristics on a ground task: blind, h^max, h^add and h^FF (delete relaxation).

Each ``make_*`` returns a function from a state to an estimate, or ``None`` for a
state from which the relaxed task, and so the task, has no solution (a dead end).
Negative preconditions and negative goals are ignored by the relaxation.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable

from planning.grounding import Task

Heuristic = Callable[[int], float | None]
ADMISSIBLE = frozenset({"blind", "hmax"})
NAMES = ("blind", "hmax", "hadd", "hff")


def make_blind(task: Task) -> Heuristic:
    """0 in a goal state, else the cheapest action cost (FD's blind heuristic)."""
    cheapest = min((a.cost for a in task.actions), default=0)

    def h(state: int) -> float | None:
        return 0 if task.is_goal(state) else cheapest

    return h


class _Relaxed:
    """Shared structure of the delete-relaxation heuristics."""

    def __init__(self, task: Task) -> None:
        self.task = task
        n = len(task.facts)
        self.pre_of: list[list[int]] = [[] for _ in range(n)]
        self.no_pre: list[int] = []
        for i, a in enumerate(task.actions):
            for f in a.pre_facts:
                self.pre_of[f].append(i)
            if not a.pre_facts:
                self.no_pre.append(i)
        self.n_pre = [len(a.pre_facts) for a in task.actions]

    def costs(self, state: int, additive: bool) -> tuple[list[float], list[int]]:
        """Generalised Dijkstra: fact costs and, per fact, its best supporter (-1: none/initial)."""
        task = self.task
        inf = float("inf")
        n = len(task.facts)
        cost = [inf] * n
        supporter = [-1] * n
        remaining = list(self.n_pre)
        acc = [0.0] * len(task.actions)
        heap: list[tuple[float, int]] = []
        s, i = state, 0
        while s:
            if s & 1:
                cost[i] = 0.0
                heap.append((0.0, i))
            s >>= 1
            i += 1
        actions = task.actions

        def fire(ai: int, c: float) -> None:
            a = actions[ai]
            total = c + a.cost
            for f in a.add_facts:
                if total < cost[f]:
                    cost[f] = total
                    supporter[f] = ai
                    heapq.heappush(heap, (total, f))

        for ai in self.no_pre:
            fire(ai, 0.0)
        goal_left = len(task.goal_facts)
        goal = set(task.goal_facts)
        while heap:
            c, f = heapq.heappop(heap)
            if c > cost[f]:
                continue
            if f in goal:
                goal_left -= 1
                goal.discard(f)
                if goal_left == 0 and not additive:
                    break
            for ai in self.pre_of[f]:
                acc[ai] = acc[ai] + c if additive else max(acc[ai], c)
                remaining[ai] -= 1
                if remaining[ai] == 0:
                    fire(ai, acc[ai])
        return cost, supporter


def _goal_cost(task: Task, additive: bool) -> Heuristic:
    r = _Relaxed(task)

    def h(state: int) -> float | None:
        if task.is_goal(state):
            return 0
        cost, _ = r.costs(state, additive=additive)
        goal_costs = [cost[g] for g in task.goal_facts]
        v = sum(goal_costs) if additive else max(goal_costs, default=0.0)
        return None if v == float("inf") else v

    return h


def make_hmax(task: Task) -> Heuristic:
    """h^max: the costliest goal fact in the delete relaxation (admissible)."""
    return _goal_cost(task, additive=False)


def make_hadd(task: Task) -> Heuristic:
    """h^add: the sum of the goal facts' relaxed costs (not admissible)."""
    return _goal_cost(task, additive=True)


def make_hff(task: Task) -> Heuristic:
    """h^FF: the cost of a relaxed plan extracted from h^add's best supporters."""
    r = _Relaxed(task)
    actions = task.actions

    def h(state: int) -> float | None:
        if task.is_goal(state):
            return 0
        cost, supporter = r.costs(state, additive=True)
        if any(cost[g] == float("inf") for g in task.goal_facts):
            return None
        used: set[int] = set()
        stack = [g for g in task.goal_facts if cost[g] > 0]
        marked = set(stack)
        while stack:
            f = stack.pop()
            ai = supporter[f]
            if ai < 0 or ai in used:
                continue
            used.add(ai)
            for p in actions[ai].pre_facts:
                if p not in marked and cost[p] > 0:
                    marked.add(p)
                    stack.append(p)
        return float(sum(actions[ai].cost for ai in used))

    return h


def make(name: str, task: Task) -> Heuristic:
    """The heuristic called ``name`` (one of NAMES) for ``task``."""
    makers = {"blind": make_blind, "hmax": make_hmax, "hadd": make_hadd, "hff": make_hff}
    if name not in makers:
        raise ValueError(f"unknown heuristic {name!r}: expected one of {', '.join(NAMES)}")
    return makers[name](task)
