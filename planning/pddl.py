"""A reader for PDDL domains and problems: STRIPS and the ADL fragment.

Supported requirements: :strips, :typing (with ``(either t1 t2 ...)`` types of variables),
:negative-preconditions, :equality, :action-costs as the planning competitions use it
(``(increase (total-cost) N)`` with a whole number N or a term of a static function, such as
``(road-length ?l1 ?l2)``, whose values the problem's :init gives), and the ADL fragment:
:disjunctive-preconditions (``or``, ``imply``), :existential-preconditions and
:universal-preconditions (``exists``, ``forall``; :quantified-preconditions both), in
preconditions, goals and derived predicates' bodies; :conditional-effects (``when`` and
``forall`` effects); :derived-predicates (``(:derived (p ?x) FORMULA)``, stratified); :adl all
of these but derived predicates. Formulas are kept in negation normal form (a ``not`` only on an
atom). Anything else is refused by name. Syntax errors carry the line and column of the
offending token.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import Union

SUPPORTED_REQUIREMENTS = frozenset({
    ":strips", ":typing", ":negative-preconditions", ":equality", ":action-costs",
    ":disjunctive-preconditions", ":existential-preconditions", ":universal-preconditions",
    ":quantified-preconditions", ":conditional-effects", ":adl", ":derived-predicates",
})
KNOWN_UNSUPPORTED = frozenset({
    ":numeric-fluents", ":fluents", ":object-fluents", ":durative-actions", ":duration-inequalities",
    ":continuous-effects", ":timed-initial-literals", ":preferences", ":constraints",
})


class PddlError(ValueError):
    """A PDDL text that cannot be read: the message starts with ``FILE:LINE:COL``."""


class UnsupportedFeature(PddlError):
    """Valid PDDL that this planner does not handle (a requirement or a construct)."""


class Token:
    """A name, variable or number of the text, lower-cased, with where it stands."""

    __slots__ = ("pos", "source_text", "text")

    def __init__(self, text: str, pos: int, source_text: str) -> None:
        self.text, self.pos, self.source_text = text, pos, source_text

    # Line and column are worked out only when an error message needs them.
    @property
    def line(self) -> int:
        return self.source_text.count("\n", 0, self.pos) + 1

    @property
    def col(self) -> int:
        return self.pos - (self.source_text.rfind("\n", 0, self.pos) + 1) + 1

    def __repr__(self) -> str:
        return f"Token({self.text!r}, {self.line}:{self.col})"


SExpr = Union[Token, list["SExpr"]]  # noqa: UP007 (a recursive alias needs Union)
_TOKEN = re.compile(r"(\()|(\))|([^\s();]+)|;[^\n]*|\s+")


def _where(source: str, tok: Token | None) -> str:
    return f"{source}:{tok.line}:{tok.col}" if tok else source


def parse_sexpr(text: str, source: str = "<pddl>") -> SExpr:
    """Parses one parenthesised expression; names are lower-cased (PDDL is case-insensitive)."""
    stack: list[tuple[list[SExpr], Token]] = []
    result: SExpr | None = None
    lowered = text.lower()
    for m in _TOKEN.finditer(lowered):
        opening, closing, word = m.groups()
        if opening:
            stack.append(([], Token("(", m.start(), text)))
        elif closing:
            if not stack:
                raise PddlError(f"{_where(source, Token(')', m.start(), text))}: unexpected ')'")
            done, _ = stack.pop()
            if stack:
                stack[-1][0].append(done)
            elif result is None:
                result = done
            else:
                raise PddlError(f"{_where(source, Token(')', m.start(), text))}: text after the end of the definition")
        elif word:
            tok = Token(word, m.start(), text)
            if not stack:
                raise PddlError(f"{_where(source, tok)}: expected '(' but found {word!r}")
            stack[-1][0].append(tok)
    if stack:
        raise PddlError(f"{_where(source, stack[-1][1])}: this '(' is never closed")
    if result is None:
        raise PddlError(f"{source}:1:1: empty file: expected (define ...)")
    return result


# --- the abstract syntax ---------------------------------------------------------------

@dataclass(frozen=True)
class Atom:
    predicate: str
    args: tuple[str, ...]  # variables start with '?'

    def __str__(self) -> str:
        return f"({' '.join((self.predicate, *self.args))})"


@dataclass(frozen=True)
class Literal:
    atom: Atom
    positive: bool = True


Variables = tuple[tuple[str, str], ...]  # (variable, type); a type may be "(either t1 t2)"


@dataclass(frozen=True)
class And:
    parts: tuple[Formula, ...]


@dataclass(frozen=True)
class Or:
    parts: tuple[Formula, ...]


@dataclass(frozen=True)
class Quantified:
    """``(forall VARS BODY)`` (``universal``) or ``(exists VARS BODY)``."""

    universal: bool
    variables: Variables
    body: Formula


Formula = Union[Literal, And, Or, Quantified]  # noqa: UP007 (a recursive alias needs Union)


@dataclass(frozen=True)
class Effect:
    """A conditional or universal effect: for every binding of ``variables`` (a ``forall``) in which
    ``condition`` holds before the action (None: always), ``add`` and ``delete``."""

    variables: Variables
    condition: Formula | None
    add: tuple[Atom, ...]
    delete: tuple[Atom, ...]


@dataclass(frozen=True)
class Axiom:
    """A derived predicate's rule: ``head`` (over ``parameters``) holds in a state where ``body`` does."""

    head: Atom
    parameters: Variables
    body: Formula


@dataclass(frozen=True)
class Action:
    name: str
    parameters: Variables
    precondition: tuple[Literal, ...]  # the precondition's literals (all of it, in STRIPS) ...
    add: tuple[Atom, ...]
    delete: tuple[Atom, ...]
    cost: int  # the constant part of the cost
    cost_terms: tuple[Atom, ...] = ()  # static function terms added to it, e.g. (road-length ?l1 ?l2)
    condition: Formula | None = None  # ... and its other conjuncts (or, exists, forall), ADL
    effects: tuple[Effect, ...] = ()  # conditional and universal effects, ADL

    def cost_of(self, binding: dict[str, str], values: dict[tuple[str, ...], int]) -> int | None:
        """The ground cost for ``binding``; None if a function term has no value (FD: not applicable)."""
        total = self.cost
        for t in self.cost_terms:
            v = values.get((t.predicate, *(binding.get(x, x) for x in t.args)))
            if v is None:
                return None
            total += v
        return total


def either_parts(t: str) -> tuple[str, ...]:
    """The types of ``(either t1 t2 ...)``, or (t,) for a plain type."""
    return tuple(t[len("(either "):-1].split()) if t.startswith("(either ") else (t,)


@dataclass
class Domain:
    name: str
    requirements: frozenset[str]
    types: dict[str, str]  # type -> parent type ('object' is the root)
    constants: dict[str, str]
    predicates: dict[str, tuple[str, ...]]  # name -> parameter types
    actions: list[Action]
    uses_action_costs: bool = False
    functions: dict[str, tuple[str, ...]] = field(default_factory=dict)  # static functions (costs): name -> types
    axioms: list[Axiom] = field(default_factory=list)  # the derived predicates' rules

    @property
    def derived(self) -> frozenset[str]:
        """The derived predicates (those with an axiom)."""
        return frozenset(a.head.predicate for a in self.axioms)

    def is_type(self, t: str) -> bool:
        """A declared type, or an (either ...) of declared types."""
        return all(part in self.types for part in either_parts(t))

    def fits(self, object_type: str, t: str) -> bool:
        """An object of ``object_type`` may bind a variable of type ``t``."""
        for want in either_parts(t):
            seen, u = set(), object_type
            while u not in seen:
                if u == want:
                    return True
                seen.add(u)
                u = self.types.get(u, "object")
            if want == "object":
                return True
        return False


@dataclass
class Problem:
    name: str
    domain_name: str
    objects: dict[str, str]
    init: set[Atom]
    goal: tuple[Literal, ...]  # the goal's literals ...
    metric: bool = False
    unsupported_init: list[str] = field(default_factory=list)
    values: dict[tuple[str, ...], int] = field(default_factory=dict)  # (function, arg, ...) -> its value
    goal_condition: Formula | None = None  # ... and its other conjuncts (or, exists, forall), ADL


def costs_apply(domain: Domain, problem: Problem) -> bool:
    """Whether a plan's quality is its actions' costs: the domain has action costs and the problem
    asks for them, ``(:metric minimize (total-cost))``. Without a metric a plan's quality is its
    length (PDDL 2.1: "a planner is free to ignore this field and make the assumption that plans
    with fewest steps will be considered good plans"; Fast Downward gives every action cost 1 then)."""
    return domain.uses_action_costs and problem.metric


# --- interpretation ---------------------------------------------------------------------------

class _Reader:
    def __init__(self, source: str) -> None:
        self.source = source

    def err(self, node: SExpr | None, message: str, kind: type[PddlError] = PddlError) -> PddlError:
        return kind(f"{_where(self.source, _first_token(node))}: {message}")

    def name(self, node: SExpr, what: str) -> str:
        if not isinstance(node, Token) or node.text.startswith(("?", ":")):
            raise self.err(node, f"expected {what}")
        return node.text

    def lst(self, node: SExpr, what: str) -> list[SExpr]:
        if not isinstance(node, list):
            raise self.err(node, f"expected {what} in parentheses")
        return node

    def head(self, node: list[SExpr]) -> str:
        return node[0].text if node and isinstance(node[0], Token) else ""

    def typed_list(self, items: list[SExpr], variables: bool) -> list[tuple[str, str]]:
        """``a b - t c`` -> [(a, t), (b, t), (c, object)]."""
        out: list[tuple[str, str]] = []
        pending: list[str] = []
        i = 0
        while i < len(items):
            it = items[i]
            if isinstance(it, Token) and it.text == "-":
                if i + 1 >= len(items):
                    raise self.err(it, "'-' must be followed by a type")
                t = items[i + 1]
                if isinstance(t, list):
                    if self.head(t) != "either" or len(t) < 2 or not all(isinstance(x, Token) for x in t[1:]):
                        raise self.err(t, "expected a type name or (either TYPE ...)")
                    name = "(either " + " ".join(x.text for x in t[1:] if isinstance(x, Token)) + ")"
                else:
                    name = t.text
                out.extend((p, name) for p in pending)
                pending = []
                i += 2
                continue
            if not isinstance(it, Token):
                raise self.err(it, "expected a name")
            if variables != it.text.startswith("?"):
                raise self.err(it, "expected a variable (?x)" if variables else f"expected a name, got {it.text!r}")
            pending.append(it.text)
            i += 1
        out.extend((p, "object") for p in pending)
        return out

    def atom(self, node: SExpr, what: str = "an atom") -> Atom:
        lst = self.lst(node, what)
        if not lst:
            raise self.err(node, f"expected {what}, got ()")
        pred = self.name(lst[0], "a predicate name")
        args = []
        for a in lst[1:]:
            if not isinstance(a, Token):
                raise self.err(a, "expected a term (a name or ?variable)")
            args.append(a.text)
        return Atom(pred, tuple(args))

    def quantified(self, node: SExpr, is_type: Callable[[str], bool]) -> Variables:
        """A ``forall``'s or ``exists``'s variables, ``(?x ?y - TYPE ...)``, each of a declared type."""
        variables = tuple(self.typed_list(self.lst(node, "a variable list"), variables=True))
        for v, t in variables:
            if not is_type(t):
                raise self.err(node, f"{v}: unknown type {t!r}")
        return variables

    def formula(self, node: SExpr, scope: dict[str, str], check: Callable[[SExpr, Atom, dict[str, str]], None],
                is_type: Callable[[str], bool], negated: bool = False) -> Formula:
        """A condition in negation normal form: ``and``, ``or``, ``not``, ``imply``, ``forall``,
        ``exists``, atoms and ``(= a b)``; ``scope``: the variables it may use (variable -> type);
        ``check``: raises for an atom that is not declared or uses what it may not."""
        lst = self.lst(node, "a condition")
        if not lst:
            return And(())  # the empty conjunction: true
        h = self.head(lst)
        if h in ("and", "or"):
            parts = tuple(self.formula(x, scope, check, is_type, negated) for x in lst[1:])
            return And(parts) if (h == "and") != negated else Or(parts)
        if h == "not":
            if len(lst) != 2:
                raise self.err(node, "(not ...) takes one condition")
            return self.formula(lst[1], scope, check, is_type, not negated)
        if h == "imply":
            if len(lst) != 3:
                raise self.err(node, "(imply A B) takes two conditions")
            a = self.formula(lst[1], scope, check, is_type, not negated)
            b = self.formula(lst[2], scope, check, is_type, negated)
            return And((a, b)) if negated else Or((a, b))
        if h in ("forall", "exists"):
            if len(lst) != 3:
                raise self.err(node, f"expected ({h} (VARIABLE - TYPE ...) CONDITION)")
            variables = self.quantified(lst[1], is_type)
            body = self.formula(lst[2], {**scope, **dict(variables)}, check, is_type, negated)
            return Quantified((h == "forall") != negated, variables, body)
        if h == "when":
            raise self.err(node, "(when ...) is an effect, not a condition")
        lit = self.literal(node)
        check(node, lit.atom, scope)
        return lit if not negated else Literal(lit.atom, not lit.positive)

    def literal(self, node: SExpr) -> Literal:
        lst = self.lst(node, "a literal")
        h = self.head(lst)
        if h == "not":
            if len(lst) != 2:
                raise self.err(node, "(not ...) takes one atom")
            return Literal(self.atom(lst[1]), positive=False)
        if h in ("<", ">", "<=", ">=", "increase", "decrease", "assign"):
            raise self.err(node, f"numeric expression ({h} ...) is not supported", UnsupportedFeature)
        return Literal(self.atom(node))


def _first_token(node: SExpr | None) -> Token | None:
    while isinstance(node, list):
        if not node:
            return None
        node = node[0]
    return node


def strata(dependencies: Iterable[tuple[str, str, bool]], derived: Iterable[str]) -> dict[str, int]:
    """Each derived predicate's layer, from its rules' ``dependencies`` (head, a predicate of the
    body, whether it appears positive): at least the layer of what it depends on, above that of
    what it negates. PddlError if there is none (a predicate depends on its own negation)."""
    level = dict.fromkeys(derived, 0)
    edges = {(head, p, positive) for head, p, positive in dependencies if p in level}
    for _ in range(len(level) + 1):
        changed = False
        for head, p, positive in edges:
            if level[p] + (0 if positive else 1) > level[head]:
                level[head] = level[p] + (0 if positive else 1)
                changed = True
        if not changed:
            return level
    worst = max(level, key=lambda q: level[q])
    raise PddlError(f"the derived predicates are not stratified: {worst} depends on its own negation")


def assignments(variables: Variables, objects: Callable[[str], list[str]],
                base: dict[str, str] | None = None) -> Iterator[dict[str, str]]:
    """``base`` (a binding) extended with every assignment of ``variables``, each to one of its type's
    ``objects(type)``: a quantifier's or a ``forall`` effect's cases."""
    names = [v for v, _ in variables]
    for combo in itertools.product(*(objects(t) for _, t in variables)):
        yield {**(base or {}), **dict(zip(names, combo, strict=True))}


def literals_of(f: Formula) -> list[Literal]:
    """Every literal of ``f``, wherever it stands."""
    if isinstance(f, Literal):
        return [f]
    if isinstance(f, Quantified):
        return literals_of(f.body)
    return [lit for x in f.parts for lit in literals_of(x)]


def split_literals(f: Formula) -> tuple[tuple[Literal, ...], Formula | None]:
    """A condition as its top-level conjunction's literals and the rest (None: nothing else)."""
    parts: list[Formula] = []

    def flatten(g: Formula) -> None:
        if isinstance(g, And):
            for x in g.parts:
                flatten(x)
        else:
            parts.append(g)

    flatten(f)
    literals = tuple(x for x in parts if isinstance(x, Literal))
    rest = [x for x in parts if not isinstance(x, Literal)]
    return literals, None if not rest else rest[0] if len(rest) == 1 else And(tuple(rest))


def _sections(r: _Reader, top: SExpr, kind: str) -> tuple[str, list[list[SExpr]]]:
    lst = r.lst(top, "(define ...)")
    if r.head(lst) != "define":
        raise r.err(top, "expected (define ...)")
    if len(lst) < 2:
        raise r.err(top, f"expected (define ({kind} NAME) ...)")
    header = r.lst(lst[1], f"({kind} NAME)")
    if r.head(header) != kind or len(header) != 2:
        raise r.err(lst[1], f"expected ({kind} NAME)")
    sections = []
    for s in lst[2:]:
        sl = r.lst(s, "a section such as (:requirements ...)")
        if not sl or not isinstance(sl[0], Token) or not sl[0].text.startswith(":"):
            raise r.err(s, "expected a section keyword such as :requirements")
        sections.append(sl)
    return r.name(header[1], f"the {kind} name"), sections


def parse_domain(text: str, source: str = "domain.pddl") -> Domain:
    """Reads a domain; raises :class:`PddlError` or :class:`UnsupportedFeature`."""
    r = _Reader(source)
    name, sections = _sections(r, parse_sexpr(text, source), "domain")
    d = Domain(name=name, requirements=frozenset({":strips"}), types={"object": "object"}, constants={},
               predicates={}, actions=[])
    actions: list[list[SExpr]] = []  # read once every section before them is (derived predicates, too)
    derived: list[list[SExpr]] = []
    for s in sections:
        key = s[0].text  # type: ignore[union-attr]
        if key == ":requirements":
            reqs = set()
            for q in s[1:]:
                req = q.text if isinstance(q, Token) else ""
                if req not in SUPPORTED_REQUIREMENTS:
                    kind = UnsupportedFeature if req in KNOWN_UNSUPPORTED else PddlError
                    supported = ", ".join(sorted(SUPPORTED_REQUIREMENTS))
                    msg = (f"requirement {req} is not supported (supported: {supported})"
                           if kind is UnsupportedFeature else f"unknown requirement {req or q!r}")
                    raise r.err(q, msg, kind)
                reqs.add(req)
            d.requirements = frozenset(reqs)
        elif key == ":types":
            for t, parent in r.typed_list(s[1:], variables=False):
                d.types[t] = parent
            for parent in list(d.types.values()):
                if parent not in d.types:
                    d.types[parent] = "object"
        elif key == ":constants":
            d.constants.update(r.typed_list(s[1:], variables=False))
        elif key == ":predicates":
            for p in s[1:]:
                pl = r.lst(p, "a predicate declaration")
                pname = r.name(pl[0] if pl else p, "a predicate name")
                d.predicates[pname] = tuple(t for _, t in r.typed_list(pl[1:], variables=True))
        elif key == ":functions":
            items = s[1:]
            for k, f in enumerate(items):
                if isinstance(f, Token):
                    if f.text == "-" and k + 1 < len(items) and isinstance(items[k + 1], Token) \
                            and items[k + 1].text == "number":  # type: ignore[union-attr]
                        continue
                    if f.text == "number" and k > 0 and isinstance(items[k - 1], Token) \
                            and items[k - 1].text == "-":  # type: ignore[union-attr]
                        continue
                    raise r.err(f, "expected a function declaration such as (road-length ?a ?b - place) - number")
                fl = r.lst(f, "a function declaration")
                fname = r.name(fl[0] if fl else f, "a function name")
                if fname == "total-cost":
                    d.uses_action_costs = True
                    continue
                d.functions[fname] = tuple(t for _, t in r.typed_list(fl[1:], variables=True))
        elif key == ":action":
            actions.append(s)
        elif key == ":derived":
            derived.append(s)
        elif key in (":durative-action", ":constraints"):
            raise r.err(s, f"{key} is not supported", UnsupportedFeature)
        else:
            raise r.err(s, f"unknown domain section {key}")
    d.axioms = [_axiom(r, s, d) for s in derived]
    d.actions = [_action(r, s, d) for s in actions]
    return d


def _axiom(r: _Reader, s: list[SExpr], d: Domain) -> Axiom:
    """``(:derived (p ?x - t ...) BODY)``: a rule of a declared predicate, over its head's variables."""
    if len(s) != 3:
        raise r.err(s, "expected (:derived (PREDICATE ?x ...) CONDITION)")
    head = r.lst(s[1], "the derived predicate's head (p ?x ...)")
    pname = r.name(head[0] if head else s[1], "a predicate name")
    if pname not in d.predicates:
        raise r.err(s[1], f"derived predicate {pname!r} is not declared in :predicates")
    params = r.typed_list(head[1:], variables=True)
    declared = d.predicates[pname]
    if len(params) != len(declared):
        raise r.err(s[1], f"derived predicate {pname} takes {len(declared)} arguments, its head has {len(params)}")
    # a head variable without a type takes the predicate's declared one
    params = [(v, declared[i] if t == "object" else t) for i, (v, t) in enumerate(params)]
    if len({v for v, _ in params}) != len(params):
        raise r.err(s[1], f"derived predicate {pname}: a variable appears twice in the head")
    where = f"derived predicate {pname}"

    def check(node: SExpr, atom: Atom, scope: dict[str, str]) -> None:
        _check_atom(r, node, atom, d, set(scope), where, allow_equality=True)

    body = r.formula(s[2], dict(params), check, d.is_type)
    return Axiom(Atom(pname, tuple(v for v, _ in params)), tuple(params), body)


def _action(r: _Reader, s: list[SExpr], d: Domain) -> Action:
    name = r.name(s[1] if len(s) > 1 else s[0], "an action name")
    fields: dict[str, SExpr] = {}
    i = 2
    while i < len(s):
        k = s[i]
        if not isinstance(k, Token) or k.text not in (":parameters", ":precondition", ":effect") or i + 1 >= len(s):
            raise r.err(k, "expected :parameters, :precondition or :effect followed by its value")
        fields[k.text] = s[i + 1]
        i += 2
    params = tuple(r.typed_list(r.lst(fields.get(":parameters", []), "a parameter list"), variables=True))
    for _, t in params:
        if not d.is_type(t):
            raise r.err(fields[":parameters"], f"action {name}: unknown type {t!r}")
    derived = d.derived
    where = f"action {name}"

    def check_condition(node: SExpr, atom: Atom, scope: dict[str, str]) -> None:
        _check_atom(r, node, atom, d, set(scope), where, allow_equality=True)

    def check_effect(node: SExpr, atom: Atom, scope: dict[str, str]) -> None:
        _check_atom(r, node, atom, d, set(scope), where, allow_equality=False)
        if atom.predicate in derived:
            raise r.err(node, f"action {name}: {atom.predicate} is a derived predicate: no action may change it")

    pre, condition = split_literals(r.formula(fields.get(":precondition", []), dict(params), check_condition,
                                              d.is_type))
    add: list[Atom] = []
    delete: list[Atom] = []
    effects: list[Effect] = []
    cost = 0 if d.uses_action_costs else 1
    cost_terms: list[Atom] = []  # several (increase (total-cost) ...) effects add up

    def effect(e: SExpr, variables: Variables, cond: Formula | None) -> None:
        el = r.lst(e, "an effect")
        if not el:
            return
        h = r.head(el)
        scope = {**dict(params), **dict(variables)}
        if h == "and":
            for part in el[1:]:
                effect(part, variables, cond)
            return
        if h == "forall":
            if len(el) != 3:
                raise r.err(e, "expected (forall (?x - TYPE ...) EFFECT)")
            effect(el[2], (*variables, *r.quantified(el[1], d.is_type)), cond)
            return
        if h == "when":
            if len(el) != 3:
                raise r.err(e, "expected (when CONDITION EFFECT)")
            c = r.formula(el[1], scope, check_condition, d.is_type)
            effect(el[2], variables, c if cond is None else And((cond, c)))
            return
        if h == "increase":
            target = el[1] if len(el) == 3 else None
            amount = el[2] if len(el) == 3 else None
            if not (isinstance(target, list) and len(target) == 1 and isinstance(target[0], Token)
                    and target[0].text == "total-cost"):
                raise r.err(e, "only (increase (total-cost) ...) is supported (numeric fluents are not)",
                            UnsupportedFeature)
            if not d.uses_action_costs:
                raise r.err(e, f"action {name}: (total-cost) is not declared in the domain's :functions")
            if variables or cond is not None:
                raise r.err(e, "a cost inside (forall ...) or (when ...) is not supported (Fast Downward's "
                               "translator refuses it too)", UnsupportedFeature)
            nonlocal cost
            if isinstance(amount, Token) and amount.text.isdigit():
                cost += int(amount.text)
            elif isinstance(amount, list) and amount and isinstance(amount[0], Token) \
                    and amount[0].text in d.functions:
                cost_terms.append(r.atom(amount, "a function term"))
                _check_atom(r, amount, cost_terms[-1], d, set(scope), where, allow_equality=False,
                            declared=d.functions)
            else:
                raise r.err(e, "the cost must be a whole number or a term of a declared function, such as "
                               "(road-length ?from ?to)", UnsupportedFeature)
            return
        if h in ("assign", "decrease", "scale-up", "scale-down"):
            raise r.err(e, f"({h} ...) effects are not supported", UnsupportedFeature)
        negative = h == "not"
        atom = r.atom(el[1] if negative and len(el) == 2 else e, "an atom to delete" if negative else "an atom")
        check_effect(e, atom, scope)
        if variables or cond is not None:
            effects.append(Effect(variables, cond, () if negative else (atom,), (atom,) if negative else ()))
        else:
            (delete if negative else add).append(atom)

    effect(fields.get(":effect", []), (), None)
    return Action(name, params, pre, tuple(add), tuple(delete), cost, tuple(cost_terms), condition, tuple(effects))


def _check_atom(r: _Reader, where: SExpr | None, a: Atom, d: Domain, variables: set[str], action: str,
                allow_equality: bool, declared: dict[str, tuple[str, ...]] | None = None) -> None:
    """An atom (or, with ``declared`` the domain's functions, a function term) of ``action`` (say,
    "action move"): declared, with its arity, over ``variables`` and the domain's constants."""
    declared = d.predicates if declared is None else declared
    if a.predicate == "=" and allow_equality:
        if len(a.args) != 2:
            raise r.err(where, f"{action}: (= a b) takes two terms")
    elif a.predicate not in declared:
        raise r.err(where, f"{action}: undeclared predicate {a.predicate!r}")
    elif len(a.args) != len(declared[a.predicate]):
        raise r.err(where, f"{action}: {a} has {len(a.args)} arguments, "
                           f"{a.predicate} takes {len(declared[a.predicate])}")
    for arg in a.args:
        if arg.startswith("?") and arg not in variables:
            raise r.err(where, f"{action}: {arg} is not a parameter or a quantified variable")
        if not arg.startswith("?") and arg not in d.constants:
            raise r.err(where, f"{action}: {arg!r} is not a constant of the domain")


def parse_problem(text: str, domain: Domain, source: str = "problem.pddl") -> Problem:
    """Reads a problem of ``domain``; raises :class:`PddlError` or :class:`UnsupportedFeature`."""
    r = _Reader(source)
    name, sections = _sections(r, parse_sexpr(text, source), "problem")
    p = Problem(name=name, domain_name="", objects=dict(domain.constants), init=set(), goal=())
    derived = domain.derived
    goal_seen = False
    for s in sections:
        key = s[0].text  # type: ignore[union-attr]
        if key == ":domain":
            p.domain_name = r.name(s[1] if len(s) > 1 else s[0], "the domain name")
            if p.domain_name != domain.name:
                raise r.err(s[1], f"problem is for domain {p.domain_name!r}, the domain given is {domain.name!r}")
        elif key == ":objects":
            for o, t in r.typed_list(s[1:], variables=False):
                if t.startswith("(either "):
                    raise r.err(s, f"object {o}: objects of an (either ...) type are not supported",
                                UnsupportedFeature)
                if t not in domain.types:
                    raise r.err(s, f"object {o}: unknown type {t!r}")
                p.objects[o] = t
        elif key == ":init":
            for f in s[1:]:
                fl = r.lst(f, "an initial fact")
                if r.head(fl) == "=":
                    fn = fl[1] if len(fl) == 3 else None
                    if isinstance(fn, list) and [x.text for x in fn if isinstance(x, Token)] == ["total-cost"]:
                        continue  # (= (total-cost) 0)
                    if not (isinstance(fn, list) and fn and isinstance(fn[0], Token)
                            and fn[0].text in domain.functions):
                        raise r.err(f, "numeric initial values of undeclared functions are not supported",
                                    UnsupportedFeature)
                    term = r.atom(fn, "a function term")
                    value = fl[2]
                    if len(term.args) != len(domain.functions[term.predicate]):
                        raise r.err(f, f"{term} has {len(term.args)} arguments, {term.predicate} takes "
                                       f"{len(domain.functions[term.predicate])}")
                    if not isinstance(value, Token) or not value.text.isdigit():
                        raise r.err(value, f"the value of {term} must be a whole number >= 0 (an action cost), got "
                                           f"{value.text if isinstance(value, Token) else '(...)'}",
                                    UnsupportedFeature)
                    for arg in term.args:
                        if arg not in p.objects:
                            raise r.err(f, f"{arg!r} is not an object of the problem")
                    p.values[(term.predicate, *term.args)] = int(value.text)
                    continue
                a = r.atom(f, "an initial fact")
                if a.predicate not in domain.predicates:
                    raise r.err(f, f"undeclared predicate {a.predicate!r}")
                if a.predicate in derived:
                    raise r.err(f, f"{a.predicate} is a derived predicate: its rules say where it holds, not :init")
                for arg in a.args:
                    if arg not in p.objects:
                        raise r.err(f, f"{arg!r} is not an object of the problem")
                p.init.add(a)
        elif key == ":goal":
            def check_goal(node: SExpr, atom: Atom, scope: dict[str, str]) -> None:
                if atom.predicate == "=":
                    if len(atom.args) != 2:
                        raise r.err(node, "(= a b) takes two terms")
                elif atom.predicate not in domain.predicates:
                    raise r.err(node, f"undeclared predicate {atom.predicate!r}")
                elif len(atom.args) != len(domain.predicates[atom.predicate]):
                    raise r.err(node, f"{atom} has {len(atom.args)} arguments, {atom.predicate} takes "
                                      f"{len(domain.predicates[atom.predicate])}")
                for arg in atom.args:
                    if arg.startswith("?") and arg not in scope:
                        raise r.err(node, f"{arg} is not a quantified variable")
                    if not arg.startswith("?") and arg not in p.objects:
                        raise r.err(node, f"{arg!r} is not an object of the problem")

            p.goal, p.goal_condition = split_literals(
                r.formula(s[1] if len(s) > 1 else [], {}, check_goal, domain.is_type))
            goal_seen = True
        elif key == ":metric":
            words = [x.text for x in s[1:] if isinstance(x, Token)]
            body = [x for x in s[1:] if isinstance(x, list)]
            if words != ["minimize"] or len(body) != 1 or [t.text for t in body[0] if isinstance(t, Token)] != [
                    "total-cost"]:
                raise r.err(s, "only (:metric minimize (total-cost)) is supported", UnsupportedFeature)
            p.metric = True
        else:
            raise r.err(s, f"unknown problem section {key}")
    if not goal_seen:
        raise PddlError(f"{source}: the problem has no :goal")
    return p
