"""The planner: PDDL text in, a plan out (parse, ground, decompose, search)."""

from __future__ import annotations

import time
from dataclasses import dataclass

from syrepoe.planning.decomposition import decompose
from syrepoe.planning.grounding import Task, ground
from syrepoe.planning.pddl import parse_domain, parse_problem
from syrepoe.planning.search import SearchResult, search

DEFAULT_SEARCH = "astar"
DEFAULT_HEURISTIC = "lmcut"  # admissible: the default search proves its plan optimal
# The row abstraction's sub-tasks are tiny: there h^max costs less than LM-cut, for the same plans
ROWS_HEURISTIC = "hmax"


@dataclass
class PlanResult:
    """A plan (ground action names, lower case, in parentheses) or None, and what the search found out."""

    plan: list[str] | None
    cost: int
    optimal: bool
    unsolvable: bool
    general_cost: bool  # the domain uses action costs (Fast Downward's "general cost")
    components: int
    expanded: int
    generated: int
    evaluated: int
    seconds: float
    heuristic: str = ""  # the one the search used

    def sas_plan(self) -> str:
        """The plan as Fast Downward writes ``sas_plan``."""
        assert self.plan is not None
        kind = "general cost" if self.general_cost else "unit cost"
        return "".join(f"{a}\n" for a in self.plan) + f"; cost = {self.cost} ({kind})\n"


def solve_task(task: Task, algorithm: str = DEFAULT_SEARCH, heuristic: str = DEFAULT_HEURISTIC,
               decomposed: bool = True, deadline: float | None = None) -> PlanResult:
    """Searches a ground task, one independent sub-task at a time unless ``decomposed`` is False."""
    start = time.perf_counter()
    stats = PlanResult(plan=None, cost=0, optimal=False, unsolvable=False, general_cost=task.uses_action_costs,
                       components=0, expanded=0, generated=0, evaluated=0, seconds=0.0, heuristic=heuristic)
    if not task.goal_reachable:  # a goal fact no action can reach
        stats.unsolvable = True
        stats.seconds = time.perf_counter() - start
        return stats
    parts = [sub for sub, _ in decompose(task)] if decomposed else [task]
    stats.components = len(parts)
    plan: list[str] = []
    optimal = True
    for sub in parts:
        r: SearchResult = search(sub, algorithm, heuristic, deadline)
        stats.expanded += r.expanded
        stats.generated += r.generated
        stats.evaluated += r.evaluated
        if r.plan is None:
            stats.unsolvable = r.unsolvable
            stats.seconds = time.perf_counter() - start
            return stats
        plan.extend(sub.actions[i].name for i in r.plan)
        stats.cost += int(r.cost)
        optimal &= r.optimal
    stats.plan, stats.optimal = plan, optimal
    stats.seconds = time.perf_counter() - start
    return stats


def solve(domain_text: str, problem_text: str, algorithm: str = DEFAULT_SEARCH, heuristic: str = DEFAULT_HEURISTIC,
          decomposed: bool = True, time_limit: float | None = None, domain_source: str = "domain.pddl",
          problem_source: str = "problem.pddl") -> PlanResult:
    """Parses, grounds and solves; raises PddlError / UnsupportedFeature / SearchTimeout."""
    deadline = time.monotonic() + time_limit if time_limit is not None else None
    domain = parse_domain(domain_text, domain_source)
    problem = parse_problem(problem_text, domain, problem_source)
    return solve_task(ground(domain, problem), algorithm, heuristic, decomposed, deadline)
