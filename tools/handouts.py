"""Build the handouts (``make handouts``): HTML and PDF, instructor and student editions.

For every notebook, ``build/handouts/`` gets ``NN_x.instructor.html``, ``NN_x.student.html``
(solutions stubbed, solution cells and outputs removed; see :mod:`tools.student`), a PDF of
each, and ``index.html`` listing the problem sets with the problems each covers.

1. **Execute** each notebook (nbclient, two at a time on two cores), then, in the same
   kernel, call :func:`course_lib.notebook.slider_frames` to render every position of the
   sliders that ``handout_slider`` recorded.
2. **Render** each edition with nbconvert (template ``tools/templates/offline``): every
   ``$…$``, ``$$…$$`` and LaTeX environment in markdown, and every LaTeX output, is
   typeset to SVG at build time by MathJax 3 under node (``tools/mathjax``, installed with
   ``npm ci`` from the committed lock file); a table of contents, previous/next links and
   an anchor per problem (``#P26``) are added; after each ``handout_slider`` figure an
   offline player (a range input over the precomputed frames) is embedded.
3. **Print** each page to PDF with Debian's chromium driven by Playwright (no browser
   download); without chromium the HTML is still written and the PDFs are reported as
   skipped.

The pages load nothing from the network: no CDN script, font or stylesheet.
"""

from __future__ import annotations

import html
import json
import os
import queue
import re
import shutil
import subprocess
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

import nbformat
from jinja2 import pass_context
from nbconvert import HTMLExporter
from nbconvert.filters.markdown_mistune import IPythonRenderer, MarkdownWithMath

from .nbtools import BUILD, ROOT, normalise, notebooks, read
from .nbtools import execute as run_notebook
from .student import student_notebook

OUT = BUILD / "handouts"
TEMPLATES = ROOT / "tools" / "templates"
MATHJAX = ROOT / "tools" / "mathjax"
CHROMIUM = "/usr/bin/chromium"
FA_LINK = re.compile(r"<link[^>]+font-awesome[^>]*>", re.I)
PROBLEM = re.compile(r"\bP(\d+)(?:\.(\d+))?\b")
SLIDER_META = "handout_slider"
FRAMES_MIME = "application/x-handout-slider-frames+json"
SLOT = re.compile(r'<mjx-slot data-i="(\d+)"></mjx-slot>')
EDITIONS = ("instructor", "student")
# The printed page: the intersection of A4 (210 x 297 mm) and Letter (215.9 x 279.4 mm),
# less a hair for chromium's rounding to whole CSS pixels, so a PDF prints at 100 % on
# either paper with nothing cut off.
PAPER = {"width": "209.5mm", "height": "279mm"}
PDF_MARGIN = {"top": "14mm", "bottom": "16mm", "left": "14mm", "right": "14mm"}
CHROMIUM_FLAGS = [
    "--no-sandbox",
    "--headless=new",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


# --- 1. execution and slider frames ------------------------------------------------------
FRAMES_CELL = f"""\
import json as _json, time as _time
from IPython.display import display as _display
from course_lib.notebook import slider_frames as _slider_frames
_t0 = _time.perf_counter()
_frames = _slider_frames()
_frames = {{"sliders": _frames, "seconds": _time.perf_counter() - _t0}}
_display({{"{FRAMES_MIME}": _json.dumps(_frames)}}, raw=True)
"""


class NotebookFailed(RuntimeError):
    """A notebook raised while the handout build executed it."""


def execute(
    path: Path, timeout: int | None = None
) -> tuple[nbformat.NotebookNode, list[dict], float]:
    """Run ``path`` top to bottom in a fresh kernel; then render its sliders' frames there.

    ``timeout``: the time limit of one cell, s (default :func:`tools.nbtools.cell_timeout`);
    a cell that times out, or a kernel that dies, runs the notebook once more (see
    :func:`tools.nbtools.execute`). Returns the executed, normalised notebook (widget
    views dropped), the frames of every ``handout_slider`` in call order, and the wall
    time in seconds.
    """
    from nbclient.exceptions import CellExecutionError

    t0 = time.perf_counter()
    source = read(path)
    source.cells.append(nbformat.v4.new_code_cell(FRAMES_CELL))
    try:
        nb = run_notebook(source, path.parent, name=path.name, timeout=timeout)
    except CellExecutionError as exc:
        raise NotebookFailed(f"{path.name}: {exc.ename}: {exc.evalue}") from None
    last = nb.cells.pop()
    frames: list[dict] = []
    for out in last.outputs:
        if FRAMES_MIME in out.get("data", {}):
            got = json.loads(out["data"][FRAMES_MIME])
            frames = got["sliders"]
            if frames:
                n = sum(len(f["frames"]) for f in frames)
                print(f"{path.stem}: {n} slider frames in {got['seconds']:.1f} s", flush=True)
    return normalise(nb), frames, time.perf_counter() - t0


def _execute_job(path: str) -> tuple[str, list[dict], float]:
    nb, frames, seconds = execute(Path(path))
    return nbformat.writes(nb), frames, seconds


# --- 2. math: MathJax under node -------------------------------------------------------
class MathJaxMissing(RuntimeError):
    pass


def ensure_mathjax() -> Path:
    """The MathJax install of ``tools/mathjax`` (``npm ci`` from the lock file if needed,
    the same stamp as the Makefile's; a file lock keeps parallel test workers apart)."""
    import fcntl

    if shutil.which("node") is None:
        raise MathJaxMissing(
            "node not found: the handouts typeset their math with MathJax under node "
            "(install Debian's nodejs and npm)"
        )
    stamp = MATHJAX / "node_modules" / ".installed"
    sources = [MATHJAX / "package.json", MATHJAX / "package-lock.json"]

    def fresh() -> bool:
        return stamp.exists() and all(stamp.stat().st_mtime >= s.stat().st_mtime for s in sources)

    if not fresh():
        with open(MATHJAX / ".npm-ci.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            if not fresh():
                npm = shutil.which("npm")
                if npm is None:
                    raise MathJaxMissing("npm not found: cannot install MathJax (tools/mathjax)")
                cmd = [npm, "ci", "--no-audit", "--no-fund", "--loglevel=error"]
                subprocess.run(cmd, cwd=MATHJAX, check=True)
                stamp.touch()
    return MATHJAX / "tex2svg.js"


def typeset(pages: list[list[tuple[str, bool]]]) -> dict:
    """TeX to SVG for every page at once: ``{"css", "pages": [{"math", "defs", "errors"}]}``."""
    script = ensure_mathjax()
    request = json.dumps({"pages": [[[t, bool(d)] for t, d in p] for p in pages]})
    r = subprocess.run(
        ["node", str(script)],
        input=request,
        capture_output=True,
        text=True,
        encoding="utf-8",
        check=False,
    )
    if r.returncode != 0:
        raise RuntimeError(f"MathJax (tools/mathjax/tex2svg.js) failed:\n{r.stderr}")
    return json.loads(r.stdout)


# --- 2. rendering ------------------------------------------------------------------------
@dataclass
class PageState:
    """What one page's markdown rendering collects: math, sections and problem anchors."""

    math: list[tuple[str, bool, str]] = field(default_factory=list)  # (tex, display, where)
    headings: list[tuple[int, str, str]] = field(default_factory=list)  # (level, id, html)
    anchored: set[str] = field(default_factory=set)
    ids: set[str] = field(default_factory=set)

    def slot(self, tex: str, display: bool, where: str = "markdown") -> str:
        self.math.append((tex.strip(), display, where))
        return f'<mjx-slot data-i="{len(self.math) - 1}"></mjx-slot>'

    def unique_id(self, base: str) -> str:
        base = base or "section"
        new, n = base, 1
        while new in self.ids:
            n += 1
            new = f"{base}-{n}"
        self.ids.add(new)
        return new

    def problem_anchors(self, text: str) -> str:
        """Empty anchors for the problems that ``text`` names first on this page."""
        out = []
        for m in PROBLEM.finditer(text):
            pid = f"P{m.group(1)}"
            if pid not in self.anchored:
                self.anchored.add(pid)
                self.ids.add(pid)
                out.append(f'<a class="problem-anchor" id="{pid}"></a>')
        return "".join(out)


def plain_text(fragment: str) -> str:
    return html.unescape(re.sub(r"<[^>]+>", "", fragment)).strip()


def slug(text: str) -> str:
    text = re.sub(r"[^\w\s.\-]", "", plain_text(text)).strip()
    return re.sub(r"\s+", "-", text)[:80]


class HandoutRenderer(IPythonRenderer):
    """nbconvert's markdown renderer with math to MathJax slots, ids and problem anchors."""

    def __init__(self, state: PageState, **kw):
        super().__init__(**kw)
        self.state = state

    def block_math(self, body: str) -> str:
        return self.state.slot(body, True)

    def inline_math(self, body: str) -> str:
        return self.state.slot(body, False)

    def latex_environment(self, name: str, body: str) -> str:
        return self.state.slot(f"\\begin{{{name}}}{body}\\end{{{name}}}", True)

    def heading(self, text: str, level: int, **attrs) -> str:
        hid = self.state.unique_id(slug(SLOT.sub("", text)))
        self.state.headings.append((level, hid, text))
        anchors = self.state.problem_anchors(plain_text(SLOT.sub("", text)))
        link = f'<a class="anchor-link" href="#{hid}">¶</a>'
        return f'<h{level} id="{hid}">{anchors}{text}{link}</h{level}>\n'

    def strong(self, text: str) -> str:
        label = plain_text(text)
        m = re.fullmatch(r"P\d+(?:\.\d+)*[.:]?", label)
        if not m:
            return super().strong(text)
        lid = label.rstrip(".:")
        anchors = self.state.problem_anchors(lid)
        attr = f' id="{lid}"' if lid not in self.state.ids else ""
        self.state.ids.add(lid)
        return f"{anchors}<strong{attr}>{text}</strong>"


class HandoutExporter(HTMLExporter):
    """One page: the markdown of every cell goes through :class:`HandoutRenderer`."""

    def __init__(self, state: PageState, **kw):
        super().__init__(**kw)
        self.state = state

    @pass_context
    def markdown2html(self, context, source):  # type: ignore[override]
        cell = context.get("cell", {})
        renderer = HandoutRenderer(
            self.state,
            escape=False,
            attachments=cell.get("attachments", {}),
            embed_images=True,
            anchor_link_text=self.anchor_link_text,
            exclude_anchor_links=self.exclude_anchor_links,
        )
        return MarkdownWithMath(renderer=renderer).render(source)


def latex_outputs(nb: nbformat.NotebookNode, state: PageState) -> None:
    """Rich LaTeX outputs (sympy) get a typeset text/html twin; CDN links are dropped."""
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            data = out.get("data", {})
            if "text/latex" in data and "text/html" not in data:
                tex = data["text/latex"].strip()
                m = re.fullmatch(r"\$\$?(.*?)\$?\$", tex, flags=re.S)
                slot = state.slot(m.group(1) if m else tex, True, "output")
                data["text/html"] = f'<div class="latex-output">{slot}</div>'
            if "text/html" in data:
                data["text/html"] = FA_LINK.sub("", data["text/html"])


def value_label(v: float) -> str:
    return f"{v:.4g}"


def player_html(slider: dict, index: int) -> str:
    """The offline player: a range input over the precomputed frames and a value label."""
    values = slider["values"]
    start = min(range(len(values)), key=lambda i: abs(values[i] - slider["value"]))
    data = {"labels": [value_label(v) for v in values], "frames": slider["frames"]}
    name = html.escape(slider["label"])
    blob = json.dumps(data).replace("</", "<\\/")
    return (
        f'<div class="handout-player" id="slider-{index + 1}" data-name="{name}">'
        f'<div class="handout-player-controls"><label>{name} '
        f'<input type="range" min="0" max="{len(values) - 1}" step="1" value="{start}" '
        f'aria-label="{name}"></label> = <output>{value_label(values[start])}</output>'
        f'<span class="handout-player-note">{len(values)} precomputed positions, '
        f"{value_label(values[0])} to {value_label(values[-1])}</span></div>"
        f'<img alt="{name} = {value_label(values[start])}" '
        f'src="data:image/png;base64,{slider["frames"][start]}">'
        f'<script type="application/json" class="handout-frames">{blob}</script></div>'
    )


def add_players(nb: nbformat.NotebookNode, sliders: list[dict]) -> int:
    """After each ``handout_slider`` figure that the edition keeps, put its player."""
    added = 0
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        new = []
        for out in cell.get("outputs", []):
            new.append(out)
            tag = out.get("metadata", {}).get(SLIDER_META)
            if tag is None or "image/png" not in out.get("data", {}):
                continue
            i = tag.get("index")
            if not isinstance(i, int) or not 0 <= i < len(sliders):
                raise ValueError(f"handout_slider output names slider {i!r}: no such frames")
            if sliders[i]["name"] != tag.get("name"):
                raise ValueError(f"slider {i} is {sliders[i]['name']!r}, the figure says {tag}")
            new.append(
                nbformat.v4.new_output(
                    "display_data", data={"text/html": player_html(sliders[i], i)}
                )
            )
            added += 1
        cell.outputs = new
    return added


@dataclass
class Page:
    stem: str
    edition: str
    title: str
    html: str
    state: PageState
    players: int

    @property
    def name(self) -> str:
        return f"{self.stem}.{self.edition}.html"


def render(nb: nbformat.NotebookNode, stem: str, edition: str, sliders: list[dict]) -> Page:
    """One edition of one notebook as HTML with its math still in slots."""
    nb = nbformat.from_dict(json.loads(json.dumps(nb)))
    nb.metadata.pop("widgets", None)
    state = PageState()
    latex_outputs(nb, state)
    players = add_players(nb, sliders)
    title = lead_of(nb, stem)["title"]
    ex = HandoutExporter(state, template_name="offline", extra_template_basedirs=[str(TEMPLATES)])
    ex.embed_images = True
    body, _ = ex.from_notebook_node(
        nb, resources={"edition": edition.capitalize(), "metadata": {"name": title}}
    )
    return Page(stem, edition, title, body, state, players)


# --- navigation --------------------------------------------------------------------------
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


# --- 3. PDF -------------------------------------------------------------------------------
def footer_template(title: str, edition: str) -> str:
    t = html.escape(f"{title} — {edition} edition")
    return (
        '<div style="font: 8px sans-serif; color: #555; width: 100%; padding: 0 14mm; '
        'display: flex; justify-content: space-between;">'
        f'<span>{t}</span><span>page <span class="pageNumber"></span> of '
        '<span class="totalPages"></span></span></div>'
    )


class PdfPrinter:
    """Prints pages to PDF in its own thread: one chromium (Playwright's sync API, which
    refuses to start inside a running asyncio loop, has none there) for the whole build."""

    def __init__(self) -> None:
        self.jobs: queue.Queue = queue.Queue()
        self.written: list[Path] = []
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, name="pdf-printer", daemon=True)
        self.thread.start()

    def submit(self, src: Path, title: str, edition: str) -> None:
        self.jobs.put((src, title, edition))

    def close(self) -> list[Path]:
        self.jobs.put(None)
        self.thread.join()
        if self.error is not None:
            raise RuntimeError(f"printing the PDFs failed: {self.error}") from self.error
        return self.written

    def _run(self) -> None:
        try:
            from playwright.sync_api import sync_playwright

            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS)
                try:
                    ctx = browser.new_context()
                    ctx.route("**/*", _offline_route)
                    page = ctx.new_page()
                    while (job := self.jobs.get()) is not None:
                        self.written.append(print_pdf(page, *job))
                finally:
                    browser.close()
        except BaseException as exc:  # reported by close()
            self.error = exc
            while self.jobs.get() is not None:  # let close() finish
                pass


def _offline_route(route) -> None:
    if route.request.url.startswith(("file:", "data:", "blob:")):
        route.continue_()
    else:
        route.abort()


def print_pdf(page, src: Path, title: str, edition: str) -> Path:
    """Print one HTML page to the PDF beside it."""
    page.goto(src.as_uri(), wait_until="load")
    pdf = src.with_suffix(".pdf")
    page.pdf(
        path=str(pdf),
        **PAPER,
        margin=PDF_MARGIN,
        print_background=True,
        display_header_footer=True,
        header_template="<span></span>",
        footer_template=footer_template(title, edition),
    )
    return pdf


def screenshots(site: Path, shots: Path) -> list[Path]:
    """PNGs of every page of ``site``: the top of each HTML page, the whole page, and every
    PDF page (pdftoppm), for a person to look at."""
    shots.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    htmls = sorted(site.glob("*.html"))
    if Path(CHROMIUM).exists():
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(max_workers=1) as pool:
            written += pool.submit(_html_shots, htmls, shots).result()
    pdftoppm = shutil.which("pdftoppm")
    for pdf in sorted(site.glob("*.pdf")) if pdftoppm else []:
        (shots / "pdf").mkdir(exist_ok=True)
        prefix = shots / "pdf" / pdf.stem
        subprocess.run([pdftoppm, "-r", "45", "-png", str(pdf), str(prefix)], check=True)
        written += sorted((shots / "pdf").glob(f"{pdf.stem}-*.png"))
    return written


def _html_shots(htmls: list[Path], shots: Path) -> list[Path]:
    from playwright.sync_api import sync_playwright

    written = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS)
        try:
            page = browser.new_page(viewport={"width": 1100, "height": 900})
            for src in htmls:
                page.goto(src.as_uri(), wait_until="load")
                top, full = shots / f"{src.stem}.png", shots / f"{src.stem}.full.png"
                page.screenshot(path=str(top))
                page.screenshot(path=str(full), full_page=True)
                written += [top, full]
        finally:
            browser.close()
    return written


# --- the build ----------------------------------------------------------------------------
def neighbours(paths: list[Path], stem: str, edition: str) -> tuple[str | None, str | None]:
    """The previous and next pages of the same edition (in file order)."""
    stems = [p.stem for p in paths]
    k = stems.index(stem)
    prev = f"{stems[k - 1]}.{edition}.html" if k > 0 else None
    nxt = f"{stems[k + 1]}.{edition}.html" if k + 1 < len(stems) else None
    return prev, nxt


def write_notebook_pages(
    path: Path, nb: nbformat.NotebookNode, sliders: list[dict], paths: list[Path], out: Path, log
) -> tuple[list[Page], list[Path], int]:
    """Both editions of one executed notebook: render, typeset, navigate, write."""
    stem = path.stem
    pages = [
        render(nb, stem, "instructor", sliders),
        render(student_notebook(nb, path.name), stem, "student", sliders),
    ]
    mj = typeset([[(t, d) for t, d, _ in p.state.math] for p in pages])
    written, errors = [], 0
    for page, typeset_page in zip(pages, mj["pages"], strict=True):
        for j, msg in typeset_page["errors"]:
            log(f"{page.name}: TeX error in {page.state.math[j][0]!r}: {msg}")
            errors += 1
        prev, nxt = neighbours(paths, stem, page.edition)
        target = out / page.name
        target.write_text(finish(page, typeset_page, mj["css"], prev, nxt), encoding="utf-8")
        written.append(target)
    return pages, written, errors


def index_row(path: Path, nb: nbformat.NotebookNode) -> dict:
    info = lead_of(nb, path.stem)
    return {
        "stem": path.stem,
        "title": info["title"],
        "summary": info["summary"],
        "problems": problems_of(nb),
        **{ed: f"{path.stem}.{ed}.html" for ed in EDITIONS},
        **{f"{ed}_pdf": f"{path.stem}.{ed}.pdf" for ed in EDITIONS},
    }


def build(
    out: Path = OUT,
    sources: list[Path] | None = None,
    *,
    pdf: bool = True,
    jobs: int = 2,
    log=print,
) -> list[Path]:
    """Execute, render, typeset and print every notebook; returns the files written.

    A pipeline: ``jobs`` notebooks execute at a time in their own kernels while the pages
    of those already done are rendered here and printed to PDF by a chromium thread.
    """
    out.mkdir(parents=True, exist_ok=True)
    paths = list(sources) if sources is not None else notebooks()
    t0 = time.perf_counter()
    ensure_mathjax()
    printer = PdfPrinter() if pdf and Path(CHROMIUM).exists() else None
    rows: dict[Path, dict] = {}
    written: list[Path] = []
    errors = n_math = n_players = 0

    def done(path: Path, nb: nbformat.NotebookNode, sliders: list[dict], seconds: float) -> None:
        nonlocal errors, n_math, n_players
        pages, files, errs = write_notebook_pages(path, nb, sliders, paths, out, log)
        errors += errs
        n_math += sum(len(p.state.math) for p in pages)
        n_players += sum(p.players for p in pages)
        written.extend(files)
        rows[path] = index_row(path, nb)
        log(f"{path.stem}: executed in {seconds:.1f} s, {len(sliders)} sliders, pages written")
        if printer is not None:
            for page, target in zip(pages, files, strict=True):
                printer.submit(target, page.title, page.edition.capitalize())

    try:
        if jobs <= 1 or len(paths) <= 1:
            for path in paths:
                done(path, *execute(path))
        else:
            # the longest notebooks first, so that the workers finish together
            order = sorted(paths, key=lambda p: -p.stat().st_size)
            with ProcessPoolExecutor(max_workers=jobs) as pool:
                futures = {pool.submit(_execute_job, str(p)): p for p in order}
                for fut in as_completed(futures):
                    text, sliders, seconds = fut.result()
                    done(futures[fut], nbformat.reads(text, as_version=4), sliders, seconds)
    finally:
        pdfs = printer.close() if printer is not None else []
    (out / "index.html").write_text(index_page([rows[p] for p in paths]), encoding="utf-8")
    written.append(out / "index.html")
    log(
        f"{len(paths)} notebooks: {len(paths) * 2} pages, {n_math} math expressions "
        f"({errors} TeX errors), {n_players} slider players"
    )
    if printer is not None:
        log(f"printed {len(pdfs)} PDFs")
        written += pdfs
    elif pdf:
        log(
            f"PDFs SKIPPED: {CHROMIUM} not found (install Debian's chromium: "
            "`make browser`, or apt-get install chromium); the HTML handouts are written"
        )
    log(f"handouts built in {time.perf_counter() - t0:.1f} s")
    if errors:
        raise RuntimeError(f"{errors} TeX errors (see above)")
    return written


def main(argv: list[str]) -> int:
    usage = (
        "usage: python -m tools.handouts [--no-pdf] [--jobs N] [OUT_DIR] [NOTEBOOK ...]\n"
        "       python -m tools.handouts --screenshots SHOTS_DIR [OUT_DIR]"
    )
    if any(a in ("-h", "--help") for a in argv):
        print(usage)
        return 0
    pdf, jobs, rest, shots = True, 2, [], None
    it = iter(argv)
    for a in it:
        if a == "--no-pdf":
            pdf = False
        elif a == "--jobs":
            jobs = int(next(it, "2"))
        elif a == "--screenshots":
            shots = Path(next(it, str(BUILD / "screenshots")))
        elif a.startswith("-"):
            print(usage)
            return 2
        else:
            rest.append(a)
    out = Path(rest[0]) if rest and not rest[0].endswith(".ipynb") else OUT
    sources = [Path(a).resolve() for a in rest if a.endswith(".ipynb")] or None
    if shots is not None:
        taken = screenshots(out, shots)
        print(f"{len(taken)} screenshots of {out} in {shots}")
        return 0
    t0 = time.perf_counter()
    paths = build(out, sources, pdf=pdf, jobs=jobs)
    for p in paths:
        print(f"wrote {p.relative_to(ROOT) if p.is_relative_to(ROOT) else p}")
    print(f"{len(paths)} files in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    raise SystemExit(main(sys.argv[1:]))
