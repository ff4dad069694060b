"""The one line a command prints for a mistake of input or environment."""
from __future__ import annotations

import re
import sys

WORD_MAX = 120  # characters of one word (a value, key or path) shown in an error line
_LONG_WORD = re.compile(rf"\S{{{WORD_MAX + 1},}}")


def shorten(message: str) -> str:
    """The first line of ``message``, each over-long word cut to its ends.

    A hostile value (a 5000-character string, a key of a megabyte) would otherwise fill the
    terminal; the field's name and the start and end of the value stay readable.

    """
    lines = message.splitlines()
    first = lines[0] if lines else ""
    return _LONG_WORD.sub(lambda m: f"{m[0][:WORD_MAX - 20]}\u2026 ({len(m[0])} characters) \u2026{m[0][-10:]}", first)


def fail(message: str) -> int:
    """Print ``chase: error: MESSAGE`` (one bounded line) on stderr; the exit status of a user error, 2."""
    print(f"chase: error: {shorten(message)}", file=sys.stderr)
    return 2
