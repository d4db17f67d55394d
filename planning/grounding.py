"""Grounding: from a PDDL domain and problem to a ground task over bitmask states.

Parameters are bound by joining the action's static preconditions (predicates no
action changes) with the initial facts, the rest by type; relaxed reachability from
the initial state then drops actions that can never apply. A state is an int whose
bit i is fact i.

The ADL fragment is compiled as Fast Downward's translator does: quantifiers are expanded
over the (finite) objects of their types, static atoms and equalities evaluated, and what is
left of a condition brought to disjunctive normal form; a precondition's disjuncts become
actions of their own (of the same name), an effect condition's disjuncts effects of their own.
A condition whose normal form would be too large (over :data:`DNF_LIMIT` disjuncts) is
compiled to new derived predicates (``new-axiom@N``) instead. Conditional effects stay
conditional (:class:`CondEffect`) unless their condition is implied by the precondition, or
only says that the atom they delete is present (or that the atom they add is absent, where the
action cannot delete it too). Derived
predicates' rules become ground axioms, evaluated layer by layer (stratified) after every
action (:meth:`Task.derive`).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from operator import itemgetter
from typing import Any, Union

from syrepoe.planning.pddl import (
    Action,
    And,
    Atom,
    Domain,
    Formula,
    Literal,
    Problem,
    Quantified,
    assignments,
    costs_apply,
    either_parts,
    split_literals,
    strata,
)

Fact = tuple[str, ...]  # a ground atom: (predicate, arg, ...)
DNF_LIMIT = 16  # disjuncts: a condition with more becomes derived predicates


@dataclass(frozen=True)
class CondEffect:
    """A conditional effect of a ground action: if ``pos`` holds and nothing of ``neg`` does in the
    state the action applies in, ``add`` and ``delete`` (masks; the ``*_facts`` their bits)."""

    pos: int
    neg: int
    add: int
    delete: int
    pos_facts: tuple[int, ...]
    add_facts: tuple[int, ...]


@dataclass(frozen=True)
class RelaxedAction:
    """What the delete relaxation sees of an action, one of its conditional effects (its
    precondition and the effect's condition) or an axiom (cost 0; ``origin`` -1). ``origin``: the
    ground action's index."""

    pre_facts: tuple[int, ...]
    add_facts: tuple[int, ...]
    cost: int
    origin: int


@dataclass(frozen=True)
class GroundAction:
    name: str        # "(place row0 c0 c1)"
    cost: int
    pre: int         # facts that must hold
    pre_neg: int     # facts that must not hold
    add: int
    delete: int
    pre_facts: tuple[int, ...]
    add_facts: tuple[int, ...]
    pre_neg_facts: tuple[int, ...] = ()
    delete_facts: tuple[int, ...] = ()
    effects: tuple[CondEffect, ...] = ()  # conditional effects (ADL)


@dataclass
class Task:
    """A ground STRIPS task; ``goal_reachable`` is False when relaxed reachability rules the goal out."""

    facts: list[str]
    actions: list[GroundAction]
    init: int
    goal: int
    goal_neg: int
    uses_action_costs: bool
    goal_reachable: bool = True
    goal_facts: tuple[int, ...] = field(default=())
    # the ground axioms, layer by layer (stratified): (head's bit, body's positive facts, its negative ones)
    axioms: tuple[tuple[tuple[int, int, int], ...], ...] = ()
    derived: int = 0  # the derived facts: recomputed from the others in every state
    axiom_facts: tuple[tuple[int, tuple[int, ...]], ...] = ()  # (head, body's positive facts), for the relaxation

    def is_goal(self, state: int) -> bool:
        return state & self.goal == self.goal and not state & self.goal_neg

    def unit_cost(self) -> bool:
        return all(a.cost == 1 for a in self.actions)

    @functools.cached_property
    def conditional(self) -> bool:
        """Some action has a conditional effect."""
        return any(a.effects for a in self.actions)

    @functools.cached_property
    def simple(self) -> bool:
        """STRIPS: no conditional effects and no derived facts (a successor is one mask operation)."""
        return not self.axioms and not self.conditional

    def apply(self, state: int, ai: int) -> int:
        """The state after action ``ai`` in ``state``: its effects whose conditions hold there (the
        deletes first, then the adds), then the derived facts again."""
        a = self.actions[ai]
        add, delete = a.add, a.delete
        for e in a.effects:
            if state & e.pos == e.pos and not state & e.neg:
                add |= e.add
                delete |= e.delete
        nxt = (state & ~delete) | add
        return self.derive(nxt) if self.axioms else nxt

    def derive(self, state: int) -> int:
        """``state`` with its derived facts computed afresh from the others: each layer's axioms to a
        fixpoint, a layer's negated facts all of lower layers (the stratification)."""
        s = state & ~self.derived
        for layer in self.axioms:
            changed = True
            while changed:
                changed = False
                for head, pos, neg in layer:
                    if not s & head and s & pos == pos and not s & neg:
                        s |= head
                        changed = True
        return s

    @functools.cached_property
    def relaxed(self) -> list[RelaxedAction]:
        """The delete relaxation's actions: each action, each conditional effect (with its action's
        precondition) and each axiom (cost 0). Negative conditions are left out."""
        out = [RelaxedAction(a.pre_facts, a.add_facts, a.cost, i) for i, a in enumerate(self.actions)]
        for i, a in enumerate(self.actions):
            for e in a.effects:
                if e.add_facts:
                    out.append(RelaxedAction(tuple(sorted({*a.pre_facts, *e.pos_facts})), e.add_facts, a.cost, i))
        out.extend(RelaxedAction(body, (head,), 0, -1) for head, body in self.axiom_facts)
        return out


def _subtypes(domain: Domain) -> dict[str, set[str]]:
    """type -> the type and every type below it."""
    below: dict[str, set[str]] = {t: {t} for t in domain.types}
    for t in domain.types:
        seen = set()
        p = t
        while p not in seen:
            seen.add(p)
            below.setdefault(p, {p}).add(t)
            if p == "object":
                break
            p = domain.types.get(p, "object")
    return below


def ground(domain: Domain, problem: Problem) -> Task:
    """Grounds ``problem``; the result's actions are the relaxed-reachable ones. PddlError if the
    derived predicates are not stratified (one depends on its own negation)."""
    fluent = {a.predicate for act in domain.actions for a in (*act.add, *act.delete)}
    fluent |= {a.predicate for act in domain.actions for e in act.effects for a in (*e.add, *e.delete)}
    fluent |= domain.derived
    below = _subtypes(domain)
    objects_of: dict[str, list[str]] = {}

    def objects(t: str) -> list[str]:
        """The objects a variable of type ``t`` takes (of an (either t1 t2), those of each)."""
        if t not in objects_of:
            if t not in below:
                below[t] = set().union(*(below[part] for part in either_parts(t)))
            objects_of[t] = sorted(o for o, ot in problem.objects.items() if ot in below[t])
        return objects_of[t]

    for params in [act.parameters for act in domain.actions] + [ax.parameters for ax in domain.axioms]:
        for _, t in params:  # the bindings read objects_of and below directly
            objects(t)
    obj_type = problem.objects
    static: dict[str, set[tuple[str, ...]]] = {}
    index: dict[tuple[str, int, str], list[tuple[str, ...]]] = {}
    # in a fixed order: the index's row order becomes the ground actions' order, which the searches'
    # tie-breaking follows (a set's order changes with Python's string hashing, from run to run)
    for a in sorted(problem.init, key=lambda atom: (atom.predicate, atom.args)):
        if a.predicate not in fluent:
            static.setdefault(a.predicate, set()).add(a.args)
            for i, v in enumerate(a.args):
                index.setdefault((a.predicate, i, v), []).append(a.args)
    static_lists = {p: sorted(s) for p, s in static.items()}
    adl = _Adl(fluent, static, objects)

    def instances(act: Action, unit: bool) -> Iterator[tuple[dict[str, str], _Made, list[tuple[Fact, bool]]]]:
        """Each binding of ``act``'s parameters that its static literals allow, with its ground
        literals, once per disjunct of the rest of its condition (ADL)."""
        compiled = _Compiled(act, fluent, static, problem.values, unit=unit)
        for binding in _bindings(act, fluent, static_lists, index, objects_of, below, obj_type):
            made = compiled.instantiate(binding)
            if made is not None:
                for conj in [[]] if act.condition is None else adl.conjunctions(adl.ground(act.condition, binding)):
                    yield binding, made, conj

    candidates: list[_Candidate] = []
    costed = costs_apply(domain, problem)  # no metric: every action costs 1 (the plan's length counts)
    for act in domain.actions:
        plain = act.condition is None and not act.effects
        # one action per disjunct of the precondition's normal form, of the same name
        for binding, (name, cost, pre, pre_neg, add, delete), conj in instances(act, unit=not costed):
            if plain:
                candidates.append((name, cost, pre, pre_neg, add, delete, []))
                continue
            c_pre = sorted({*pre, *(f for f, pos in conj if pos)})
            c_neg = sorted({*pre_neg, *(f for f, pos in conj if not pos)})
            if set(c_pre) & set(c_neg):
                continue
            effects, more_add, more_delete = adl.effects(act, binding, c_pre, c_neg, delete)
            candidates.append((name, cost, c_pre, c_neg, add + more_add, delete + more_delete, effects))
    for ax in domain.axioms:  # each rule's ground axioms, bound as an action's parameters are
        literals, rest = split_literals(ax.body)
        rule = Action(f"derived {ax.head.predicate}", ax.parameters, literals, (), (), 0, condition=rest)
        for binding, (_, _, pre, pre_neg, _, _), conj in instances(rule, unit=True):
            fact = (ax.head.predicate, *(binding[v] for v in ax.head.args))
            adl.axioms.append((fact, sorted({*((f, True) for f in pre), *((f, False) for f in pre_neg), *conj})))

    # The goal: its literals, and (ADL) its other conditions as one conjunction or a new derived fact
    goal_ok = True
    goal_atoms: list[Fact] = []
    goal_neg_atoms: list[Fact] = []
    for lit in problem.goal:
        a = lit.atom
        fact = (a.predicate, *a.args)
        if a.predicate == "=":
            goal_ok &= (a.args[0] == a.args[1]) == lit.positive
        elif a.predicate not in fluent:
            goal_ok &= (a in problem.init) == lit.positive
        else:
            (goal_atoms if lit.positive else goal_neg_atoms).append(fact)
    if problem.goal_condition is not None:
        conjs = adl.conjunctions(adl.ground(problem.goal_condition, {}))
        if not conjs:
            goal_ok = False
        elif len(conjs) == 1:
            goal_atoms += [f for f, pos in conjs[0] if pos]
            goal_neg_atoms += [f for f, pos in conjs[0] if not pos]
        else:
            head: Fact = ("new-axiom@goal",)
            adl.axioms.extend((head, conj) for conj in conjs)
            goal_atoms.append(head)
    derived_predicates = domain.derived | {head[0] for head, _ in adl.axioms}
    level = strata(((head[0], f[0], pos) for head, body in adl.axioms for f, pos in body), derived_predicates)

    # relaxed reachability (counting positive fluent preconditions) over the actions, their
    # conditional effects (with the action's precondition) and the axioms
    init_fluents = {(a.predicate, *a.args) for a in problem.init if a.predicate in fluent}
    entries: list[tuple[list[Fact], list[Fact]]] = []
    first_effect: list[int] = []
    for c in candidates:
        entries.append((c[2], c[4]))
        first_effect.append(len(entries))
        entries.extend((c[2] + e[0], e[2]) for e in c[6])
    first_axiom = len(entries)
    entries.extend(([f for f, pos in body if pos], [head]) for head, body in adl.axioms)
    done, reached = _reachable(entries, init_fluents)

    ordered = sorted(reached)
    facts = [f"({' '.join(a)})" for a in ordered]
    bit = {a: i for i, a in enumerate(ordered)}

    def indices(atoms: list[Fact]) -> tuple[int, ...]:
        return tuple(sorted({bit[a] for a in atoms if a in bit}))

    def mask(atoms: list[Fact]) -> int:
        return to_mask(indices(atoms))

    actions = []
    for i, (name, cost, pre, pre_neg, add, delete, effects) in enumerate(candidates):
        if not done[first_effect[i] - 1]:  # its own entry, before its effects'
            continue
        pre_i, add_i, neg_i = indices(pre), indices(add), indices(pre_neg)
        del_i = tuple(f for f in indices(delete) if f not in add_i)  # add after delete: an atom both stays
        conditional = []
        for j, (c_pos, c_neg, e_add, e_del) in enumerate(effects):
            e_add_i, e_del_i = indices(e_add), indices(e_del)
            if done[first_effect[i] + j] and (e_add_i or e_del_i):
                pos_i = indices(c_pos)
                conditional.append(CondEffect(to_mask(pos_i), mask(c_neg), to_mask(e_add_i), to_mask(e_del_i), pos_i,
                                              e_add_i))
        actions.append(GroundAction(name=name, cost=cost, pre=to_mask(pre_i), pre_neg=to_mask(neg_i),
                                    add=to_mask(add_i), delete=to_mask(del_i), pre_facts=pre_i, add_facts=add_i,
                                    pre_neg_facts=neg_i, delete_facts=del_i, effects=tuple(conditional)))
    layers: dict[int, list[tuple[int, int, int]]] = {}
    axiom_facts: list[tuple[int, tuple[int, ...]]] = []
    for k, (head, body) in enumerate(adl.axioms):
        if done[first_axiom + k]:
            pos_i = indices([f for f, pos in body if pos])
            layers.setdefault(level[head[0]], []).append((1 << bit[head], to_mask(pos_i),
                                                          mask([f for f, pos in body if not pos])))
            axiom_facts.append((bit[head], pos_i))
    goal_ok &= all(f in reached for f in goal_atoms)
    goal = mask(goal_atoms)
    task = Task(facts=facts, actions=actions, init=mask(list(init_fluents)), goal=goal,
                goal_neg=mask(goal_neg_atoms), uses_action_costs=costed, goal_reachable=goal_ok,
                goal_facts=bits(goal), axioms=tuple(tuple(layers[k]) for k in sorted(layers)),
                derived=mask([f for f in ordered if f[0] in derived_predicates]), axiom_facts=tuple(axiom_facts))
    if task.axioms:
        task.init = task.derive(task.init)
    return task


# an action's ground parts before the ADL ones: (name, cost, precondition, negative precondition, add, delete)
_Made = tuple[str, int, list[Fact], list[Fact], list[Fact], list[Fact]]
# and with its conditional effects: (condition's facts, its negated facts, adds, deletes) each
_Candidate = tuple[str, int, list[Fact], list[Fact], list[Fact], list[Fact],
                   list[tuple[list[Fact], list[Fact], list[Fact], list[Fact]]]]


def _reachable(entries: list[tuple[list[Fact], list[Fact]]], init: set[Fact]) -> tuple[list[bool], set[Fact]]:
    """Which of ``entries`` (positive conditions, adds) the delete relaxation reaches from ``init``,
    and the facts it reaches."""
    reached = set(init)
    waiting: dict[Fact, list[int]] = {}
    missing = []
    queue = list(init)
    applicable = []
    for i, (pre, _) in enumerate(entries):
        need = [p for p in set(pre) if p not in reached]
        missing.append(len(need))
        for p in need:
            waiting.setdefault(p, []).append(i)
        if not need:
            applicable.append(i)
    done = [False] * len(entries)
    while applicable or queue:
        while applicable:
            i = applicable.pop()
            if done[i]:
                continue
            done[i] = True
            for fact in entries[i][1]:
                if fact not in reached:
                    reached.add(fact)
                    queue.append(fact)
        while queue and not applicable:
            f = queue.pop()
            for i in waiting.pop(f, ()):
                missing[i] -= 1
                if missing[i] == 0:
                    applicable.append(i)
    return done, reached


# a ground condition: True, False, ("lit", fact, positive), ("and", parts) or ("or", parts)
Ground = Union[bool, tuple[Any, ...]]  # noqa: UP007


class _Adl:
    """The ADL part of the grounding: conditions grounded and normalised, conditional effects, axioms."""

    def __init__(self, fluent: set[str], static: dict[str, set[tuple[str, ...]]],
                 objects: Callable[[str], list[str]]) -> None:
        self.fluent, self.static = fluent, static
        self.objects = objects
        self.axioms: list[tuple[Fact, list[tuple[Fact, bool]]]] = []  # (head, body's literals)
        self._named: dict[Ground, Fact] = {}  # a disjunction made a derived fact, by its ground form

    def ground(self, f: Formula, b: dict[str, str]) -> Ground:
        """``f`` under the binding ``b``: quantifiers expanded, static atoms and equalities decided
        (True or False where nothing is left), nested conjunctions and disjunctions flattened."""
        if isinstance(f, Literal):
            a = f.atom
            args = tuple(b.get(x, x) for x in a.args)
            if a.predicate == "=":
                return (args[0] == args[1]) == f.positive
            if a.predicate not in self.fluent:
                return (args in self.static.get(a.predicate, ())) == f.positive
            return ("lit", (a.predicate, *args), f.positive)
        if isinstance(f, Quantified):
            cases = assignments(f.variables, self.objects, b)
            return self._join(f.universal, (self.ground(f.body, qb) for qb in cases))
        return self._join(isinstance(f, And), (self.ground(x, b) for x in f.parts))

    @staticmethod
    def _join(conjunction: bool, parts: Iterator[Ground]) -> Ground:
        kind = "and" if conjunction else "or"
        out: list[Ground] = []
        for g in parts:
            if g is (not conjunction):  # False in a conjunction, True in a disjunction
                return not conjunction
            if g is conjunction:
                continue
            assert isinstance(g, tuple)
            if g[0] == kind:
                out.extend(g[1])
            else:
                out.append(g)
        return conjunction if not out else out[0] if len(out) == 1 else (kind, tuple(out))

    def conjunctions(self, g: Ground) -> list[list[tuple[Fact, bool]]]:
        """``g`` as a disjunction of conjunctions of literals (none: it never holds), or, past
        :data:`DNF_LIMIT` disjuncts, one conjunction over new derived facts."""
        d = self._dnf(g)
        if d is None:
            d = [self._as_literals(g)]
        out, seen = [], set()
        for conj in d:
            c = sorted(set(conj))
            held = set(c)
            if any((f, not pos) in held for f, pos in c):
                continue
            key = tuple(c)
            if key not in seen:
                seen.add(key)
                out.append(c)
        return out

    def _dnf(self, g: Ground) -> list[list[tuple[Fact, bool]]] | None:
        if g is True:
            return [[]]
        if g is False:
            return []
        assert isinstance(g, tuple)
        if g[0] == "lit":
            return [[(g[1], g[2])]]
        out: list[list[tuple[Fact, bool]]] = [] if g[0] == "or" else [[]]
        for part in g[1]:
            d = self._dnf(part)
            if d is None:
                return None
            out = out + d if g[0] == "or" else [x + y for x in out for y in d]
            if len(out) > DNF_LIMIT:
                return None
        return out

    def _as_literals(self, g: Ground) -> list[tuple[Fact, bool]]:
        """A conjunction of literals that holds where ``g`` does: each disjunction a new derived fact
        with one axiom per disjunct (Fast Downward's translator does the same)."""
        if g is True:
            return []
        assert isinstance(g, tuple)
        if g[0] == "lit":
            return [(g[1], g[2])]
        if g[0] == "and":
            return [lit for part in g[1] for lit in self._as_literals(part)]
        head = self._named.get(g)
        if head is None:
            head = self._named[g] = (f"new-axiom@{len(self._named)}",)
            self.axioms.extend((head, self._as_literals(part)) for part in g[1])
        return [(head, True)]

    def effects(self, act: Action, b: dict[str, str], pre: list[Fact], pre_neg: list[Fact],
                delete: list[Fact]) -> tuple[list[tuple[list[Fact], list[Fact], list[Fact], list[Fact]]], list[Fact],
                                             list[Fact]]:
        """The conditional effects of ``act`` under ``b`` with the precondition ``pre``/``pre_neg``
        (and its plain deletes ``delete``): (condition's facts, its negated facts, adds, deletes) per
        distinct condition, and the adds and deletes that need none. A condition's literal that the
        precondition implies is left out, an effect whose condition contradicts it dropped, a
        delete's condition that its atom hold left out (deleting an absent atom changes nothing), and
        so an add's that its atom not hold, unless a delete of the atom could happen at once (an add
        wins over a delete: a toggle would become an add)."""
        pre_s, neg_s = set(pre), set(pre_neg)
        literals: list[tuple[Fact, bool, set[Fact], set[Fact]]] = []
        for e in act.effects:
            for qb in assignments(e.variables, self.objects, b):
                cond = True if e.condition is None else self.ground(e.condition, qb)
                if cond is False:
                    continue
                changed = [((a.predicate, *(qb.get(x, x) for x in a.args)), True) for a in e.add] + \
                          [((a.predicate, *(qb.get(x, x) for x in a.args)), False) for a in e.delete]
                for conj in self.conjunctions(cond):
                    c_pos = {f for f, pos in conj if pos and f not in pre_s}
                    c_neg = {f for f, pos in conj if not pos and f not in neg_s}
                    if c_pos & neg_s or c_neg & pre_s:
                        continue  # it never happens
                    literals.extend((fact, is_add, set(c_pos), set(c_neg)) for fact, is_add in changed)
        deleted = set(delete) | {fact for fact, is_add, _, _ in literals if not is_add}
        by_condition: dict[tuple[tuple[Fact, ...], tuple[Fact, ...]], tuple[list[Fact], list[Fact]]] = {}
        adds: list[Fact] = []
        deletes: list[Fact] = []
        for fact, is_add, c_pos, c_neg in literals:
            if not is_add:
                c_pos.discard(fact)
            elif fact not in deleted:
                c_neg.discard(fact)
            if not c_pos and not c_neg:
                (adds if is_add else deletes).append(fact)
                continue
            entry = by_condition.setdefault((tuple(sorted(c_pos)), tuple(sorted(c_neg))), ([], []))
            entry[0 if is_add else 1].append(fact)
        return [(list(k[0]), list(k[1]), v[0], v[1]) for k, v in by_condition.items()], adds, deletes


def to_mask(indices: tuple[int, ...]) -> int:
    """The int with the bits ``indices`` set."""
    m = 0
    for i in indices:
        m |= 1 << i
    return m


def bits(m: int) -> tuple[int, ...]:
    """The indices of the set bits of ``m``, lowest first."""
    out = []
    while m:
        low = m & -m
        out.append(low.bit_length() - 1)
        m ^= low
    return tuple(out)


def _bindings(act: Action, fluent: set[str], static: dict[str, list[tuple[str, ...]]],
              index: dict[tuple[str, int, str], list[tuple[str, ...]]], objects_of: dict[str, list[str]],
              below: dict[str, set[str]], obj_type: dict[str, str]) -> Iterator[dict[str, str]]:
    """Every parameter binding that satisfies the positive static preconditions and the types."""
    ptype = dict(act.parameters)
    atoms = [lit.atom for lit in act.precondition
             if lit.positive and lit.atom.predicate not in fluent and lit.atom.predicate != "="]

    def fits(value: str, var: str) -> bool:
        return obj_type.get(value) in below[ptype[var]]

    def extend(binding: dict[str, str], remaining: list[Atom]) -> Iterator[dict[str, str]]:
        if not remaining:
            free = [v for v, _ in act.parameters if v not in binding]
            yield from _product(binding, free, [objects_of[ptype[v]] for v in free])
            return
        # the atom with the fewest candidate facts, given what is bound
        best, best_rows = None, None
        for a in remaining:
            rows = static.get(a.predicate, [])
            for i, arg in enumerate(a.args):
                v = binding.get(arg, arg if not arg.startswith("?") else None)
                if v is not None:
                    narrowed = index.get((a.predicate, i, v), [])
                    if len(narrowed) < len(rows):
                        rows = narrowed
            if best_rows is None or len(rows) < len(best_rows):
                best, best_rows = a, rows
        assert best is not None and best_rows is not None
        rest = [a for a in remaining if a is not best]
        for row in best_rows:
            b = dict(binding)
            ok = True
            for arg, v in zip(best.args, row, strict=True):
                if arg.startswith("?"):
                    bound = b.get(arg)
                    if bound is None:
                        if not fits(v, arg):
                            ok = False
                            break
                        b[arg] = v
                    elif bound != v:
                        ok = False
                        break
                elif arg != v:
                    ok = False
                    break
            if ok:
                yield from extend(b, rest)

    yield from extend({}, atoms)


def _product(binding: dict[str, str], free: list[str], domains: list[list[str]]) -> Iterator[dict[str, str]]:
    if not free:
        yield binding
        return
    v, rest = free[0], free[1:]
    for value in domains[0]:
        b = dict(binding)
        b[v] = value
        yield from _product(b, rest, domains[1:])


def _fact_maker(a: Atom) -> Callable[[dict[str, str]], Fact]:
    """A function from a binding to the ground atom of ``a`` (compiled once per schema atom)."""
    pred, args = a.predicate, a.args
    if not args:
        const = (pred,)
        return lambda b: const
    if all(x.startswith("?") for x in args):
        if len(args) == 1:
            (only,) = args
            return lambda b: (pred, b[only])
        get = itemgetter(*args)
        return lambda b: (pred, *get(b))
    return lambda b: (pred, *[b.get(x, x) for x in args])


class _Compiled:
    """An action schema with its atoms compiled to fact makers, sorted by kind."""

    def __init__(self, act: Action, fluent: set[str], static: dict[str, set[tuple[str, ...]]],
                 values: dict[tuple[str, ...], int], unit: bool = False) -> None:
        self.act = act
        self.unit = unit  # every action costs 1: its cost terms are not looked at (as Fast Downward)
        self.static = static
        self.values = values
        self.equalities = [(lit.atom.args[0], lit.atom.args[1], lit.positive) for lit in act.precondition
                           if lit.atom.predicate == "="]
        self.static_checks = [(_fact_maker(lit.atom), lit.positive) for lit in act.precondition
                              if lit.atom.predicate != "=" and lit.atom.predicate not in fluent]
        self.pre = [_fact_maker(lit.atom) for lit in act.precondition if lit.positive and lit.atom.predicate in fluent]
        self.pre_neg = [_fact_maker(lit.atom) for lit in act.precondition
                        if not lit.positive and lit.atom.predicate in fluent]
        self.add = [_fact_maker(a) for a in act.add]
        self.delete = [_fact_maker(a) for a in act.delete]
        self.params = [v for v, _ in act.parameters]

    def instantiate(self, b: dict[str, str]) -> _Made | None:
        """The ground action for binding ``b``, or None when a static or equality precondition fails."""
        for x, y, positive in self.equalities:
            if (b.get(x, x) == b.get(y, y)) != positive:
                return None
        for make, positive in self.static_checks:
            f = make(b)
            if (f[1:] in self.static.get(f[0], ())) != positive:
                return None
        cost = 1 if self.unit else self.act.cost if not self.act.cost_terms else self.act.cost_of(b, self.values)
        if cost is None:  # a cost term without a value: Fast Downward drops the action too
            return None
        name = f"({' '.join((self.act.name, *(b[v] for v in self.params)))})"
        return (name, cost, [m(b) for m in self.pre], [m(b) for m in self.pre_neg],
                [m(b) for m in self.add], [m(b) for m in self.delete])
