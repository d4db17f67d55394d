"""Access to SWI-Prolog through janus, with one clear message when it is missing.

janus embeds a single SWI-Prolog in the process; :func:`janus` returns the module
after checking that it loads and that SWI-Prolog is new enough.
"""

from __future__ import annotations

import importlib
from types import ModuleType

MIN_SWIPL = (9, 1, 12)
SETUP_HINT = "run `bash scripts/setup.sh` in the syrepoe checkout (it installs SWI-Prolog and janus-swi)"


class PrologUnavailable(RuntimeError):
    """SWI-Prolog with janus is missing or too old; the message says how to fix it."""


_janus: ModuleType | None = None


def janus() -> ModuleType:
    """The ``janus_swi`` module, checked once per process."""
    global _janus
    if _janus is not None:
        return _janus
    try:
        module = importlib.import_module("janus_swi")
    except ImportError as e:
        raise PrologUnavailable(
            f"SWI-Prolog >= {'.'.join(map(str, MIN_SWIPL))} with janus is required but janus_swi does not load "
            f"({e}); {SETUP_HINT}") from None
    version = int(module.query_once("current_prolog_flag(version, V)")["V"])
    found = (version // 10000, (version // 100) % 100, version % 100)
    if found < MIN_SWIPL:
        raise PrologUnavailable(
            f"SWI-Prolog {'.'.join(map(str, found))} is too old: syrepoe needs >= "
            f"{'.'.join(map(str, MIN_SWIPL))}; {SETUP_HINT}")
    _janus = module
    return module
