"""The planner service: the PDDL row abstraction and a best-first search planner."""
