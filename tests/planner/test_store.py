"""The planner's store run: its work orders (every shelf in turn, seeded per shelf and visit),
and the options that make them."""

from __future__ import annotations

from pathlib import Path

import pytest

from syrepoe.services.planner.orders import store_orders, store_shelves, visit_seed
from syrepoe.services.planner.service import main
from syrepoe.shared.shelves import KNOWLEDGE_BASE_FILE, knowledge_base_shelf

REAL = knowledge_base_shelf("real_shelf")
SIM = knowledge_base_shelf("simulated_shelf")


def test_every_shelf_in_turn_each_visit_seeded_by_shelf_and_visit() -> None:
    orders = store_orders([REAL, SIM], 3, seed=5)
    assert [(o.episode, o.shelf.name if o.shelf else None, o.visit) for o in orders] == [
        (0, "real_shelf", 0), (1, "simulated_shelf", 0), (2, "real_shelf", 1), (3, "simulated_shelf", 1),
        (4, "real_shelf", 2), (5, "simulated_shelf", 2)]
    assert len({o.seed for o in orders}) == 6 and all(o.memory for o in orders)
    # a run of some shelves gives them the seeds of a run of all; memory off changes no seed
    alone = store_orders([SIM], 3, seed=5, memory=False)
    assert [o.seed for o in alone] == [o.seed for o in orders if o.shelf == SIM]
    assert not any(o.memory for o in alone)
    assert visit_seed(5, "real_shelf", 1) == orders[2].seed != visit_seed(6, "real_shelf", 1)


def test_the_shelves_of_a_store_run_are_checked(tmp_path: Path) -> None:
    assert [s.name for s in store_shelves(KNOWLEDGE_BASE_FILE, "simulated_shelf,real_shelf")] == [
        "simulated_shelf", "real_shelf"]
    with pytest.raises(ValueError, match="nowhere not in"):
        store_shelves(KNOWLEDGE_BASE_FILE, "real_shelf,nowhere")
    bad = tmp_path / "kb.ttl"
    bad.write_text("this is not turtle", encoding="utf-8")
    with pytest.raises(ValueError, match="not valid Turtle"):
        store_shelves(bad, None)


@pytest.mark.parametrize(("argv", "says"), [
    (["--visits", "2"], "go with --store"),
    (["--store", str(KNOWLEDGE_BASE_FILE), "--episodes", "2"], "makes its own work orders"),
    ([], "the planner needs a shelf"),
    (["--rows", "2"], "--rows and --depth go together"),
])
def test_bad_store_options_are_usage_errors(argv: list[str], says: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2 and says in capsys.readouterr().err
