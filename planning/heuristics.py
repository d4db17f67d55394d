"""Heuristics on a ground task: blind, h^max, h^add, h^FF and LM-cut (delete relaxation).

Each ``make_*`` returns a function from a state to an estimate, or ``None`` for a
state from which the relaxed task, and so the task, has no solution (a dead end).
Negative preconditions and negative goals are ignored by the relaxation. The relaxation's
actions are the task's :attr:`~syrepoe.planning.grounding.Task.relaxed` ones: each conditional
effect an action of its own (with its action's cost), each axiom an action of cost 0.
LM-cut refuses a task with conditional effects (:func:`unsupported`): its cuts could count one
action's cost once for each of its effects, and it would no longer be admissible (Fast Downward's
refuses them too).
"""

from __future__ import annotations

import heapq
from collections.abc import Callable

from syrepoe.planning.grounding import Task, bits

Heuristic = Callable[[int], float | None]
ADMISSIBLE = frozenset({"blind", "hmax", "lmcut"})
NAMES = ("blind", "hmax", "lmcut", "hadd", "hff")


class Unsupported(ValueError):
    """A heuristic that cannot be used on a task (say, LM-cut with conditional effects)."""


def unsupported(name: str, task: Task) -> str | None:
    """Why heuristic ``name`` cannot be used on ``task``, or None."""
    if name == "lmcut" and task.conditional:
        return "LM-cut does not handle conditional effects (it would not be admissible)"
    return None


def make_blind(task: Task) -> Heuristic:
    """0 in a goal state, else the cheapest action cost (FD's blind heuristic)."""
    cheapest = min((a.cost for a in task.actions), default=0)

    def h(state: int) -> float | None:
        return 0 if task.is_goal(state) else cheapest

    return h


class Relaxed:
    """Shared structure of the delete-relaxation heuristics."""

    def __init__(self, task: Task, unit: bool = False) -> None:
        self.task = task
        self.actions = task.relaxed
        # unit: every action costs 1 (an axiom still 0)
        self.action_cost = [(1 if a.origin >= 0 else 0) if unit else a.cost for a in self.actions]
        self.identity = task.simple  # a relaxed action is the task's action of the same index
        n = len(task.facts)
        self.pre_of: list[list[int]] = [[] for _ in range(n)]
        self.no_pre: list[int] = []
        for i, a in enumerate(self.actions):
            for f in a.pre_facts:
                self.pre_of[f].append(i)
            if not a.pre_facts:
                self.no_pre.append(i)
        self.n_pre = [len(a.pre_facts) for a in self.actions]

    def origins(self, used: set[int]) -> set[int]:
        """The task's actions behind relaxed actions ``used`` (an axiom is none)."""
        if self.identity:
            return used
        return {o for o in (self.actions[i].origin for i in used) if o >= 0}

    def costs(self, state: int, additive: bool) -> tuple[list[float], list[int]]:
        """Generalised Dijkstra: fact costs and, per fact, its best supporter (-1: none/initial)."""
        task = self.task
        inf = float("inf")
        n = len(task.facts)
        cost = [inf] * n
        supporter = [-1] * n
        remaining = list(self.n_pre)
        acc = [0.0] * len(self.actions)
        heap: list[tuple[float, int]] = []
        s, i = state, 0
        while s:
            if s & 1:
                cost[i] = 0.0
                heap.append((0.0, i))
            s >>= 1
            i += 1
        actions = self.actions
        action_cost = self.action_cost

        def fire(ai: int, c: float) -> None:
            a = actions[ai]
            total = c + action_cost[ai]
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

    def relaxed_plan(self, state: int) -> set[int] | None:
        """The relaxed actions of a relaxed plan from ``state`` (h^add's best supporters, back from
        the goal facts), or None if the relaxed task has no plan (a dead end)."""
        cost, supporter = self.costs(state, additive=True)
        if any(cost[g] == float("inf") for g in self.task.goal_facts):
            return None
        actions = self.actions
        used: set[int] = set()
        stack = [g for g in self.task.goal_facts if cost[g] > 0]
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
        return used


def _goal_cost(task: Task, additive: bool) -> Heuristic:
    r = Relaxed(task)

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
    r = Relaxed(task)
    actions = task.actions

    def h(state: int) -> float | None:
        if task.is_goal(state):
            return 0
        used = r.relaxed_plan(state)
        return None if used is None else float(sum(actions[ai].cost for ai in r.origins(used)))

    return h


def make_lmcut(task: Task) -> Heuristic:
    """LM-cut (Helmert and Domshlak 2009), admissible and much closer to h* than h^max: while the
    relaxed goal costs something, h^max's precondition choice (each action's costliest
    precondition) gives a justification graph; the actions that cross from the part reachable
    from the state into the goal zone (whence the goal is reached for free) are a landmark, a cut:
    every plan uses one of them. Their cheapest cost is added to h and taken off each of them."""
    if (why := unsupported("lmcut", task)) is not None:
        raise Unsupported(why)
    relaxed = task.relaxed  # the actions and the axioms (cost 0)
    n, m = len(task.facts), len(relaxed)
    init, goal = n, n + 1  # artificial facts: the state's own fact and the goal's
    pre = [list(a.pre_facts) or [init] for a in relaxed] + [list(task.goal_facts) or [init]]
    add = [list(a.add_facts) for a in relaxed] + [[goal]]
    base = [a.cost for a in relaxed] + [0]  # action m: the goal's, from the goal facts to `goal`
    pre_of: list[list[int]] = [[] for _ in range(n + 2)]
    achievers: list[list[int]] = [[] for _ in range(n + 2)]
    for a in range(m + 1):
        for f in pre[a]:
            pre_of[f].append(a)
        for f in add[a]:
            achievers[f].append(a)
    n_pre = [len(p) for p in pre]
    inf = float("inf")

    def hmax(sources: list[int], cost: list[int]) -> tuple[list[float], list[int]]:
        """h^max of every fact from ``sources``, and each reached action's precondition choice
        (-1: not reached). The precondition that fires an action is popped last: its costliest."""
        value = [inf] * (n + 2)
        choice = [-1] * (m + 1)
        remaining = list(n_pre)
        heap = []
        for f in sources:
            value[f] = 0
            heap.append((0, f))
        while heap:
            c, f = heapq.heappop(heap)
            if c > value[f]:
                continue
            for a in pre_of[f]:
                remaining[a] -= 1
                if remaining[a] == 0:
                    choice[a] = f
                    v = c + cost[a]
                    for e in add[a]:
                        if v < value[e]:
                            value[e] = v
                            heapq.heappush(heap, (v, e))
        return value, choice

    def lower(cut: set[int], cost: list[int], value: list[float], choice: list[int]) -> None:
        """h^max again after the cut's costs went down (Fast Downward's incremental exploration):
        values only fall, from the cut's effects on; an action is looked at again only when its
        costliest precondition fell, and then takes its new costliest."""
        heap = []
        for a in cut:
            v = value[choice[a]] + cost[a]
            for e in add[a]:
                if v < value[e]:
                    value[e] = v
                    heap.append((v, e))
        heapq.heapify(heap)
        while heap:
            c, f = heapq.heappop(heap)
            if c > value[f]:
                continue
            for a in pre_of[f]:
                if choice[a] != f:
                    continue  # its costliest precondition is another, which did not fall
                best, top = f, c
                for p in pre[a]:  # ties as the full exploration breaks them: the later fact
                    if value[p] > top or (value[p] == top and p > best):
                        best, top = p, value[p]
                choice[a] = best
                v = top + cost[a]
                for e in add[a]:
                    if v < value[e]:
                        value[e] = v
                        heapq.heappush(heap, (v, e))

    def h(state: int) -> float | None:
        if task.is_goal(state):
            return 0
        cost = list(base)
        sources = [init, *bits(state)]
        value, choice = hmax(sources, cost)
        if value[goal] == inf:
            return None
        total = 0
        while value[goal] > 0:
            # the goal zone: facts from which the goal is reached over zero-cost edges
            zone = bytearray(n + 2)
            zone[goal] = 1
            stack = [goal]
            while stack:
                g = stack.pop()
                for a in achievers[g]:
                    p = choice[a]
                    if p >= 0 and cost[a] == 0 and not zone[p]:
                        zone[p] = 1
                        stack.append(p)
            # from the state, along the precondition choices up to the zone: what enters it is the cut
            reached = bytearray(n + 2)
            for f in sources:
                reached[f] = 1
            stack = list(sources)
            cut: set[int] = set()
            while stack:
                f = stack.pop()
                for a in pre_of[f]:
                    if choice[a] != f:
                        continue
                    for e in add[a]:
                        if zone[e]:
                            cut.add(a)
                        elif not reached[e]:
                            reached[e] = 1
                            stack.append(e)
            least = min(cost[a] for a in cut)
            total += least
            for a in cut:
                cost[a] -= least
            lower(cut, cost, value, choice)
        return float(total)

    return h


def make(name: str, task: Task) -> Heuristic:
    """The heuristic called ``name`` (one of NAMES) for ``task``."""
    makers = {"blind": make_blind, "hmax": make_hmax, "lmcut": make_lmcut, "hadd": make_hadd, "hff": make_hff}
    if name not in makers:
        raise ValueError(f"unknown heuristic {name!r}: expected one of {', '.join(NAMES)}")
    return makers[name](task)
