"""Markdown that a submission brings is shown, never run, in every page made from it.

nbgrader's Formgrader and feedback templates (``formgrade``, ``feedback``) render a
Markdown cell as ``cell.source | markdown2html``, without the sanitiser that
``HTMLExporter.sanitize_html`` applies elsewhere (outputs, raw cells). A student's
Markdown cell (or an edited one of the problem's) with ``<script>`` or ``<img
onerror=...>`` would then run in the instructor's browser, on the Formgrader's own
origin, with the instructor's rights over the server. :class:`InertMarkdown`, in the
autograde chain (:func:`course_lib.grader.trusted.configure`), replaces each Markdown
cell of the autograded notebook by its rendering, sanitised (nbconvert's
``markdown2html``, then :func:`sanitize_html`): the same text, headings, emphasis,
lists, tables, links and math, without scripts, event handlers or ``javascript:`` links.

Nor does the page fetch anything when it is opened. An image with a remote address is
a tracking beacon (it tells the student when the instructor opened the submission, and
from where); a ``file:`` or an absolute path asks the instructor's browser, or the
Formgrader's own server, for something the student chose. An image is kept only if its
address is a ``data:image/(png|jpeg|gif|webp|svg+xml)`` URL (an SVG in an ``<img>`` runs
no script and loads nothing) or a plain relative path inside the submission (no scheme,
no ``..``, no ``//``, no backslash, no ``:``); any other image is replaced by a visible
note such as ``[image removed: remote URL]``. ``srcset`` and ``style`` (CSS ``url()``)
are never kept; a link keeps its ``href`` only for ``http``, ``https``, ``mailto``, a
``#fragment`` or such a relative path (a link is followed only when clicked).

Examples
--------
>>> sanitize_html(markdown2html("**x** <script>alert(1)</script>"))
'<p><strong>x</strong> &lt;script&gt;alert(1)&lt;/script&gt;</p>'
>>> sanitize_html(markdown2html('<img src=x onerror="alert(1)"> [a](javascript:alert(2))'))
'<p><img src="x"> <a>a</a></p>'
>>> sanitize_html(markdown2html("![seen](https://tracker.example/p.gif?student=7)"))
'<p>[image removed: remote URL]</p>'
>>> inert_markdown("![plot](figures/bode.png)")
'<div class="inert-markdown"><p><img src="figures/bode.png" alt="plot"></p></div>'
"""

from __future__ import annotations

import re
from urllib.parse import unquote

import turbohtml
from nbconvert.filters import markdown2html
from nbconvert.filters.markdown_mistune import IPythonRenderer, MarkdownWithMath
from nbconvert.preprocessors import Preprocessor
from traitlets import Bool
from turbohtml.clean import Policy, Sanitizer  # nbconvert's own sanitiser

__all__ = ["InertMarkdown", "image_refusal", "inert_markdown", "sanitize_html"]

#: what a rendered Markdown cell may hold: text structure, links and images (their
#: addresses then checked by :func:`image_refusal` and :func:`_link_kept`); no script,
#: style, frame, form, event handler, ``srcset`` or ``style`` attribute
_POLICY = Policy(
    tags=frozenset(
        "a abbr b blockquote br code del div em h1 h2 h3 h4 h5 h6 hr i img li ol p pre "
        "span strong sub sup table tbody td th thead tr ul".split()
    ),
    attributes={
        "a": frozenset({"href", "title"}),
        "img": frozenset({"src", "alt"}),
        "*": frozenset({"class", "id"}),
    },  # fmt: skip
    url_schemes=frozenset({"http", "https", "mailto", "data"}),  # then checked here
)
_SANITIZER = Sanitizer(_POLICY)

_SCHEME = re.compile(r"^([a-zA-Z][a-zA-Z0-9+.\-]*):")
_DATA_IMAGE = re.compile(r"^data:image/(png|jpeg|gif|webp|svg\+xml)(;[a-z0-9=.+\-]*)*,", re.I)
_WHATWG_STRIPPED = "".join(map(chr, range(0x21)))  # C0 controls and space, at the ends
_SCHEME_REASONS = {
    "http": "remote URL",
    "https": "remote URL",
    "ftp": "remote URL",
    "file": "file URL",
    "javascript": "script URL",
    "vbscript": "script URL",
    "data": "data URL that is not an image",
    "attachment": "attachment missing, not an image, or over 2 MB",
}
#: the largest attachment shown in a page (characters of base64); a larger one is a note
MAX_ATTACHMENT_CHARS = 2_000_000


class _Renderer(IPythonRenderer):
    """nbconvert's renderer, with the cell's attachments: each shown as a ``data:`` image
    (then checked as any image is) if it is at most :data:`MAX_ATTACHMENT_CHARS`; a
    missing or larger one is left as its ``attachment:`` address, which the sanitiser
    replaces by a note (nbconvert would raise on a missing one: the whole submission
    would not be graded)."""

    def _embed_image_or_attachment(self, src: str) -> str:
        name = src.removeprefix("attachment:")
        if name != src:
            data = self.attachments.get(name)
            if not isinstance(data, dict) or sum(len(str(v)) for v in data.values()) > (
                MAX_ATTACHMENT_CHARS
            ):
                return src
        try:
            return str(super()._embed_image_or_attachment(src))
        except Exception:  # nbconvert's InvalidNotebook, or a malformed attachment
            return src


def _markdown2html(source: str, attachments: dict | None) -> str:
    """nbconvert's ``markdown2html`` (mistune), with the cell's attachments."""
    if not attachments:
        return markdown2html(source)
    renderer = _Renderer(escape=False, attachments=dict(attachments))
    return MarkdownWithMath(renderer=renderer).render(source)


def _address(url: str) -> str:
    """A URL as a browser reads it: ends stripped of controls and spaces, tabs and
    newlines removed anywhere (WHATWG URL parsing)."""
    return re.sub(r"[\t\n\r]", "", url).strip(_WHATWG_STRIPPED)


def _path_refusal(url: str) -> str | None:
    """Why a scheme-less address is not a path inside the submission (None if it is)."""
    if url.startswith(("//", "\\", "/\\")):
        return "remote URL"  # scheme-relative: another host
    path = unquote(url.split("#", 1)[0].split("?", 1)[0])
    if "\\" in path or ":" in path or any(ord(ch) < 0x20 for ch in path):
        return "not a plain relative path"
    if path.startswith("/"):
        return "path outside the submission"
    parts = path.split("/")
    if ".." in parts or "" in parts[:-1] or path == "":
        return "path outside the submission"
    return None


def image_refusal(src: str | None) -> str | None:
    """Why an ``<img src>`` may not be shown (None: it may).

    Examples
    --------
    >>> [image_refusal(s) for s in ("fig.png", "data:image/png;base64,iVBO", "../x.png")]
    [None, None, 'path outside the submission']
    >>> [image_refusal(s) for s in ("//t.example/x", " JaVaScRiPt:alert(1)", "file:///etc")]
    ['remote URL', 'script URL', 'file URL']
    """
    url = _address(src or "")
    if not url:
        return "no address"
    if _DATA_IMAGE.match(url):
        return None
    scheme = _SCHEME.match(url)
    if scheme:
        name = scheme.group(1).lower()
        return _SCHEME_REASONS.get(name, f"{name}: URL")
    return _path_refusal(url)


def _link_kept(href: str) -> bool:
    url = _address(href)
    scheme = _SCHEME.match(url)
    if scheme:
        return scheme.group(1).lower() in {"http", "https", "mailto"}
    return url.startswith("#") or (bool(url) and _path_refusal(url) is None)


def sanitize_html(html: str) -> str:
    """HTML from a submission as it may be shown: :data:`_POLICY`'s markup, every image
    that would load something from outside the submission replaced by a note.

    Examples
    --------
    >>> sanitize_html('<img src="file:///etc/passwd"> <img src="//t.example/b.gif">')
    '[image removed: file URL] [image removed: remote URL]'
    """
    root = turbohtml.parse_fragment(html)
    for img in root.select("img"):  # before the sanitiser, which drops some src
        reason = image_refusal(img.attr("src"))
        if reason is not None:
            img.replace_with(turbohtml.Text(f"[image removed: {reason}]"))
    for link in root.select("a[href]"):
        if not _link_kept(link.attr("href") or ""):
            del link.attrs["href"]
    return _SANITIZER.sanitize_node(root).inner_html.strip()


#: the element that holds a rendered cell (a CommonMark HTML block of "type 6")
WRAPPER = '<div class="inert-markdown">'


def inert_markdown(source: str, attachments: dict | None = None) -> str:
    """A Markdown cell's source as sanitised HTML, in a form that a second Markdown pass
    leaves as it is.

    nbgrader's pages render the cell once more (``cell.source | markdown2html``). HTML
    is kept as it is by Markdown only up to a blank line: after one (in a code block,
    say), the rest would be read as Markdown again, and text that was shown as text
    (``![t](https://tracker.example/p.gif)``, ``[x](javascript:...)``) would become an
    image that loads and a live link. So the HTML is one ``<div>`` with no line break
    in it: a line break is written ``&#10;``, which the browser reads as the same
    character (in a ``<pre>`` too).

    Examples
    --------
    >>> html = inert_markdown("```\\na\\n\\n![t](https://t.example/p.gif)\\n```")
    >>> html
    '<div class="inert-markdown"><pre><code>a&#10;&#10;![t](https://t.example/p.gif)&#10;</code></pre></div>'
    >>> markdown2html(html).strip() == html  # nbgrader's second pass changes nothing
    True
    """
    html = sanitize_html(_markdown2html(source, attachments))
    return WRAPPER + html.replace("\r", "").replace("\n", "&#10;") + "</div>"


class InertMarkdown(Preprocessor):
    """Every Markdown cell's source replaced by :func:`inert_markdown` of it."""

    enabled = Bool(True, help="on wherever it is listed (nbconvert's default is off)").tag(
        config=True
    )

    def preprocess_cell(self, cell, resources, index):
        if cell.cell_type == "markdown" and cell.source.strip():
            cell.source = inert_markdown(cell.source, cell.get("attachments"))
        return cell, resources
