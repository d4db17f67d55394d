"""Help text for every command: the default of each option shown, docstrings without their markup."""

from __future__ import annotations

import argparse
import re


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps descriptions as written and shows each option's default (unless its help says it)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        shown = action.default not in (None, False, argparse.SUPPRESS) and action.nargs != 0
        if shown and "default" not in text and "%(default)" not in text:
            text += " (default %(default)s)"
        return text


def plain(doc: str | None) -> str | None:
    """A docstring as help text: ``code`` and :role:`target` without their markup."""
    if doc is None:
        return None
    return re.sub(r":[a-z]+:`~?([^`]+)`", r"\1", doc.replace("``", ""))
