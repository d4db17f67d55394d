"""A general classical planner for the STRIPS fragment of PDDL, in Fast Downward's shape.

Translate (:mod:`syrepoe.planning.pddl` reads the files, :mod:`syrepoe.planning.grounding` grounds them,
:mod:`syrepoe.planning.decomposition` splits the task into independent sub-tasks), then search
(:mod:`syrepoe.planning.search` with the heuristics of :mod:`syrepoe.planning.heuristics`);
:mod:`syrepoe.planning.validate` checks a plan independently; :mod:`syrepoe.planning.cli` is ``syrepoe
plan`` with Fast Downward's exit codes (:mod:`syrepoe.planning.returncodes`).

It knows nothing of shelves: the row abstraction that syrepoe plans on lives in
``services/planner/``. Entry points: :func:`solve` (PDDL text in, a plan out) and
:func:`solve_task` (a ground task).
"""

from syrepoe.planning.solver import PlanResult, solve, solve_task

__all__ = ["PlanResult", "solve", "solve_task"]
