"""Render the lab handouts (``docs/labs/*.md``) as simple HTML pages in ``static/labs/``,
served by ``hri serve`` at ``/static/labs/`` (no CDN, no network, no dependency).

``python -m hri_labs.build_pages`` rewrites the pages; ``--check`` only reports
(exit code 1) when a page differs from what the handouts give; ``--out DIR`` writes
elsewhere. The Markdown understood is the subset the handouts use: headings, paragraphs,
fenced code blocks, ``-`` and ``1.`` lists, pipe tables, and inline code, bold, italics
and links (a link to ``labN.md`` becomes ``/static/labs/labN.html``).
"""

from __future__ import annotations

import argparse
import html
import re
from pathlib import Path

from hri_core.resources import shipped_dir

from . import DOCS_DIR, LABS

STATIC_LABS = shipped_dir("static") / "labs"
STYLE_SHEET = STATIC_LABS / "labs.css"  # hand-written; every page links it

_CODE = re.compile(r"`([^`]+)`")
_LINK = re.compile(r"\[([^\]]+)\]\(([^)\s]+)\)")
_BOLD = re.compile(r"\*\*(.+?)\*\*")
_EM = re.compile(r"(?<![\w*])\*(?![\s*])([^*]+?)(?<![\s*])\*(?![\w*])")
_LIST = re.compile(r"^(\s*)(?:[-*]|(\d+)\.)\s+(.*)$")


def _href(url: str) -> str:
    m = re.fullmatch(r"(lab\d+)\.md(#.*)?", url)
    if m:
        return f"/static/labs/{m.group(1)}.html{m.group(2) or ''}"
    if url in ("README.md", "./README.md"):
        return "/static/labs/"
    return url


def inline(text: str) -> str:
    """Inline Markdown → HTML (code spans are never formatted further)."""
    out = []
    pos = 0
    for m in _CODE.finditer(text):
        out.append(_inline_text(text[pos : m.start()]))
        out.append(f"<code>{html.escape(m.group(1), quote=False)}</code>")
        pos = m.end()
    out.append(_inline_text(text[pos:]))
    return "".join(out)


def _inline_text(text: str) -> str:
    s = html.escape(text, quote=False)
    s = _LINK.sub(lambda m: f'<a href="{html.escape(_href(m.group(2)))}">{m.group(1)}</a>', s)
    s = _BOLD.sub(r"<strong>\1</strong>", s)
    return _EM.sub(r"<em>\1</em>", s)


def _slug(text: str) -> str:
    s = re.sub(r"[^\w\s-]", "", text.lower())
    return re.sub(r"[\s_]+", "-", s).strip("-")


class PageError(ValueError):
    """Markdown that would not render as its author meant (names the file and line)."""


def md_to_html(md: str, source: str = "<handout>") -> tuple[str, str]:
    """(title, body HTML) of a handout. :class:`PageError` for a pipe table without a
    ``|---|`` row or with an empty header — in the handouts that is always a wrapped
    paragraph whose line happens to start with ``|`` (e.g. ``|f| < ...``)."""
    lines = md.splitlines()
    out: list[str] = []
    title = ""
    i = 0
    while i < len(lines):
        line = lines[i]
        if not line.strip():
            i += 1
            continue
        if line.startswith("```"):
            lang = line[3:].strip()
            i += 1
            code = []
            while i < len(lines) and not lines[i].startswith("```"):
                code.append(lines[i])
                i += 1
            i += 1
            cls = f' class="language-{lang}"' if lang else ""
            out.append(
                f"<pre><code{cls}>{html.escape(chr(10).join(code), quote=False)}</code></pre>"
            )
            continue
        m = re.match(r"^(#{1,4})\s+(.*)$", line)
        if m:
            level = len(m.group(1))
            text = m.group(2).strip()
            if level == 1 and not title:
                title = re.sub(r"[`*]", "", text)
            out.append(f'<h{level} id="{_slug(text)}">{inline(text)}</h{level}>')
            i += 1
            continue
        if line.lstrip().startswith("|"):
            rows = []
            start = i
            while i < len(lines) and lines[i].lstrip().startswith("|"):
                rows.append([c.strip() for c in lines[i].strip().strip("|").split("|")])
                i += 1
            sep = len(rows) >= 2 and all(re.fullmatch(r":?-+:?", c) for c in rows[1])
            if not sep or not any(rows[0]) or not all(rows[0]):
                raise PageError(
                    f"{source}:{start + 1}: {lines[start].strip()[:50]!r} renders as a table "
                    "with an empty header (no |---| row or an empty cell): reflow the "
                    "paragraph so no line starts with '|', or write a full table"
                )
            head, body = (
                rows[0],
                [r for r in rows[1:] if not all(re.fullmatch(r":?-+:?", c) for c in r)],
            )
            parts = [
                "<table>",
                "<thead><tr>" + "".join(f"<th>{inline(c)}</th>" for c in head) + "</tr></thead>",
                "<tbody>",
            ]
            parts += ["<tr>" + "".join(f"<td>{inline(c)}</td>" for c in r) + "</tr>" for r in body]
            parts.append("</tbody></table>")
            out.append("\n".join(parts))
            continue
        lm = _LIST.match(line)
        if lm and not lm.group(1):
            ordered = lm.group(2) is not None
            items: list[str] = []
            while i < len(lines):
                cur = lines[i]
                m2 = _LIST.match(cur)
                if m2 and not m2.group(1):
                    items.append(m2.group(3).strip())
                elif cur.startswith("  ") and cur.strip() and items:
                    items[-1] += " " + cur.strip()
                else:
                    break
                i += 1
            tag = "ol" if ordered else "ul"
            out.append(f"<{tag}>" + "".join(f"<li>{inline(it)}</li>" for it in items) + f"</{tag}>")
            continue
        para = []
        while i < len(lines) and lines[i].strip() and not lines[i].startswith(("```", "#", "|")):
            if _LIST.match(lines[i]) and not _LIST.match(lines[i]).group(1):  # type: ignore[union-attr]
                break
            para.append(lines[i].strip())
            i += 1
        out.append(f"<p>{inline(' '.join(para))}</p>")
    return title, "\n".join(out)


def page(title: str, body: str, source: str) -> str:
    nav = " · ".join(
        [
            '<a href="/">hri-intent</a>',
            '<a href="/static/labs/">all labs</a>',
            *(f'<a href="{lab.page}">lab {lab.number}</a>' for lab in LABS.values()),
        ]
    )
    return f"""<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{html.escape(title)} — hri-intent labs</title>
<link rel="stylesheet" href="/static/style.css">
<link rel="stylesheet" href="/static/labs/labs.css">
</head>
<body>
<main>
<nav class="labs">{nav}</nav>
{body}
<p class="muted small">Generated from <code>{source}</code> by
<code>hri_labs/build_pages.py</code>.</p>
</main>
</body>
</html>
"""


def render_all(docs: Path = DOCS_DIR) -> dict[str, str]:
    """File name in ``static/labs/`` → page text."""
    pages = {}
    for lab in LABS.values():
        src = docs / f"lab{lab.number}.md"
        title, body = md_to_html(src.read_text(encoding="utf-8"), f"docs/labs/lab{lab.number}.md")
        pages[f"lab{lab.number}.html"] = page(title, body, f"docs/labs/lab{lab.number}.md")
    title, body = md_to_html(
        (docs / "README.md").read_text(encoding="utf-8"), "docs/labs/README.md"
    )
    pages["index.html"] = page(title, body, "docs/labs/README.md")
    return pages


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m hri_labs.build_pages",
        description="Render docs/labs/*.md as HTML pages for /static/labs/.",
    )
    ap.add_argument("--out", default=str(STATIC_LABS), help="folder to write (default static/labs)")
    ap.add_argument("--check", action="store_true", help="only report pages that differ")
    args = ap.parse_args(argv)
    out = Path(args.out)
    try:
        pages = render_all()
    except PageError as exc:
        print(f"error: {exc}")
        return 2
    if args.check:
        stale = [
            n
            for n, text in pages.items()
            if not (out / n).is_file() or (out / n).read_text(encoding="utf-8") != text
        ]
        if stale:
            names = ", ".join(stale)
            print(f"out of date in {out}: {names} (run python -m hri_labs.build_pages)")
            return 1
        print(f"{len(pages)} pages in {out} match the handouts")
        return 0
    out.mkdir(parents=True, exist_ok=True)
    for name, text in pages.items():
        (out / name).write_text(text, encoding="utf-8")
    print(f"wrote {len(pages)} pages to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
