"""The markdown of ``chase report`` as one self-contained HTML page, without a markdown library.

:func:`markdown_to_html` understands the subset the report and ``docs/*.md``
are written in: ATX headings (``#`` .. ``######``, each given an ``id`` for
the table of contents), paragraphs, ``-``/``*`` and ``1.`` lists whose items
may continue on indented lines, pipe tables, fenced code blocks, and inline
``code``, ``**bold**``, ``*emphasis*``, ``[links](href)`` and
``![images](src)``. Everything else is escaped text, so nothing in a scenario
description or an error message can inject markup.
"""
from __future__ import annotations

import html
import re

_HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")
_BULLET = re.compile(r"^\s{0,3}[-*]\s+(.*)$")
_NUMBERED = re.compile(r"^\s{0,3}\d+[.)]\s+(.*)$")
_TABLE_RULE = re.compile(r"^\s*\|?\s*:?-{3,}:?\s*(\|\s*:?-{3,}:?\s*)*\|?\s*$")
_INLINE = re.compile(r"(`+)(.+?)\1|!\[([^\]]*)\]\(([^)\s]+)\)|\[([^\]]+)\]\(([^)\s]+)\)"
                     r"|\*\*(?=\S)(.+?)(?<=\S)\*\*|\*(?=[^\s*])(.+?)(?<=[^\s*])\*")

STYLE = """
body { font-family: system-ui, sans-serif; max-width: 78rem; margin: 2rem auto; padding: 0 1.5rem;
       line-height: 1.45; color: #1d2330; }
h1, h2, h3, h4 { line-height: 1.2; } h2 { border-bottom: 1px solid #ccd; padding-bottom: .2rem; margin-top: 2.5rem; }
table { border-collapse: collapse; margin: .8rem 0; font-size: .9rem; }
th, td { border: 1px solid #ccd; padding: .25rem .55rem; text-align: left; vertical-align: top; }
th { background: #eef1f7; } tr:nth-child(even) td { background: #f8f9fc; }
code { background: #f1f2f6; padding: 0 .2rem; border-radius: 3px; font-size: .9em; }
pre { background: #f1f2f6; padding: .7rem; overflow-x: auto; }
img { max-width: min(100%, 38rem); border: 1px solid #dde; margin: .3rem .3rem .3rem 0; vertical-align: top; }
"""


def slug(text: str) -> str:
    """The anchor of a heading: lower case, runs of other characters as one ``-``."""
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"


def inline(text: str) -> str:
    """Escape ``text`` and render its inline markup."""
    out, pos = [], 0
    for m in _INLINE.finditer(text):
        out.append(html.escape(text[pos:m.start()]))
        code, alt, src, label, href, bold, em = m.group(2), m.group(3), m.group(4), m.group(5), m.group(6), \
            m.group(7), m.group(8)
        if code is not None:
            out.append(f"<code>{html.escape(code.strip())}</code>")
        elif src is not None:
            out.append(f'<img src="{html.escape(src)}" alt="{html.escape(alt)}" loading="lazy">')
        elif href is not None:
            out.append(f'<a href="{html.escape(href)}">{inline(label)}</a>')
        elif bold is not None:
            out.append(f"<strong>{inline(bold)}</strong>")
        else:
            out.append(f"<em>{inline(em)}</em>")
        pos = m.end()
    out.append(html.escape(text[pos:]))
    return "".join(out)


def _cells(row: str) -> list[str]:
    row = row.strip()
    row = row[1:] if row.startswith("|") else row
    row = row[:-1] if row.endswith("|") and not row.endswith("\\|") else row
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", row)]


def _table(lines: list[str]) -> str:
    head, body = _cells(lines[0]), [_cells(r) for r in lines[2:]]
    rows = ["<tr>" + "".join(f"<th>{inline(c)}</th>" for c in head) + "</tr>"]
    rows += ["<tr>" + "".join(f"<td>{inline(c)}</td>" for c in r) + "</tr>" for r in body]
    return "<table>\n" + "\n".join(rows) + "\n</table>"


def _list(items: list[str], tag: str) -> str:
    return f"<{tag}>\n" + "\n".join(f"<li>{inline(i)}</li>" for i in items) + f"\n</{tag}>"


def markdown_to_html(text: str) -> str:
    """The HTML body of the markdown ``text`` (see the module docstring for the subset)."""
    lines = text.splitlines()
    out: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        if not line.strip():
            i += 1
        elif line.lstrip().startswith("```"):
            j = i + 1
            while j < len(lines) and not lines[j].lstrip().startswith("```"):
                j += 1
            out.append("<pre><code>" + html.escape("\n".join(lines[i + 1:j])) + "</code></pre>")
            i = j + 1
        elif m := _HEADING.match(line):
            level, title = len(m.group(1)), m.group(2)
            out.append(f'<h{level} id="{slug(title)}">{inline(title)}</h{level}>')
            i += 1
        elif "|" in line and i + 1 < len(lines) and _TABLE_RULE.match(lines[i + 1]):
            j = i + 2
            while j < len(lines) and "|" in lines[j] and lines[j].strip():
                j += 1
            out.append(_table(lines[i:j]))
            i = j
        elif (bullet := _BULLET.match(line)) or _NUMBERED.match(line):
            pattern = _BULLET if bullet else _NUMBERED
            items: list[str] = []
            while i < len(lines) and lines[i].strip():
                m = pattern.match(lines[i])
                if m:
                    items.append(m.group(1))
                elif lines[i].startswith((" ", "\t")) and items:
                    items[-1] += " " + lines[i].strip()
                else:
                    break
                i += 1
            out.append(_list(items, "ul" if bullet else "ol"))
        else:
            j = i
            while j < len(lines) and lines[j].strip() and not (
                    _HEADING.match(lines[j]) or lines[j].lstrip().startswith("```")
                    or (j > i and (_BULLET.match(lines[j]) or _NUMBERED.match(lines[j])))):
                j += 1
            out.append("<p>" + inline(" ".join(s.strip() for s in lines[i:j])) + "</p>")
            i = j
    return "\n".join(out)


def html_page(title: str, markdown: str) -> str:
    """A complete HTML document of ``markdown`` with the report's style sheet."""
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>{html.escape(title)}"
            f"</title>\n<style>{STYLE}</style>\n</head>\n<body>\n{markdown_to_html(markdown)}\n</body>\n</html>\n")
