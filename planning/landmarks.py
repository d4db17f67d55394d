"""Fact landmarks and the landmark-count heuristic of LAMA's kind, and h^FF with preferred operators.

Landmarks (Zhu and Givan's propagation on the delete relaxation): a fact's landmarks are the
fact itself and what every one of its achievers needs, LM(f) = {f} | AND over the reachable
achievers a of f of (OR over a's preconditions p of LM(p)), from the initial state's facts
(LM(f) = {f}) to a fixpoint; the task's landmarks are those of its goal facts. Sets are bit
masks. The landmark count of a state (:class:`LandmarkCount`) is path-dependent: the landmarks
not yet reached on the way there, plus the goal landmarks reached and lost again.
"""

from __future__ import annotations

from dataclasses import dataclass

from syrepoe.planning.grounding import Task, bits
from syrepoe.planning.heuristics import Relaxed


def landmarks(task: Task) -> int:
    """The fact landmarks of ``task`` as a mask (the goal facts among them); 0 if the goal is not
    relaxed-reachable."""
    n = len(task.facts)
    everything = (1 << n) - 1
    lm = [everything] * n  # not reached yet: every fact (the top of the lattice)
    reached = [False] * n
    for f in bits(task.init):
        lm[f], reached[f] = 1 << f, True
    pre_of: list[list[int]] = [[] for _ in range(n)]
    relaxed = task.relaxed  # an action's conditional effects and the axioms are achievers too
    for i, a in enumerate(relaxed):
        for p in a.pre_facts:
            pre_of[p].append(i)
    waiting = list(range(len(relaxed)))
    queued = [True] * len(relaxed)
    while waiting:
        i = waiting.pop()
        queued[i] = False
        a = relaxed[i]
        if not all(reached[p] for p in a.pre_facts):
            continue
        need = 0
        for p in a.pre_facts:
            need |= lm[p]
        for e in a.add_facts:
            new = lm[e] & (need | 1 << e) if reached[e] else need | 1 << e
            if new != lm[e] or not reached[e]:
                lm[e], reached[e] = new, True
                for j in pre_of[e]:
                    if not queued[j]:
                        queued[j] = True
                        waiting.append(j)
    out = 0
    for g in task.goal_facts:
        if not reached[g]:
            return 0
        out |= lm[g]
    return out


class LandmarkCount:
    """LAMA's landmark count (unit costs): ``value(state, accepted)`` is the number of landmarks
    not in ``accepted`` plus the goal landmarks in it that ``state`` lacks; ``accept`` gives a
    child's accepted set from its parent's."""

    def __init__(self, task: Task) -> None:
        self.task = task
        self.mask = landmarks(task)
        self.goal = task.goal & self.mask

    def accept(self, state: int, parent_accepted: int) -> int:
        """The landmarks reached on the way to ``state``: its parent's and the ones it holds."""
        return parent_accepted | (state & self.mask)

    def value(self, state: int, accepted: int) -> int:
        """Landmarks still to reach, and goals reached and lost again."""
        return (self.mask & ~accepted).bit_count() + (self.goal & accepted & ~state).bit_count()


@dataclass
class Evaluation:
    """h^FF of a state and its preferred operators (the relaxed plan's actions that apply there)."""

    value: float | None
    preferred: frozenset[int]


class PreferredFF:
    """h^FF with unit costs (LAMA's ``adapt_costs(one)``) and its preferred operators."""

    def __init__(self, task: Task) -> None:
        self.task = task
        self._relaxed = Relaxed(task, unit=True)

    def __call__(self, state: int) -> Evaluation:
        task = self.task
        if task.is_goal(state):
            return Evaluation(0.0, frozenset())
        relaxed_plan = self._relaxed.relaxed_plan(state)
        if relaxed_plan is None:
            return Evaluation(None, frozenset())
        used = self._relaxed.origins(relaxed_plan)
        actions = task.actions
        preferred = frozenset(ai for ai in used if state & actions[ai].pre == actions[ai].pre
                              and not state & actions[ai].pre_neg)
        return Evaluation(float(len(used)), preferred)
