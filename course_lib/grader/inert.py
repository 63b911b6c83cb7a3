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
>>> inert_markdown("**x** <script>alert(1)</script>")
'<p><strong>x</strong> &lt;script&gt;alert(1)&lt;/script&gt;</p>'
>>> inert_markdown('<img src=x onerror="alert(1)"> [a](javascript:alert(2))')
'<p><img src="x"> <a>a</a></p>'
>>> inert_markdown("![seen](https://tracker.example/p.gif?student=7)")
'<p>[image removed: remote URL]</p>'
>>> inert_markdown("![plot](figures/bode.png)")
'<p><img src="figures/bode.png" alt="plot"></p>'
"""

from __future__ import annotations

import re
from urllib.parse import unquote

import turbohtml
from nbconvert.filters import markdown2html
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
}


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


def inert_markdown(source: str) -> str:
    """A Markdown cell's source as sanitised HTML (which Markdown keeps as it is)."""
    return sanitize_html(markdown2html(source))


class InertMarkdown(Preprocessor):
    """Every Markdown cell's source replaced by :func:`inert_markdown` of it."""

    enabled = Bool(True, help="on wherever it is listed (nbconvert's default is off)").tag(
        config=True
    )

    def preprocess_cell(self, cell, resources, index):
        if cell.cell_type == "markdown" and cell.source.strip():
            cell.source = inert_markdown(cell.source)
        return cell, resources
