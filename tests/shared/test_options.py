"""shared/options.py: the options every command shares say the defaults they have."""

from __future__ import annotations

import argparse
import re

import pytest

from syrepoe.shared.options import add_key_names, add_seed, add_store_visits


def test_each_shared_option_s_help_states_its_real_default() -> None:
    ap = argparse.ArgumentParser()
    add_key_names(ap)
    add_seed(ap, "the world's seed")
    add_store_visits(ap, required=False)
    stated = {a.dest: m.group(1) for a in ap._actions if a.help and (m := re.search(r"\(default (\S+?)\)", a.help))}
    assert stated.keys() >= {"seed", "visits"}
    defaults = vars(ap.parse_args([]))
    assert {dest: str(defaults[dest]) for dest in stated} == stated
    assert defaults["robot"] == "robot1" and defaults["shelf"] == "shelf1"  # the keys' syrepoe/robot1/shelf1/...


def test_a_negative_seed_is_refused() -> None:
    # Python's generators take -1 as 1: a "different" seed that gives the same run
    ap = argparse.ArgumentParser(exit_on_error=False)
    add_seed(ap, "the world's seed")
    with pytest.raises(argparse.ArgumentError, match="a seed is an integer >= 0"):
        ap.parse_args(["--seed", "-1"])
