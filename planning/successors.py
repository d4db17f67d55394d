"""The successor generator: which ground actions apply in a state, without looking at them all.

Fast Downward's kind: a decision tree over the actions' preconditions. Each action's
precondition facts, sorted, are a path from the root; the action sits where its path ends.
A state walks down only the branches whose facts it holds: with the children's first facts
in one bit mask per node, ``mask & state`` picks them without a test per child. Chains of
nodes with one child and no action of their own are merged into one step that requires
all of their facts at once (one mask test). Negative preconditions are tested at the end.
A task of a few actions (the row abstraction's sub-tasks) is scanned: there, building the tree
costs more than it saves.
"""

from __future__ import annotations

from syrepoe.planning.grounding import Task


class _Node:
    __slots__ = ("children", "immediate", "mask", "negated")

    def __init__(self) -> None:
        self.immediate: list[int] = []  # actions whose positive preconditions end here
        self.negated: list[tuple[int, int]] = []  # (action, negative precondition mask) ending here
        self.children: dict[int, tuple[int, _Node]] = {}  # first fact's bit -> (the step's other facts, node)
        self.mask = 0  # the children's first facts


class _Trie:
    __slots__ = ("ends", "next")

    def __init__(self) -> None:
        self.ends: list[int] = []  # actions whose sorted precondition facts end here
        self.next: dict[int, _Trie] = {}  # the next precondition fact -> the sub-trie


SCAN_BELOW = 32  # actions: fewer are scanned


class SuccessorGenerator:
    """The applicable actions of ``task`` in a state (:meth:`applicable`), and the successors."""

    def __init__(self, task: Task) -> None:
        self.task = task
        self._scan = len(task.actions) < SCAN_BELOW
        if self._scan:
            return
        trie = _Trie()
        for i, a in enumerate(task.actions):
            node = trie
            for f in a.pre_facts:  # sorted: a shared prefix is one path
                node = node.next.setdefault(f, _Trie())
            node.ends.append(i)
        self._root = self._build(trie)

    def _build(self, trie: _Trie) -> _Node:
        node = _Node()
        for i in trie.ends:
            neg = self.task.actions[i].pre_neg
            if neg:
                node.negated.append((i, neg))
            else:
                node.immediate.append(i)
        for fact, sub in trie.next.items():
            rest = 0
            while not sub.ends and len(sub.next) == 1:  # a chain: one step that needs all its facts
                ((nxt, sub),) = sub.next.items()
                rest |= 1 << nxt
            bit = 1 << fact
            node.children[bit] = (rest, self._build(sub))
            node.mask |= bit
        return node

    def applicable(self, state: int) -> list[int]:
        """The indices of the actions that apply in ``state``, in no particular order."""
        if self._scan:
            return [i for i, a in enumerate(self.task.actions) if state & a.pre == a.pre and not state & a.pre_neg]
        out: list[int] = []
        stack = [self._root]
        while stack:
            node = stack.pop()
            if node.immediate:
                out.extend(node.immediate)
            for i, neg in node.negated:
                if not state & neg:
                    out.append(i)
            m = node.mask & state
            children = node.children
            while m:
                low = m & -m
                m ^= low
                rest, child = children[low]
                if state & rest == rest:
                    stack.append(child)
        return out

    def successors(self, state: int) -> list[tuple[int, int]]:
        """(action index, next state) for every applicable action, in action order (the searches'
        tie-breaking depends on the order: it is the one of a scan of every action)."""
        task = self.task
        actions = task.actions
        out = []
        order = self.applicable(state) if self._scan else sorted(self.applicable(state))
        if not task.simple:  # conditional effects or derived facts (ADL)
            return [(i, task.apply(state, i)) for i in order]
        for i in order:
            a = actions[i]
            out.append((i, (state & ~a.delete) | a.add))
        return out
