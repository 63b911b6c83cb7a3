"""The handout pages (:mod:`tools.handouts`, step 2): markdown and LaTeX outputs to HTML
with MathJax slots, problem anchors and the offline slider players; MathJax 3 under node
(``tools/mathjax``) typesets the slots to SVG."""

from __future__ import annotations

import atexit
import html
import json
import os
import re
import shutil
import subprocess
import threading
from dataclasses import dataclass, field
from pathlib import Path

import nbformat
from jinja2 import pass_context
from nbconvert import HTMLExporter, TemplateExporter
from nbconvert.filters.highlight import Highlight2HTML
from nbconvert.filters.markdown_mistune import IPythonRenderer, MarkdownWithMath
from nbconvert.filters.widgetsdatatypefilter import WidgetsDataTypeFilter

from course_lib.grader import compiled

from . import handout_cells as hc
from .nbtools import ROOT

TEMPLATES = ROOT / "tools" / "templates"
MATHJAX = ROOT / "tools" / "mathjax"
FA_LINK = re.compile(r"<link[^>]+font-awesome[^>]*>", re.I)
PROBLEM = re.compile(r"\bP(\d+)(?:\.(\d+))?\b")
SLIDER_META = "handout_slider"
SLOT = re.compile(r'<mjx-slot data-i="(\d+)"></mjx-slot>')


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


class MathJaxServer:
    """One node process (``tex2svg.js --lines``) typesetting every request of a build:
    node's start and MathJax's TeX set-up once, not once per notebook. Restarted if it
    died; closed at exit."""

    def __init__(self) -> None:
        self.proc: subprocess.Popen | None = None
        self.owner = os.getpid()
        self.lock = threading.Lock()
        atexit.register(self.close)

    def ask(self, request: str) -> dict:
        with self.lock:
            if self.owner != os.getpid():  # a forked worker: its own node, not the parent's
                self.proc, self.owner = None, os.getpid()
            if self.proc is None or self.proc.poll() is not None:
                self.proc = subprocess.Popen(
                    ["node", str(ensure_mathjax()), "--lines"],
                    stdin=subprocess.PIPE,
                    stdout=subprocess.PIPE,
                    stderr=subprocess.PIPE,
                    text=True,
                    encoding="utf-8",
                )
            assert self.proc.stdin is not None and self.proc.stdout is not None
            try:
                self.proc.stdin.write(request + "\n")
                self.proc.stdin.flush()
                line = self.proc.stdout.readline()
            except BrokenPipeError:
                line = ""
            if not line:
                err = self.proc.stderr.read() if self.proc.stderr else ""
                self.proc.wait()
                self.proc = None
                raise RuntimeError(f"MathJax (tools/mathjax/tex2svg.js) failed:\n{err}")
            return json.loads(line)

    def close(self) -> None:
        if self.owner == os.getpid() and self.proc is not None and self.proc.poll() is None:
            assert self.proc.stdin is not None
            self.proc.stdin.close()
            self.proc.wait(timeout=30)
        self.proc = None


MATHJAX_SERVER = MathJaxServer()


def typeset(pages: list[list[tuple]], chapters: list[str] | None = None) -> dict:
    """TeX to SVG for every page at once: ``{"css", "pages": [{"math", "defs", "errors"}]}``.

    Each expression is ``(tex, display)`` or ``(tex, display, numbered)``: a numbered
    display equation gets the tag ``(N.k)``, N the page's entry of ``chapters``.
    (:class:`MathJaxServer`: one node process for all the calls of a build.)"""
    exprs = [[[e[0], bool(e[1]), bool(e[2]) if len(e) > 2 else False] for e in p] for p in pages]
    request = json.dumps({"pages": exprs, "chapters": list(chapters or [])})
    return MATHJAX_SERVER.ask(request)


# --- 2. rendering ------------------------------------------------------------------------
@dataclass
class PageState:
    """What one page's markdown rendering collects: math, sections and problem anchors."""

    math: list[tuple[str, bool, str]] = field(default_factory=list)  # (tex, display, where)
    headings: list[tuple[int, str, str]] = field(default_factory=list)  # (level, id, html)
    anchored: set[str] = field(default_factory=set)
    ids: set[str] = field(default_factory=set)
    edition: str = "instructor"
    stems: list[str] = field(default_factory=list)  # the notebooks a page may link to

    def page_of(self, number: str) -> str | None:
        """``06`` -> ``06_nyquist_stability.student.html`` (this page's edition)."""
        stem = next((s for s in self.stems if s.startswith(f"{number}_")), None)
        return f"{stem}.{self.edition}.html" if stem else None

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


NOTEBOOK_LINK = re.compile(r"^(?:\./)?(\d{2}_[\w-]+)\.ipynb(#.*)?$")
XREF = re.compile(
    r"\b(?P<nbword>notebooks?)\s+(?P<nb>\d{2})\b"
    r"|\b(?P<secword>sections?)\s+(?P<sec>\d+)\b"
    r"(?!\.\d|\s+(?:of|in)\s+(?:the\s+)?(?:thesis|problem|source|paper|report|book|notebook))"
)

# "equation (5.2)", "equations (5.2) and (5.3)", "eq. (5.2)": the written numbers of
# explicit tags (tools/equation_tags.py), links once the page's tags are known (finish)
EQ_XREF = re.compile(
    r"\b(?:[Ee]quations?|[Ee]qs?\.)\s+\(\d+\.\d+\)"
    r"(?:(?:,\s*|,?\s+(?:and|or|to)\s+)\(\d+\.\d+\))*"
)
EQ_NUMBER = re.compile(r"\((\d+\.\d+)\)")


def eq_xrefs(html_text: str) -> str:
    """Each written equation number of :data:`EQ_XREF` as a placeholder link."""

    def one(m: re.Match) -> str:
        return EQ_NUMBER.sub(r'<a class="eqxref" data-tag="\1">(\1)</a>', m.group(0))

    return EQ_XREF.sub(one, html_text)


class HandoutRenderer(IPythonRenderer):
    """nbconvert's markdown renderer with math to MathJax slots, ids and problem anchors,
    and cross-references as links: ``[..](06_x.ipynb)`` to the page of the same edition,
    "notebook 06" to that page, "section 2" to this page's section 2."""

    def __init__(self, state: PageState, **kw):
        super().__init__(**kw)
        self.state = state

    def link(self, text: str, url: str, title: str | None = None) -> str:
        m = NOTEBOOK_LINK.match(url)
        if m:
            url = f"{m.group(1)}.{self.state.edition}.html{m.group(2) or ''}"
        text = re.sub(r'<a class="xref"[^>]*>(.*?)</a>', r"\1", text)  # no link in a link
        return super().link(text, url, title)

    def text(self, text: str) -> str:
        # a bare \eqref{...} in prose is math (as MathJax's processRefs has it in JupyterLab)
        parts = re.split(r"(\\(?:eq)?ref\{[^{}]+\})", text)
        if len(parts) > 1:
            return "".join(
                self.state.slot(p, False) if i % 2 else self.text(p) for i, p in enumerate(parts)
            )
        out = super().text(text)

        def xref(m: re.Match) -> str:
            if m.group("nb"):
                page = self.state.page_of(m.group("nb"))
                return f'<a class="xref" href="{page}">{m.group(0)}</a>' if page else m.group(0)
            return f'<a class="xref" href="#sec-{m.group("sec")}">{m.group(0)}</a>'

        return eq_xrefs(XREF.sub(xref, out))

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
        number = re.match(r"(\d+)\.\s", plain_text(SLOT.sub("", text)))
        if level == 2 and number and f"sec-{number.group(1)}" not in self.state.ids:
            self.state.ids.add(f"sec-{number.group(1)}")
            anchors += f'<a class="section-anchor" id="sec-{number.group(1)}"></a>'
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


FOCUSABLE = re.compile(
    r'(<div class="(?:jp-Cell-inputWrapper|[^"]*\bjp-OutputArea-output\b)[^"]*")'
)
NO_ALT = re.compile(r"<img (?![^>]*\balt=)")


# Jinja's compiled templates, shared by every page's exporter (each has an environment of
# its own, which compiled the ten templates of ``offline`` again: 2.9 s of 13 s of CPU)
COMPILED = compiled.shared()


class HandoutExporter(HTMLExporter):
    """One page: the markdown of every cell goes through :class:`HandoutRenderer`."""

    def __init__(self, state: PageState, **kw):
        super().__init__(**kw)
        self.state = state

    def _create_environment(self):  # type: ignore[no-untyped-def]
        environment = super()._create_environment()
        environment.bytecode_cache = COMPILED
        return environment

    def from_notebook_node(self, nb, resources=None, **kw):  # type: ignore[override]
        """nbconvert's HTMLExporter without its BeautifulSoup pass over the finished page
        (a parse and a re-serialisation of megabytes of base64 images, the larger part of
        a page's rendering time): the two things it adds, a tabindex on each input and
        output area and an alt on an image without one, are added here by pattern."""
        lang = nb.metadata.get("language_info", {})
        lexer = lang.get("pygments_lexer", lang.get("name", None))
        self.register_filter(
            "highlight_code",
            self.filters.get("highlight_code", Highlight2HTML(pygments_lexer=lexer, parent=self)),
        )
        resources = self._init_resources(resources)
        self.register_filter(
            "filter_data_type",
            WidgetsDataTypeFilter(
                notebook_metadata=self._nb_metadata, parent=self, resources=resources
            ),
        )
        body, resources = TemplateExporter.from_notebook_node(self, nb, resources, **kw)
        body = FOCUSABLE.sub(r'\1 tabindex="0"', body)
        return NO_ALT.sub('<img alt="" ', body), resources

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


def player_html(slider: dict, index: int, render_md=None) -> str:
    """The offline player: a range input over the precomputed frames and a value label.
    ``render_md`` (:func:`markdown_snippet`) typesets the label's math (``$k_p$ (–)``);
    its attributes (name, alt) hold the label as plain text."""
    values = slider["values"]
    start = min(range(len(values)), key=lambda i: abs(values[i] - slider["value"]))
    data = {"labels": [value_label(v) for v in values], "frames": slider["frames"]}
    name = html.escape(plain_label(slider["label"]), quote=True)
    shown = render_md(slider["label"]) if render_md else html.escape(slider["label"])
    blob = json.dumps(data).replace("</", "<\\/")
    return (
        f'<div class="handout-player" id="slider-{index + 1}" data-name="{name}">'
        f'<div class="handout-player-controls"><label>{shown} '
        f'<input type="range" min="0" max="{len(values) - 1}" step="1" value="{start}" '
        f'aria-label="{name}"></label> = <output>{value_label(values[start])}</output>'
        f'<span class="handout-player-note">{len(values)} precomputed positions, '
        f"{value_label(values[0])} to {value_label(values[-1])}</span></div>"
        f'<img alt="{name} = {value_label(values[start])}" '
        f'src="data:image/png;base64,{slider["frames"][start]}">'
        f'<script type="application/json" class="handout-frames">{blob}</script></div>'
    )


def plain_label(text: str) -> str:
    """A slider label as plain text: ``$k_p$ (–)`` -> ``k_p (–)``, ``$\\tau_d$`` -> ``τ_d``."""
    greek = {"tau": "τ", "omega": "ω", "rho": "ρ", "lambda": "λ", "zeta": "ζ", "delta": "δ"}
    text = re.sub(r"\\(?:mathrm|text|mathit)\{([^}]*)\}", r"\1", text)
    text = re.sub(r"\\([A-Za-z]+) ?", lambda m: greek.get(m.group(1), m.group(1) + " "), text)
    text = re.sub(r"_\{([^}]*)\}", r"_\1", text)
    return " ".join(re.sub(r"[$\\{}]", "", text).split())


def slider_players(
    nb: nbformat.NotebookNode, sliders: list[dict], render_md=None
) -> dict[int, str]:
    """The player of each ``handout_slider`` figure that the edition keeps (slider index ->
    HTML); the figure's ``<figure>`` holds it (:func:`tools.handout_cells.figures`)."""
    players: dict[int, str] = {}
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        for out in cell.get("outputs", []):
            tag = out.get("metadata", {}).get(SLIDER_META)
            if tag is None or "image/png" not in out.get("data", {}):
                continue
            i = tag.get("index")
            if not isinstance(i, int) or not 0 <= i < len(sliders):
                raise ValueError(f"handout_slider output names slider {i!r}: no such frames")
            if sliders[i]["name"] != tag.get("name"):
                raise ValueError(f"slider {i} is {sliders[i]['name']!r}, the figure says {tag}")
            players[i] = player_html(sliders[i], i, render_md)
    return players


HANG_TAG = re.compile(r"<(/?)([A-Za-z][\w-]*)[^>]*?(/?)>")
PRE = re.compile(r"<pre([^>]*)>(.*?)</pre>", re.S)


# a character after which a browser may break a line that has no space there
BREAKS_AFTER = re.compile(r"[-\u2010\u2013/?!)\]}|%+]")
TOKEN = re.compile(r"[^\s<>]+")


def keep_tokens(line: str) -> str:
    """A run of non-space characters of a ``<pre>`` line that a browser could break inside
    (``1e-12:`` after its hyphen) in a ``<span class="nw">`` (CSS ``nowrap``): the line
    wraps at its spaces only, never inside a number or a name."""

    def wrap(m: re.Match) -> str:
        tok = m.group(0)
        return f'<span class="nw">{tok}</span>' if BREAKS_AFTER.search(tok[:-1]) else tok

    parts = re.split(r"(<[^>]*>)", line)
    return "".join(p if i % 2 else TOKEN.sub(wrap, p) for i, p in enumerate(parts))


def hang_lines(inner: str) -> str:
    """Each line of a ``<pre>`` as its own block (``<span class="hl" style="--i:N">``, N its
    indentation in characters), so that a long line wraps with a hanging indent below its
    own indentation (CSS ``.hl``); tags open across a line break are closed and reopened."""
    lines = inner.split("\n")
    if len(lines) > 1 and lines[-1] == "":
        lines.pop()
    out: list[str] = []
    stack: list[tuple[str, str]] = []
    for line in lines:
        prefix = "".join(full for _, full in stack)
        for m in HANG_TAG.finditer(line):
            closing, name, void = m.group(1), m.group(2).lower(), m.group(3)
            if closing:
                if stack and stack[-1][0] == name:
                    stack.pop()
            elif not void and name not in ("br", "img", "wbr"):
                stack.append((name, m.group(0)))
        suffix = "".join(f"</{name}>" for name, _ in reversed(stack))
        text = html.unescape(re.sub(r"<[^>]+>", "", line)).expandtabs(4)
        indent = len(text) - len(text.lstrip(" "))
        line = keep_tokens(line)
        body = f"{prefix}{line}{suffix}" if text.strip() else f"{prefix}{line}{suffix} "
        out.append(f'<span class="hl" style="--i:{indent}">{body}</span>')
    return "".join(out)


def hang_pres(body: str) -> str:
    """:func:`hang_lines` in every ``<pre>`` of a page."""
    return PRE.sub(lambda m: f"<pre{m.group(1)}>{hang_lines(m.group(2))}</pre>", body)


def markdown_snippet(state: PageState):
    """Render a caption or a note (markdown with math) for ``state``'s page, unwrapped."""

    def render_md(text: str) -> str:
        renderer = HandoutRenderer(state, escape=False)
        out = MarkdownWithMath(renderer=renderer).render(text).strip()
        m = re.fullmatch(r"<p>(.*)</p>", out, flags=re.S)
        return m.group(1) if m else out

    return render_md


def prepare(
    nb: nbformat.NotebookNode, stem: str, edition: str, sliders: list[dict], state: PageState
) -> int:
    """What the edition shows of each code cell (:mod:`tools.handout_cells`): clean code,
    one verified mark per cell, numbered figures with their players, the student notes.
    Returns the number of players."""
    if not any(
        hc.FIGURE_META in o.get("metadata", {}) for c in nb.cells for o in c.get("outputs", [])
    ):
        hc.number_figures(nb, stem)
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        cell.source, hidden = hc.clean_source(cell.source)
        hc.clean_outputs(cell, hidden)
        hc.widget_note(cell)
    render_md = markdown_snippet(state)
    players = slider_players(nb, sliders, render_md)
    hc.figures(nb, render_md, players)
    if edition == "student":
        hc.student_notes(nb, render_md)
    return len(players)


@dataclass
class Page:
    stem: str
    edition: str
    title: str
    html: str
    state: PageState
    players: int
    search: list[dict] = field(default_factory=list)  # its sections (tools.handout_search)

    @property
    def name(self) -> str:
        return f"{self.stem}.{self.edition}.html"


def render(
    nb: nbformat.NotebookNode,
    stem: str,
    edition: str,
    sliders: list[dict],
    stems: list[str] | None = None,
) -> Page:
    """One edition of one notebook as HTML with its math still in slots (``stems``: the
    notebooks its cross-references may link to)."""
    nb = nbformat.from_dict(json.loads(json.dumps(nb)))
    nb.metadata.pop("widgets", None)
    state = PageState(edition=edition, stems=list(stems or [stem]))
    latex_outputs(nb, state)
    players = prepare(nb, stem, edition, sliders, state)
    from .handout_nav import lead_of

    title = lead_of(nb, stem)["title"]
    ex = HandoutExporter(state, template_name="offline", extra_template_basedirs=[str(TEMPLATES)])
    ex.embed_images = True
    body, _ = ex.from_notebook_node(
        nb, resources={"edition": edition.capitalize(), "metadata": {"name": title}}
    )
    return Page(stem, edition, title, hang_pres(body), state, players)
