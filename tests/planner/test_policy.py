"""The decision policy under uncertainty (``planner/policy.py``): an attempt that failed is not
made again on the same world model; when nothing else is left, a fresh image."""

from __future__ import annotations

import msgspec

from syrepoe.services.planner.policy import (
    LOOKS_PER_OBJECT,
    attempt_of,
    front_object,
    look_first,
    model_signature,
    next_command,
    probe_command,
    step_in_words,
)
from syrepoe.shared.messages import ObjectState, RowState, SidewaysPushSuggestion, WorldModelState
from syrepoe.shared.shelves import knowledge_base_shelf

REAL = knowledge_base_shelf("real_shelf")  # 2 rows x 3
X0, X1, D = REAL.row_centre(0), REAL.row_centre(1), REAL.object_type.depth


def _state(counts: tuple[int, int], suggestions: tuple[SidewaysPushSuggestion, ...] = ()) -> WorldModelState:
    objects = tuple(ObjectState(f"object_{r}{k}", REAL.row_centre(r), (k + 0.5) * D, None, "sight", 1.0)
                    for r, c in enumerate(counts) for k in range(c))
    rows = tuple(RowState(r, REAL.row_centre(r), c, 3, c > 0, False) for r, c in enumerate(counts))
    return WorldModelState(objects, rows, False, suggestions)


def test_a_failed_place_moves_on_to_the_next_row() -> None:
    s = _state((0, 0))
    first = next_command(s, REAL, 1)
    assert first is not None and (first.action, first.row) == ("place", 0)
    again = next_command(s, REAL, 2, avoid=frozenset({attempt_of(first, s)}))
    assert again is not None and (again.action, again.row) == ("place", 1)


def test_when_every_action_left_failed_on_this_model_a_fresh_image() -> None:
    s = _state((0, 0))
    nxt = next_command(s, REAL, 3, avoid=frozenset({("place", 0), ("place", 1)}))
    assert nxt is not None and nxt.action == "observe"


def test_a_failed_sideways_push_leaves_the_next_suggestion_or_the_plan() -> None:
    off = SidewaysPushSuggestion("object_00", X0 + 0.02, D / 2, -0.02)
    s = _state((1, 0), (off,))
    first = next_command(s, REAL, 1)
    assert first is not None and first.action == "push_sideways" and attempt_of(first, s) == ("push_sideways",
                                                                                               "object_00")
    nxt = next_command(s, REAL, 2, avoid=frozenset({attempt_of(first, s)}))
    assert nxt is not None and nxt.action in ("place", "push")


def test_the_signature_changes_with_the_model_only() -> None:
    assert model_signature(_state((1, 0))) == model_signature(_state((1, 0)))
    assert model_signature(_state((1, 0))) != model_signature(_state((1, 1)))


def test_done_short_of_the_capacity_is_checked_first_by_an_image_then_a_push_per_short_row() -> None:
    """Thesis Eq. 3.1's second case (every front blocked) with fewer objects than fit: the model may
    be wrong, not the shelf. A fresh image, then a push of each row short of its capacity, each once;
    then done is done. A full model needs no check."""
    short = _state((3, 1))
    probed: set[tuple[str, int | str]] = set()
    steps: list[tuple[str, int]] = []
    while (cmd := probe_command(short, REAL, len(steps) + 1, probed)) is not None:
        steps.append((cmd.action, cmd.row))
    assert steps == [("observe", 0), ("push", 1)]
    assert probe_command(_state((3, 3)), REAL, 1, set()) is None


def test_an_uncertain_front_object_is_looked_at_again_before_it_is_pushed_or_hidden() -> None:
    """A push is aimed at the row's front object's centre and a place hides it for good: when that
    object's pose is less certain than ``planner.look_again`` (here 4 mm), a fresh image first, at
    most LOOKS_PER_OBJECT times per object; a well-known one, one without a sigma, or 0 (the paper's
    rule: the planner service passes 0 under reasoner.pose_filter last): straight on."""
    s = _state((1, 0))
    front = s.objects[0]
    vague = msgspec.structs.replace(s, objects=(msgspec.structs.replace(front, sigma=(0.006, 0.003)),))
    sharp = msgspec.structs.replace(s, objects=(msgspec.structs.replace(front, sigma=(0.003, 0.008)),))
    looks: dict[str, int] = {}
    push = next_command(vague, REAL, 5)
    assert push is not None and (push.action, push.row) == ("push", 0)
    for _ in range(LOOKS_PER_OBJECT):
        look = look_first(vague, REAL, push, looks, 0.004)
        assert look is not None and (look.action, look.action_id) == ("observe", 5)
    assert look_first(vague, REAL, push, looks, 0.004) is None  # the camera's bias does not average out
    assert look_first(sharp, REAL, push, {}, 0.004) is None  # sharp across: its depth is the arm's to settle
    assert look_first(s, REAL, push, {}, 0.004) is None  # a model that gives no uncertainty
    assert look_first(vague, REAL, push, {}, 0.0) is None
    assert look_first(vague, REAL, push, {}, 0.004, placed={front.id}) is None  # where the arm put it
    assert front_object(vague, REAL, 0) == vague.objects[0] and front_object(vague, REAL, 1) is None
    # one object in the second slot, the front free: the place hides it
    behind = msgspec.structs.replace(vague, objects=(msgspec.structs.replace(vague.objects[0], y=1.5 * D),),
                                     rows=(RowState(0, X0, 1, 3, False, False), RowState(1, X1, 0, 3, False, False)))
    place = next_command(behind, REAL, 6)
    assert place is not None and (place.action, place.row) == ("place", 0)
    assert look_first(behind, REAL, place, {}, 0.004) is not None


def test_a_push_of_a_row_is_aimed_at_that_row_s_front_object() -> None:
    # row 0 full and blocked, its front carton 10 mm towards row 1 and a little nearer the front
    # than row 1's: the push of row 1 goes to row 1's carton, not to the nearer one next door
    objects = (ObjectState("a", X0 + 0.010, D / 2, True, "sight", 1.0),
               ObjectState("b", X0, 1.5 * D, True, "sight", 1.0), ObjectState("c", X0, 2.5 * D, True, "sight", 1.0),
               ObjectState("d", X1, D / 2 + 0.002, None, "sight", 1.0))
    rows = (RowState(0, X0, 3, 3, True, True), RowState(1, X1, 1, 3, True, False))
    cmd = next_command(WorldModelState(objects, rows, False, ()), REAL, 5)
    assert cmd is not None and (cmd.action, cmd.row, cmd.x, cmd.y) == ("push", 1, X1, D / 2 + 0.002)


def test_a_plan_step_in_words() -> None:
    assert step_in_words("(push row0 c2 c3)") == "push row 0's front object one depth back (the row holds 2 of 3)"
    assert step_in_words("(place row11 c9 c10)") == "place a product in row 11 (it will hold 10)"
    assert step_in_words("(wait row0)") == "(wait row0)"  # not a step of the row domain: as it is
