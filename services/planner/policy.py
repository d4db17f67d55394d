"""The planner's decision policy: the next action from the reasoner's world model.

A sideways push the reasoner suggests (thesis Eq. 3.2) goes first; else the first step of an
optimal plan on the row abstraction (thesis Sec. 3.4: PDDL, the search planner of
``planning/``). The shelf's problem decomposes into one sub-task per row, each planned alone
and cached: a row's state recurs far more often than a shelf's.
"""

from __future__ import annotations

import functools
from collections.abc import Collection

from syrepoe.planning.grounding import ground
from syrepoe.planning.pddl import parse_domain, parse_problem
from syrepoe.planning.solver import ROWS_HEURISTIC, solve_task
from syrepoe.services.planner.rows import DOMAIN_FILES, Row, problem
from syrepoe.shared.messages import (
    ArmAction,
    ArmCommand,
    ObjectState,
    ReasonerState,
    RowState,
    ShelfSpec,
    WorldModelState,
)
from syrepoe.shared.wire import decode, encode

DOMAIN = parse_domain(DOMAIN_FILES["strips"].read_text(encoding="utf-8"), str(DOMAIN_FILES["strips"]))


Attempt = tuple[str, int | str]
"""What failed once, so that it is not tried again on the same model: ("place", row), ("push",
row) or ("push_sideways", object id)."""


def attempt_of(cmd: ArmCommand, state: WorldModelState) -> Attempt:
    """The attempt ``cmd`` is (a sideways push by the object it moves: the one nearest its start)."""
    if cmd.action == "push_sideways" and state.objects:
        nearest = min(state.objects, key=lambda o: (o.x - cmd.x) ** 2 + (o.y - cmd.y) ** 2)
        return ("push_sideways", nearest.id)
    return (cmd.action, cmd.row)


def model_signature(state: WorldModelState) -> tuple[object, ...]:
    """What the world model says, to the millimetre: an attempt that failed is tried again only
    once this has changed (thesis Sec. 5.1: no confidence in an action the model has not
    given a new reason for)."""
    return (tuple((o.id, round(o.x, 3), round(o.y, 3), o.manipulable) for o in state.objects),
            tuple((r.count, r.front_occupied, r.front_blocked) for r in state.rows))


def next_command(state: WorldModelState, shelf: ShelfSpec, action_id: int,
                 plan_out: list[str] | None = None, avoid: frozenset[Attempt] = frozenset()) -> ArmCommand | None:
    """The next action: a suggested sideways push, else the first step of an optimal plan; None if none.
    ``plan_out`` receives the whole plan. ``avoid``: attempts that failed on this very model: a row
    whose first step is one is left for the next row's plan, a suggestion for the next one; if
    every action left is one of them, a fresh image (``observe``) to learn something new."""
    for s in state.suggestions:
        if ("push_sideways", s.object_id) not in avoid:
            return ArmCommand(action_id, "push_sideways", x=s.x, y=s.y, dx=s.dx)
    plan: list[str] = []
    avoided = bool(avoid and state.suggestions)
    for i, r in enumerate(state.rows):
        steps = _row_plan(Row.from_state(r), i)
        if steps and _attempt(steps[0]) in avoid:
            avoided = True
            continue
        plan += steps
        if plan and plan_out is None:
            break  # the first step is all that is needed
    if not plan:
        return ArmCommand(action_id, "observe") if avoided else None
    if plan_out is not None:
        plan_out.extend(plan)
    words = plan[0].strip("()").split()
    action: ArmAction = "place" if words[0] == "place" else "push"
    row = int(words[1].removeprefix("row"))
    d = shelf.object_type.depth
    if action == "place":
        return ArmCommand(action_id, "place", row=row, x=shelf.row_centre(row), y=d / 2)
    return _push_front(state, shelf, action_id, row)


def _push_front(state: WorldModelState, shelf: ShelfSpec, action_id: int, row: int) -> ArmCommand | None:
    """A push of ``row``'s front object (the nearest the front of those in its lane) by one object
    depth; None when the model has no object in that row."""
    front = front_object(state, shelf, row)
    if front is None:
        return None
    return ArmCommand(action_id, "push", row=row, x=front.x, y=front.y, distance=shelf.object_type.depth)


def front_object(state: WorldModelState, shelf: ShelfSpec, row: int) -> ObjectState | None:
    """The object of ``row``'s lane nearest the front (the one the camera sees); None if none."""
    in_row = [o for o in state.objects if abs(o.x - shelf.row_centre(row)) < shelf.row_pitch / 2]
    return min(in_row, key=lambda o: o.y) if in_row else None


def probe_command(state: WorldModelState, shelf: ShelfSpec, action_id: int, probed: set[Attempt]) -> ArmCommand | None:
    """Information to gather when the reasoner says done but the model holds fewer objects than
    the shelf's capacity (thesis Eq. 3.1's second case: every front blocked): a model that says
    the shelf cannot change yet counts fewer objects than fit may be wrong, not the shelf (thesis
    Sec. 5.1). First a fresh image, then a push that tests each row short of its capacity (its
    front object again: a push that now moves, or a blocked one from a better-known pose, tells
    the reasoner more), each once per episode (``probed``: what was tried, updated here); None
    once the model is full or everything was tried (then done is done)."""
    if sum(r.count for r in state.rows) >= shelf.capacity:
        return None
    if ("observe", 0) not in probed:
        probed.add(("observe", 0))
        return ArmCommand(action_id, "observe")
    for r in state.rows:
        if r.count < r.capacity and ("push", r.index) not in probed and (
                push := _push_front(state, shelf, action_id, r.index)) is not None:
            probed.add(("push", r.index))
            return push
    return None


# fresh images for one uncertain object at most: enough to bring one seen from 0.75 m under 8 mm of
# sensing noise (6.7 mm across per image) to 1.7 mm; more would hardly help, a camera's own bias
# does not average out
LOOKS_PER_OBJECT = 14


def look_first(state: WorldModelState, shelf: ShelfSpec, cmd: ArmCommand, looks: dict[str, int],
               sigma: float, placed: Collection[str] = ()) -> ArmCommand | None:
    """A fresh image (``observe``) before ``cmd`` when it is a place or a push of a row whose front
    object is known across the shelf to no better than ``sigma`` (m, its pose's standard deviation
    along x): the push is aimed at its centre (in PyBullet an aim 5 mm off turns the box and the
    chain behind it drifts 5 mm per push, 6 mm off 11 mm; 10 mm off moved a box 10 mm sideways in
    one push) and the place hides it for good. Its depth is the arm's to settle (a place, a closed
    chain), a marker's range being far less certain than its place across. Not for an object the
    arm placed itself (``placed``: their ids): it stands where the arm put it (PyBullet: within
    0.3 mm), which images only blur, though the model's place noise is a conservative 2 mm. At
    most ``LOOKS_PER_OBJECT`` per object (``looks``, updated here); None: go ahead with ``cmd``."""
    if sigma <= 0 or cmd.action not in ("place", "push"):
        return None
    front = front_object(state, shelf, cmd.row)
    if front is None or front.sigma is None or front.sigma[0] <= sigma or front.id in placed:
        return None
    if looks.get(front.id, 0) >= LOOKS_PER_OBJECT:
        return None
    looks[front.id] = looks.get(front.id, 0) + 1
    return ArmCommand(cmd.action_id, "observe", row=cmd.row)


def step_in_words(step: str) -> str:
    """A step of a row plan in words: ``(push row0 c2 c3)`` is "push row 0's front object one depth
    back (the row holds 2 of 3)", ``(place row1 c0 c1)`` "place a product in row 1 (it will hold 1)"."""
    words = step.strip("()").split()
    if len(words) != 4 or words[0] not in ("place", "push"):
        return step
    row, n, m = (w.lstrip("rowc") for w in words[1:])
    if words[0] == "place":
        return f"place a product in row {row} (it will hold {m})"
    return f"push row {row}'s front object one depth back (the row holds {n} of {m})"


def _attempt(step: str) -> Attempt:
    words = step.strip("()").split()
    return ("place" if words[0] == "place" else "push", int(words[1].removeprefix("row")))


@functools.lru_cache(maxsize=4096)
def _plan(problem_text: str) -> tuple[str, ...]:
    """The plan for a row problem. The search is deterministic, so a problem seen before
    (rows recur within an episode and across episodes) is answered from the cache."""
    task = ground(DOMAIN, parse_problem(problem_text, DOMAIN, "rows problem"))
    return tuple(solve_task(task, heuristic=ROWS_HEURISTIC).plan or ())


def _row_plan(row: Row, index: int) -> tuple[str, ...]:
    """Row ``index``'s part of the shelf's plan. The rows are independent: the shelf's problem
    decomposes into one sub-task per row, solved in row order, so its plan is the rows' plans
    one after the other (the same plans, checked on 3,000 random shelves). Planned alone, a
    row's state recurs far more often than a whole shelf's: the cache answers most decisions
    on a 5 x 10 shelf, where the shelf's state hardly ever recurs."""
    return tuple(a.replace("row0", f"row{index}") for a in _plan(problem([row])))


def warm_up(shelf: ShelfSpec, rounds: int = 8) -> None:
    """Before the first decision: every state a row of ``shelf`` can be in, planned (31 on a
    10-deep shelf, ~2 ms each: then no decision waits for a search), and the decision path a
    few times on a made-up state (Python specializes code that runs often: a fresh process's
    first decisions would otherwise be several times slower)."""
    cap = shelf.row_capacity
    for count in range(cap + 1):
        for occupied, blocked in ((False, False), (True, False), (True, True)):
            if count or not occupied:
                _row_plan(Row(count, occupied, blocked, cap), 0)
    d = shelf.object_type.depth
    objects = tuple(ObjectState(f"o{r}", shelf.row_centre(r), d / 2, None, "sight", 0.0) for r in range(shelf.rows))
    rows = tuple(RowState(r, shelf.row_centre(r), 1, shelf.row_capacity, True, False) for r in range(shelf.rows))
    state = encode(ReasonerState(0, 0, WorldModelState(objects, rows, False, ())))
    for i in range(rounds):
        next_command(decode(state, ReasonerState).state, shelf, i + 1)
