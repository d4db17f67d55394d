"""Splitting a ground task into independent sub-tasks.

Two facts interact when some action mentions both (in a precondition or an
effect). Each connected component of that relation, with its actions and its part
of the goal, is a task of its own: no action of one touches a fact of another, so
the plans can be found separately and concatenated, and the sum of optimal costs is
the optimal cost. Components without goal facts are dropped (nothing there is
needed). On the row abstraction every row is a component, which turns a search
exponential in the rows into one search per row.
"""

from __future__ import annotations

from syrepoe.planning.grounding import GroundAction, Task, bits, to_mask


def _find(parent: list[int], x: int) -> int:
    while parent[x] != x:
        parent[x] = parent[parent[x]]
        x = parent[x]
    return x


def decompose(task: Task) -> list[tuple[Task, list[int]]]:
    """The independent sub-tasks, each with the indices of its actions in ``task`` (the task itself
    if it has conditional effects or derived facts: an axiom ties what its body mentions)."""
    if not task.simple:
        return [(task, list(range(len(task.actions))))]
    n = len(task.facts)
    parent = list(range(n))
    for a in task.actions:
        fs = (*a.pre_facts, *a.pre_neg_facts, *a.add_facts, *a.delete_facts)
        for f in fs[1:]:
            ra, rb = _find(parent, fs[0]), _find(parent, f)
            if ra != rb:
                parent[rb] = ra
    goal_roots = {_find(parent, f) for f in bits(task.goal | task.goal_neg)}
    members: dict[int, list[int]] = {}
    for f in range(n):
        r = _find(parent, f)
        if r in goal_roots:
            members.setdefault(r, []).append(f)
    by_root: dict[int, list[int]] = {r: [] for r in members}
    for i, a in enumerate(task.actions):
        mentioned = a.pre | a.pre_neg | a.add | a.delete
        if mentioned:
            r = _find(parent, (mentioned & -mentioned).bit_length() - 1)
            if r in by_root:
                by_root[r].append(i)
    out = []
    for r in sorted(members, key=lambda r: members[r][0]):
        facts = members[r]
        remap = {old: new for new, old in enumerate(facts)}

        def m(mask: int, remap: dict[int, int] = remap) -> int:
            return to_mask(tuple(remap[b] for b in bits(mask) if b in remap))

        actions = []
        for i in by_root[r]:
            a = task.actions[i]
            # every fact of the action is in this component, by construction
            pre, add = tuple(remap[f] for f in a.pre_facts), tuple(remap[f] for f in a.add_facts)
            neg, dele = tuple(remap[f] for f in a.pre_neg_facts), tuple(remap[f] for f in a.delete_facts)
            actions.append(GroundAction(a.name, a.cost, to_mask(pre), to_mask(neg), to_mask(add), to_mask(dele),
                                        pre, add, neg, dele))
        goal = m(task.goal)
        sub = Task(facts=[task.facts[f] for f in facts], actions=actions, init=m(task.init), goal=goal,
                   goal_neg=m(task.goal_neg), uses_action_costs=task.uses_action_costs,
                   goal_reachable=task.goal_reachable, goal_facts=bits(goal))
        out.append((sub, by_root[r]))
    return out
