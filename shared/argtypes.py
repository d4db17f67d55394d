"""Types for command-line options that every command checks the same way (argparse ``type=``):
a bad value is a usage error that names the option and what it takes."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

N = TypeVar("N", int, float)


def _checked(text: str, convert: Callable[[str], N], what: str, ok: Callable[[N], bool], rule: str) -> N:
    """``text`` converted, or the usage error: "not <what>" or "<rule>, not <text>"."""
    try:
        value = convert(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not {what}: {text!r}") from None
    if not ok(value):
        raise argparse.ArgumentTypeError(f"{rule}, not {text}")
    return value


def seed(text: str) -> int:
    """A seed: an integer >= 0 (Python's generators take a negative seed as its absolute value,
    so -1 would give the run of 1)."""
    return _checked(text, int, "an integer", lambda v: v >= 0, "a seed is an integer >= 0")


def seconds(text: str) -> float:
    """A duration: a finite number of seconds > 0."""
    return _checked(text, float, "a number of seconds", lambda v: math.isfinite(v) and v > 0,
                    "a duration is a number of seconds > 0")


def port(text: str) -> int:
    """A TCP port, 1..65535."""
    return _checked(text, int, "a port number", lambda v: 1 <= v <= 65535, "a port is 1..65535")


def file_in_a_folder(text: str) -> Path:
    """A file to write (a journal): its folder must exist."""
    path = Path(text)
    if not path.parent.is_dir():
        raise argparse.ArgumentTypeError(f"the folder {path.parent} of {text} does not exist")
    return path
