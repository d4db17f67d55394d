"""The row abstraction as PDDL problems (thesis Sec. 3.4).

:func:`problem` writes the problem for given rows in one of three encodings, each
with its domain file in ``domains/``:

- ``strips`` (``rows.pddl``): typing, negative preconditions, action costs;
- ``plain`` (``rows-plain.pddl``): typing only, for planners such as pyperplan;
- ``numeric`` (``rows-numeric.pddl``): numeric fluents, as the thesis (Metric-FF, ENHSP).

The thesis' goal is, for every row, count = capacity or (front occupied and
blocked). No action changes a row whose front is occupied and blocked (a place
needs a free front, a push an unblocked one), so such a row is done as it is and
the rest must be filled: in STRIPS the goal is the conjunction of ``(holds r cM)``
over the rows not blocked at the front, which is the same set of goal states
reachable from the initial state. The numeric encoding keeps the disjunction.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from syrepoe.shared.messages import RowState

DOMAINS = Path(__file__).with_name("domains")
DOMAIN_FILES = {"strips": DOMAINS / "rows.pddl", "plain": DOMAINS / "rows-plain.pddl",
                "numeric": DOMAINS / "rows-numeric.pddl"}
DOMAIN_NAMES = {"strips": "shelf-rows", "plain": "shelf-rows-plain", "numeric": "shelf-rows-numeric"}


@dataclass(frozen=True)
class Row:
    """One row of the abstraction."""

    count: int
    front_occupied: bool
    front_blocked: bool
    capacity: int

    def __post_init__(self) -> None:
        if self.capacity < 1:
            raise ValueError(f"a row's capacity must be >= 1, got {self.capacity}")
        if not 0 <= self.count <= self.capacity:
            raise ValueError(f"a row's count must be in 0..{self.capacity}, got {self.count}")
        if self.front_blocked and not self.front_occupied:
            raise ValueError("a row's front can only be blocked when it is occupied")

    @staticmethod
    def from_state(r: RowState) -> Row:
        """From the reasoner's row state; a count above the capacity (a wrong model) is the capacity."""
        return Row(count=min(r.count, r.capacity), front_occupied=r.front_occupied,
                   front_blocked=r.front_occupied and r.front_blocked, capacity=r.capacity)

    @property
    def done(self) -> bool:
        return self.count == self.capacity or (self.front_occupied and self.front_blocked)

    def optimal_cost(self) -> int:
        """Places and pushes this row needs at the least (worked out by hand, for checking planners).

        Every missing object is a place; every place but the last needs a push after it
        to free the front; an occupied front needs a push first.
        """
        if self.done:
            return 0
        missing = self.capacity - self.count
        return 2 * missing - 1 + (1 if self.front_occupied else 0)


def optimal_cost(rows: Sequence[Row]) -> int:
    """The optimum of the whole abstraction: the rows are independent."""
    return sum(r.optimal_cost() for r in rows)


def problem(rows: Sequence[Row], encoding: str = "strips", name: str = "shelf") -> str:
    """The PDDL problem for ``rows`` (row0 is the leftmost) in ``encoding``."""
    if encoding not in DOMAIN_FILES:
        raise ValueError(f"unknown encoding {encoding!r}: expected strips, plain or numeric")
    if not rows:
        raise ValueError("a shelf has at least one row")
    names = [f"row{i}" for i in range(len(rows))]
    out = [f"(define (problem {name})", f"  (:domain {DOMAIN_NAMES[encoding]})"]
    if encoding == "numeric":
        out.append(f"  (:objects {' '.join(names)} - row)")
        init = ["(= (total-cost) 0)"]
        goal = []
        for n, r in zip(names, rows, strict=True):
            init += [f"(= (count {n}) {r.count})", f"(= (capacity {n}) {r.capacity})"]
            init += [f"(front-occupied {n})"] * r.front_occupied + [f"(front-blocked {n})"] * r.front_blocked
            goal.append(f"(or (= (count {n}) (capacity {n})) (and (front-occupied {n}) (front-blocked {n})))")
        metric = "  (:metric minimize (total-cost))"
    else:
        top = max(r.capacity for r in rows)
        counts = [f"c{i}" for i in range(top + 1)]
        out.append(f"  (:objects {' '.join(names)} - row {' '.join(counts)} - count)")
        init = ["(= (total-cost) 0)"] if encoding == "strips" else []
        init += [f"(next c{i} c{i + 1})" for i in range(top)]
        init += [f"(less c{a} c{b})" for b in range(top + 1) for a in range(b)]
        goal = []
        for n, r in zip(names, rows, strict=True):
            init += [f"(holds {n} c{r.count})", f"(capacity {n} c{r.capacity})"]
            if r.front_occupied:
                init.append(f"(front-occupied {n})")
            elif encoding == "plain":
                init.append(f"(front-free {n})")
            if r.front_blocked:
                if encoding == "strips":
                    init.append(f"(front-blocked {n})")
            elif encoding == "plain":
                init.append(f"(front-unblocked {n})")
            if not (r.front_occupied and r.front_blocked):
                goal.append(f"(holds {n} c{r.capacity})")
        metric = "  (:metric minimize (total-cost))" if encoding == "strips" else ""
    out.append("  (:init " + "\n         ".join(init) + ")")
    out.append("  (:goal (and " + "\n              ".join(goal) + "))")
    if metric:
        out.append(metric)
    out.append(")")
    return "\n".join(out) + "\n"
