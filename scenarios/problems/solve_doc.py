"""The generated parts of ``docs/solve.md``: each problem's input table and example, from its field table.

``python -m chase.scenarios.problems.solve_doc docs/solve.md`` rewrites, in every ``## `chase solve P```
section, the table under ``### Input`` and the JSON block under ``### Example``; the prose and the output
tables (written by hand, checked against the solves by the tests) are kept.
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

from chase.scenarios.problems.fields import markdown_table
from chase.scenarios.problems.solve import problem_names, spec

_INPUT = re.compile(r"(### Input\n\n)(.*?)(\n\n### Example)", re.S)
_EXAMPLE = re.compile(r"(### Example\n\n.*?```json\n)(.*?)(\n```)", re.S)


def _replace(pattern: re.Pattern[str], body: str, text: str) -> tuple[str, int]:
    """``text`` with the middle group of ``pattern``'s first match replaced by ``body``; and the count (0 or 1)."""
    return pattern.subn(lambda m: m.group(1) + body + m.group(3), text, count=1)


def rewrite(text: str) -> str:
    """``text`` (the page) with every problem's input table and example regenerated.

    Raises ``ValueError`` when a problem has no section, or its section no ``### Input`` or ``### Example``.
    """
    for problem in problem_names():
        heading = f"## `chase solve {problem}`"
        start = text.find(heading)
        if start < 0:
            raise ValueError(f"{heading}: no such section")
        end = text.find("\n## ", start + 1)
        end = len(text) if end < 0 else end
        section, table = text[start:end], spec(problem)
        new, n_input = _replace(_INPUT, markdown_table(table), section)
        new, n_example = _replace(_EXAMPLE, table.example_text(), new)
        if n_input != 1 or n_example != 1:
            raise ValueError(f"{heading}: needs an '### Input' table and an '### Example' JSON block")
        text = text[:start] + new + text[end:]
    return text


def main(argv: list[str]) -> int:
    """Rewrite the page named by ``argv[0]`` in place."""
    page = Path(argv[0])
    page.write_text(rewrite(page.read_text(encoding="utf-8")), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
