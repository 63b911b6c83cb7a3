"""The handouts' navigation (:mod:`tools.handouts`): titles, leads and problems from a
notebook's headings, the table of contents, previous/next links and the index page."""

from __future__ import annotations

import html
import re

import nbformat

from .handout_render import PROBLEM, SLOT, Page, PageState


# --- titles, leads, problems --------------------------------------------------------
def lead_of(nb: nbformat.NotebookNode, stem: str) -> dict:
    """Title, bold lead and one-sentence summary from the first markdown cell."""
    first = next((c.source for c in nb.cells if c.cell_type == "markdown"), "")
    m = re.search(r"^#\s+(.+)$", first, flags=re.M)
    title = m.group(1).strip() if m else stem
    paras = [p.strip() for p in re.split(r"\n\s*\n", first) if p.strip()]
    paras = [p for p in paras if not p.startswith("#")]
    lead, summary = "", ""
    if paras:
        m = re.match(r"\*\*(.+?)\*\*\s*(.*)", paras[0], flags=re.S)
        if m and m.group(1).rstrip().endswith((".", ":")):  # **Problems P22 and P26.**
            lead, rest = m.group(1).strip(), m.group(2)
        else:  # not (yet) the convention: the paragraph's first sentence
            rest = paras[0]
        rest = " ".join(re.sub(r"\*\*|__|(?<!\w)[*_](?!\s)|(?<!\s)[*_](?!\w)|`", "", rest).split())
        sentence = re.match(r"(.+?[.!?])(\s|$)", rest)
        summary = sentence.group(1) if sentence else rest
    return {"title": title, "lead": lead, "summary": summary}


def sections_of(nb: nbformat.NotebookNode) -> list[tuple[str, list[str]]]:
    """``## N. Title (P22, P26)`` headings: (title, problems) in order."""
    out = []
    for cell in nb.cells:
        if cell.cell_type != "markdown":
            continue
        for line in cell.source.splitlines():
            m = re.match(r"^##\s+(.+?)\s*$", line)
            if not m:
                continue
            text = m.group(1)
            pm = re.search(r"\(([^()]*)\)\s*$", text)
            probs = [p.strip() for p in pm.group(1).split(",")] if pm else []
            if pm and not any(PROBLEM.search(p) or "thesis" in p for p in probs):
                probs = []
            out.append((text, probs))
    return out


def problems_of(nb: nbformat.NotebookNode) -> list[str]:
    """The problems a notebook covers, from its section headings: the lists ``(P22, P26)``
    that end ``##`` headings (``P31 to P34`` a range, ``P26.4-6`` counts as P26); failing
    those (a notebook not yet in the convention), the problem numbers its ``#`` and ``##``
    headings name. Problem numbers in increasing order, then other items (``thesis §3``)."""
    numbers: set[int] = set()
    others: list[str] = []
    for _, probs in sections_of(nb):
        for item in probs:
            r = re.fullmatch(r"P(\d+)\s+to\s+P(\d+)", item)
            if r:
                numbers.update(range(int(r.group(1)), int(r.group(2)) + 1))
            elif PROBLEM.match(item):
                numbers.update(int(m.group(1)) for m in PROBLEM.finditer(item))
            elif item not in others:
                others.append(item)
    if not numbers and not others:
        for cell in nb.cells:
            if cell.cell_type != "markdown":
                continue
            for line in cell.source.splitlines():
                if re.match(r"^##?\s", line):
                    r = re.search(r"P(\d+)\s+to\s+P(\d+)", line)
                    if r:
                        numbers.update(range(int(r.group(1)), int(r.group(2)) + 1))
                    numbers.update(int(m.group(1)) for m in PROBLEM.finditer(line))
    return [f"P{n}" for n in sorted(numbers)] + others


def toc_html(state: PageState) -> str:
    items = [(hid, text) for level, hid, text in state.headings if level == 2]
    if not items:
        return ""
    lis = "\n".join(f'<li><a href="#{hid}">{text}</a></li>' for hid, text in items)
    return (
        f'<nav class="handout-toc" aria-label="contents"><h2>Contents</h2><ol>\n{lis}\n</ol></nav>'
    )


def nav_html(prev: str | None, nxt: str | None, edition: str) -> str:
    left = f'<a rel="prev" href="{prev}">&larr; previous</a>' if prev else "<span></span>"
    right = f'<a rel="next" href="{nxt}">next &rarr;</a>' if nxt else "<span></span>"
    return (
        f'<nav class="handout-nav" aria-label="handouts">{left}'
        f'<a href="index.html">all problem sets</a>'
        f"<strong>{html.escape(edition.capitalize())} edition</strong>{right}</nav>"
    )


def finish(page: Page, typeset_page: dict, css: str, prev: str | None, nxt: str | None) -> str:
    """Put the SVGs in the slots, the font cache, MathJax's CSS and the navigation in."""
    math = typeset_page["math"]

    def fill(m: re.Match) -> str:
        i = int(m.group(1))
        tex, display, where = page.state.math[i]
        if math[i] is None:
            tag = "pre" if display else "code"
            return f'<{tag} class="tex-error">{html.escape(tex)}</{tag}>'
        return math[i].replace("<mjx-container ", f'<mjx-container data-where="{where}" ', 1)

    body = page.html
    nav = nav_html(prev, nxt, page.edition)
    if "<!--handout-toc-->" not in body:  # the first cell is not markdown: after the nav
        body = body.replace("<!--handout-nav-->", "<!--handout-nav--><!--handout-toc-->", 1)
    body = body.replace("<!--handout-toc-->", toc_html(page.state), 1)
    body = body.replace("<!--handout-nav-->", nav)
    body = body.replace("<!--handout-mathjax-css-->", f"<style>{css}</style>", 1)
    body = body.replace("<!--handout-mathjax-defs-->", typeset_page["defs"], 1)
    return SLOT.sub(fill, body)


def index_page(rows: list[dict]) -> str:
    items = []
    for r in rows:
        probs = []
        for p in r["problems"]:
            m = PROBLEM.fullmatch(p)
            if m:
                probs.append(f'<a href="{r["instructor"]}#{p}">{html.escape(p)}</a>')
            else:
                probs.append(html.escape(p))
        items.append(
            f'<tr><td class="stem">{html.escape(r["stem"][:2])}</td>'
            f'<td class="title"><a href="{r["instructor"]}">'
            f"<strong>{html.escape(r['title'])}</strong></a>"
            f'<div class="summary">{html.escape(r["summary"])}</div></td>'
            f'<td class="problems">{", ".join(probs)}</td>'
            f'<td><a href="{r["instructor"]}">instructor</a> '
            f'(<a href="{r["instructor_pdf"]}">PDF</a>)<br>'
            f'<a href="{r["student"]}">student</a> (<a href="{r["student_pdf"]}">PDF</a>)</td></tr>'
        )
    body = "\n".join(items)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>Maneuvering and control of marine vehicles - handouts</title>
<style>
 body {{ font: 15px/1.5 sans-serif; max-width: 64em; margin: 2em auto; padding: 0 1em; }}
 table {{ border-collapse: collapse; width: 100%; }}
 td, th {{ border-bottom: 1px solid #ddd; padding: 8px 10px; text-align: left;
           vertical-align: top; }}
 td.stem {{ font-weight: bold; color: #555; }}
 td.problems {{ max-width: 16em; }}
 td.title {{ min-width: 22em; }}
 .summary {{ color: #333; font-size: 14px; margin-top: 2px; }}
</style></head>
<body>
<h1>Maneuvering and control of marine vehicles</h1>
<p>Course workbook handouts. The <em>instructor</em> edition has the worked solutions and
their checked answers; the <em>student</em> edition has the problems, the given code and
a stub wherever a solution goes. Each page has a PDF for printing (A4 or Letter).</p>
<table><thead><tr><th>#</th><th>problem set</th><th>problems</th><th>editions</th></tr></thead>
<tbody>
{body}
</tbody></table>
</body></html>
"""
