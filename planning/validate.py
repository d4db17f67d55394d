"""A plan checker on the lifted PDDL (like VAL): replays a plan from the initial state.

It works on the parsed domain and problem, not on the grounding, so it checks the
planner's plans independently of the planner's own grounding (and of its compilation of
the ADL fragment: conditions are evaluated as written, quantifiers over the problem's objects,
conditional effects in the state the action applies in, derived predicates by their rules to
a fixpoint, layer by layer), and checks other planners' plans too.
"""

from __future__ import annotations

from dataclasses import dataclass

from syrepoe.planning.pddl import (
    And,
    Atom,
    Axiom,
    Domain,
    Formula,
    Literal,
    Problem,
    Quantified,
    assignments,
    costs_apply,
    literals_of,
    strata,
)


@dataclass
class Validation:
    valid: bool
    cost: int
    message: str


class _World:
    """The problem's objects and the domain's rules: what a condition and a derived predicate need."""

    def __init__(self, domain: Domain, problem: Problem) -> None:
        self.domain, self.problem = domain, problem
        self._of_type: dict[str, list[str]] = {}
        self.layers = _layers(domain.axioms)

    def objects(self, t: str) -> list[str]:
        if t not in self._of_type:
            self._of_type[t] = sorted(o for o, ot in self.problem.objects.items() if self.domain.fits(ot, t))
        return self._of_type[t]

    def holds(self, f: Formula, state: set[Atom], b: dict[str, str]) -> bool:
        if isinstance(f, Literal):
            a = Atom(f.atom.predicate, tuple(b.get(x, x) for x in f.atom.args))
            return ((a.args[0] == a.args[1]) if a.predicate == "=" else a in state) == f.positive
        if isinstance(f, Quantified):
            test = all if f.universal else any
            return test(self.holds(f.body, state, qb) for qb in assignments(f.variables, self.objects, b))
        if isinstance(f, And):
            return all(self.holds(x, state, b) for x in f.parts)
        return any(self.holds(x, state, b) for x in f.parts)

    def derive(self, basic: set[Atom]) -> set[Atom]:
        """``basic`` with every derived atom that its rules give, lowest layer first."""
        state = set(basic)
        for layer in self.layers:
            changed = True
            while changed:
                changed = False
                for ax in layer:
                    for b in assignments(ax.parameters, self.objects):
                        head = Atom(ax.head.predicate, tuple(b[x] for x in ax.head.args))
                        if head not in state and self.holds(ax.body, state, b):
                            state.add(head)
                            changed = True
        return state


def _layers(axioms: list[Axiom]) -> list[list[Axiom]]:
    """The rules by layer (:func:`~syrepoe.planning.pddl.strata`), lowest first."""
    level = strata(((ax.head.predicate, lit.atom.predicate, lit.positive) for ax in axioms
                    for lit in literals_of(ax.body)), {ax.head.predicate for ax in axioms})
    return [[ax for ax in axioms if level[ax.head.predicate] == k] for k in sorted(set(level.values()))]


def validate(domain: Domain, problem: Problem, plan: list[str]) -> Validation:
    """Applies each ``(action arg ...)`` line in order; the goal must hold at the end. The cost is
    the actions' costs with the problem's metric, else the plan's length (:func:`costs_apply`)."""
    actions = {a.name: a for a in domain.actions}
    costed = costs_apply(domain, problem)
    world = _World(domain, problem)
    basic = set(problem.init)
    state = world.derive(basic)
    cost = 0
    for step, line in enumerate(plan, start=1):
        words = line.strip().strip("()").lower().split()
        if not words or words[0] not in actions:
            return Validation(False, cost, f"step {step}: unknown action {line!r}")
        act = actions[words[0]]
        if len(words) - 1 != len(act.parameters):
            return Validation(False, cost, f"step {step}: {act.name} takes {len(act.parameters)} arguments")
        binding = {}
        for (var, typ), value in zip(act.parameters, words[1:], strict=True):
            if value not in problem.objects:
                return Validation(False, cost, f"step {step}: unknown object {value!r}")
            if not domain.fits(problem.objects[value], typ):
                return Validation(False, cost, f"step {step}: {value} is not of type {typ}")
            binding[var] = value

        def g(a: Atom, b: dict[str, str]) -> Atom:
            return Atom(a.predicate, tuple(b.get(x, x) for x in a.args))

        for lit in act.precondition:
            if not world.holds(lit, state, binding):
                return Validation(False, cost, f"step {step}: {line.strip()}: precondition "
                                               f"{'' if lit.positive else 'not '}{g(lit.atom, binding)} does not hold")
        if act.condition is not None and not world.holds(act.condition, state, binding):
            return Validation(False, cost, f"step {step}: {line.strip()}: its precondition does not hold")
        step_cost = act.cost_of(binding, problem.values) if costed else 1
        if step_cost is None:
            return Validation(False, cost, f"step {step}: {line.strip()}: its cost term has no value in the problem")
        deleted = {g(a, binding) for a in act.delete}
        added = {g(a, binding) for a in act.add}
        for e in act.effects:  # each in the state before the action
            for b in assignments(e.variables, world.objects, binding):
                if e.condition is None or world.holds(e.condition, state, b):
                    deleted |= {g(a, b) for a in e.delete}
                    added |= {g(a, b) for a in e.add}
        basic = (basic - deleted) | added
        state = world.derive(basic) if domain.axioms else basic
        cost += step_cost
    for lit in problem.goal:
        if not world.holds(lit, state, {}):
            return Validation(False, cost, f"goal {'' if lit.positive else 'not '}{lit.atom} does not hold at the end")
    if problem.goal_condition is not None and not world.holds(problem.goal_condition, state, {}):
        return Validation(False, cost, "the goal does not hold at the end")
    return Validation(True, cost, "plan valid")
