"""The handouts' navigation (:mod:`tools.handouts`): titles, leads and problems from a
notebook's headings, the table of contents, previous/next links and the index page."""

from __future__ import annotations

import html
import re

import nbformat

from .handout_render import PROBLEM, SLOT, Page, PageState
from .handout_search import SEARCH_CSS, SEARCH_HTML, SEARCH_JS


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
            out.append((text, _carry_prefix(probs)))
    return out


def _carry_prefix(items: list[str]) -> list[str]:
    """``["thesis §2.2", "§3.2"]`` -> ``["thesis §2.2", "thesis §3.2"]``: a bare ``§`` item
    takes the word of the item before it, so that the same section is one item wherever a
    heading names it (and sorts among its kind)."""
    out, word = [], ""
    for item in items:
        m = re.match(r"(\w+)\s+§", item)
        if m:
            word = m.group(1)
        elif item.startswith("§") and word:
            item = f"{word} {item}"
        out.append(item)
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


def nav_html(
    prev: str | None, nxt: str | None, edition: str, stem: str = "", search: bool = False
) -> str:
    left = f'<a rel="prev" href="{prev}">&larr; previous</a>' if prev else "<span></span>"
    right = f'<a rel="next" href="{nxt}">next &rarr;</a>' if nxt else "<span></span>"
    # the instructor page links to the student site; a student page links nowhere outside
    # its own site (tools.handouts.STUDENT_DIR): no way from it to a worked solution
    other = (
        f'<a class="other-edition" href="student/{stem}.student.html">student edition</a>'
        if edition == "instructor"
        else ""
    )
    switch = (
        f'{other}<a class="pdf" href="{stem}.{edition}.pdf">PDF (A4)</a>'
        f'<a class="pdf" href="{stem}.{edition}.letter.pdf">PDF (Letter)</a>'
        if stem
        else ""
    )
    return (
        f'<nav class="handout-nav" aria-label="handouts">{left}'
        f'<a href="index.html">all problem sets</a>{switch}'
        f"<strong>{html.escape(edition.capitalize())} edition</strong>{right}"
        f"{SEARCH_HTML if search else ''}</nav>"
    )


PRINT_EX = 76  # the printed line (A4 less the margins, a list's indent) in ex, for print_fit


def print_fit(container: str) -> str:
    """A display equation carries its width (its SVG's width or, numbered, its
    ``min-width``, in ex) as ``--mjx-w``: print shrinks an equation wider than its block to
    fit (CSS: ``100cqw / (W * 1ex)``, measured against the real line in the browser that
    prints). Where that CSS is not supported, one wider than :data:`PRINT_EX` gets the
    fixed ``--print-scale`` instead."""
    m = re.search(r'<svg[^>]*?(?:min-width:\s*([\d.]+)ex|width="([\d.]+)ex")', container)
    if not m:
        return container
    width = float(m.group(1) or m.group(2))
    var = f"--mjx-w: {width:.3f};"
    if width > PRINT_EX:
        var += f" --print-scale: {PRINT_EX / width:.3f};"
    head, sep, rest = container.partition(">")
    if 'style="' in head:
        head = head.replace('style="', f'style="{var} ', 1)
    else:
        head += f' style="{var}"'
    return head + sep + rest


TAGGED = re.compile(r'id="(eq-[^"]+)".*?<mlabeledtr><mtd><mtext>\(([^()]*)\)</mtext>', re.S)


def link_equations(body: str, math: list[str]) -> str:
    """The written equation numbers of the prose ("equation (5.2)") as links to the
    display equation tagged so on this page; a number no equation here has stays text."""
    ids: dict[str, str] = {}
    for out in math:
        for eid, tag in TAGGED.findall(out):
            ids.setdefault(tag, eid)

    def one(m: re.Match) -> str:
        eid = ids.get(m.group(1))
        return f'<a class="xref" href="#{eid}">({m.group(1)})</a>' if eid else f"({m.group(1)})"

    return re.sub(r'<a class="eqxref" data-tag="([^"]+)">\(\1\)</a>', one, body)


def finish(page: Page, typeset_page: dict, css: str, prev: str | None, nxt: str | None) -> str:
    """Put the SVGs in the slots, the font cache, MathJax's CSS and the navigation in."""
    math = typeset_page["math"]

    def fill(m: re.Match) -> str:
        i = int(m.group(1))
        tex, display, where = page.state.math[i]
        if math[i] is None:
            tag = "pre" if display else "code"
            return f'<{tag} class="tex-error">{html.escape(tex)}</{tag}>'
        out = math[i].replace("<mjx-container ", f'<mjx-container data-where="{where}" ', 1)
        return print_fit(out) if display else out

    body = link_equations(page.html, [m for m in math if m])
    # a "section N" with no section N on this page is no link
    body = re.sub(
        r'<a class="xref" href="#(sec-\d+)">(.*?)</a>',
        lambda m: m.group(0) if m.group(1) in page.state.ids else m.group(2),
        body,
    )
    nav = nav_html(prev, nxt, page.edition, page.stem)
    if "<!--handout-toc-->" not in body:  # the first cell is not markdown: after the nav
        body = body.replace("<!--handout-nav-->", "<!--handout-nav--><!--handout-toc-->", 1)
    body = body.replace("<!--handout-toc-->", toc_html(page.state), 1)
    top = nav_html(prev, nxt, page.edition, page.stem, search=True)
    body = body.replace("<!--handout-nav-->", top, 1).replace("<!--handout-nav-->", nav)
    body = body.replace("<!--handout-search-js-->", SEARCH_JS, 1)
    body = body.replace("<!--handout-mathjax-css-->", f"<style>{css}{SEARCH_CSS}</style>", 1)
    body = body.replace("<!--handout-mathjax-defs-->", typeset_page["defs"], 1)
    return SLOT.sub(fill, body)


def _natural(item: str) -> list:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", item)]


def problem_links(row: dict) -> str:
    """The problems of one notebook, in order, each a link to its place on the page:
    ``P22`` to the anchor ``#P22``, ``thesis §4`` to the first section naming it."""
    numbers = [p for p in row["problems"] if PROBLEM.fullmatch(p)]
    others = sorted((p for p in row["problems"] if not PROBLEM.fullmatch(p)), key=_natural)
    links = [f'<a href="{row["page"]}#{p}">{html.escape(p)}</a>' for p in numbers]
    prefix = ""
    for item in others:
        target = row.get("sections", {}).get(item)
        label = item
        m = re.match(r"(\w+)\s+(§.*)", item)
        if m and m.group(1) == prefix:
            label = m.group(2)  # "thesis §3, §4, §5.1": the word once
        elif m:
            prefix = m.group(1)
        text = html.escape(label)
        links.append(f'<a href="{row["page"]}#{target}">{text}</a>' if target else text)
    return ", ".join(links)


INDEX_CSS = """
 :root { --handout-width: 60rem; }
 body { font: 15px/1.5 system-ui, -apple-system, "Segoe UI", Helvetica, Arial, sans-serif;
        color: #1f1f1f; margin: 0; }
 main { max-width: var(--handout-width); margin: 0 auto; padding: 0 16px 2em; }
 .handout-nav { font-size: 14px; padding: 8px 16px; background: #eef3f8;
                border-bottom: 1px solid #c8d3de; display: flex; gap: 1.5em; flex-wrap: wrap;
                align-items: center; justify-content: space-between; }
 h1 { font-size: 1.9em; margin: 0.6em 0 0.3em; }
 ol.problem-sets { list-style: none; padding: 0; margin: 1em 0; }
 ol.problem-sets li { border-top: 1px solid #dde3ea; padding: 10px 0; display: grid;
                      grid-template-columns: 2.4em 1fr; column-gap: 0.6em; }
 .num { font-weight: bold; color: #555; font-size: 1.2em; }
 .title { font-weight: bold; font-size: 1.08em; }
 .summary { color: #333; margin: 2px 0; }
 .problems, .editions { font-size: 14px; color: #333; }
 .label { color: #666; }
 a { color: #1a5aa6; }
 @media (max-width: 480px) { ol.problem-sets li { grid-template-columns: 1fr; } }
"""


INTRO = """<p>Course workbook handouts. The <em>instructor</em> edition is the worked solution
with its checked answers; the <em>student</em> edition (the folder <code>student/</code>, a
site of its own to hand out) is the problem sheet: the problems, the given code and
figures, and a stub wherever a solution goes. Each page has PDFs for printing on A4 or
Letter paper.</p>"""
STUDENT_INTRO = """<p>Course workbook problem sheets: the problems, the given code and figures, and
a stub wherever your solution goes. Each page has PDFs for printing on A4 or Letter
paper.</p>"""


def index_page(rows: list[dict], edition: str = "instructor") -> str:
    """The index of one site: the instructor site lists both editions of each problem
    set; the student site (``edition="student"``) its own pages only."""
    items = []
    for r in rows:
        title = re.sub(r"^\d+\s*·\s*", "", r["title"])  # the number is shown once
        eds = " · ".join(
            f'<a href="{r[ed]}">{ed}</a> (PDF <a href="{r[ed + "_pdf"]}">A4</a>, '
            f'<a href="{r[ed + "_letter_pdf"]}">Letter</a>)'
            for ed in ("instructor", "student")
            if ed in r
        )
        items.append(
            f'<li><span class="num">{html.escape(r["stem"][:2])}</span><div>'
            f'<a class="title" href="{r["page"]}">{html.escape(title)}</a>'
            f'<div class="summary">{html.escape(r["summary"])}</div>'
            f'<div class="problems"><span class="label">Problems:</span> {problem_links(r)}</div>'
            f'<div class="editions"><span class="label">Editions:</span> {eds}</div></div></li>'
        )
    body = "\n".join(items)
    about = INTRO if edition == "instructor" else STUDENT_INTRO
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1.0">
<title>Maneuvering and control of marine vehicles - handouts</title>
<style>{INDEX_CSS}{SEARCH_CSS}</style></head>
<body>
<nav class="handout-nav" aria-label="handouts"><strong>Handouts</strong>{SEARCH_HTML}</nav>
<main>
<h1>Maneuvering and control of marine vehicles</h1>
{about}
<ol class="problem-sets">
{body}
</ol>
</main>
{SEARCH_JS}
</body></html>
"""
