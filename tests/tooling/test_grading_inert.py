"""A student's Markdown makes no page fetch anything when it is opened
(course_lib.grader.inert): every hostile image, srcset, CSS url() and link form, on the
sanitiser alone (cheap), and once as nbconvert renders the autograded notebook for the
Formgrader and the feedback page (no kernel)."""

from __future__ import annotations

import re

import nbformat
import pytest
from nbconvert import HTMLExporter
from traitlets.config import Config

from course_lib.grader.inert import image_refusal, inert_markdown, sanitize_html
from course_lib.grader.trusted import configure

PNG = "data:image/png;base64,iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mNk"
#: hostile image addresses, each with the reason of its note
HOSTILE_IMAGES = [
    ("https://tracker.example/p.gif?student=7", "remote URL"),
    ("http://tracker.example/p.gif", "remote URL"),
    ("HtTpS://tracker.example/p.gif", "remote URL"),
    ("  \thttps://tracker.example/p.gif", "remote URL"),  # stripped by browsers
    ("ht\ntps://tracker.example/p.gif", "remote URL"),  # newline removed by browsers
    ("//tracker.example/p.gif", "remote URL"),  # scheme-relative
    ("\\\\tracker.example/p.gif", "remote URL"),
    ("/\\tracker.example/p.gif", "remote URL"),
    ("ftp://tracker.example/p.gif", "remote URL"),
    ("file:///srv/course/gradebook.db", "file URL"),
    ("javascript:alert(1)", "script URL"),
    ("JaVaScRiPt:alert(1)", "script URL"),
    ("vbscript:msgbox(1)", "script URL"),
    ("data:text/html;base64,PHNjcmlwdD4=", "data URL that is not an image"),
    ("data:image/png", "data URL that is not an image"),  # no comma: not a data image
    ("../../source/05_ship_steering/05_ship_steering.ipynb", "path outside the submission"),
    ("figures/../../gradebook.db", "path outside the submission"),
    ("%2e%2e/gradebook.db", "path outside the submission"),  # percent-encoded ..
    ("/formgrader/api/submission/x", "path outside the submission"),  # the server's own
    ("figures//x.png", "path outside the submission"),
    ("figures%5c..%5cx.png", "not a plain relative path"),
    ("c:/x.png", "c: URL"),
    ("", "no address"),
]
SAFE_IMAGES = [
    PNG,
    "data:image/jpeg;base64,/9j/4AAQ",
    "data:image/gif;base64,R0lGODlh",
    "data:image/webp;base64,UklGR",
    "data:image/svg+xml;charset=utf-8,%3Csvg%2F%3E",
    "fig.png",
    "./figures/bode%20plot.png",
    "figures/bode.png#part",
]


def _tags(html: str) -> list[str]:
    """The markup of a page (its start tags), not its text: escaped HTML is text."""
    return re.findall(r"<[a-zA-Z][^>]*>", html)


@pytest.mark.parametrize(("src", "reason"), HOSTILE_IMAGES)
def test_a_hostile_image_is_replaced_by_a_visible_note(src, reason):
    assert image_refusal(src) == reason
    for html in (f'<p>a <img src="{src}" alt="x"> b</p>', f"<img alt=x src='{src}'>"):
        out = sanitize_html(html)
        assert f"[image removed: {reason}]" in out and "<img" not in out, out


@pytest.mark.parametrize("src", SAFE_IMAGES)
def test_an_image_inside_the_submission_is_kept(src):
    assert image_refusal(src) is None
    out = sanitize_html(f'<img src="{src}" alt="plot">')
    assert out.startswith("<img") and "removed" not in out, out


def test_markdown_images_srcset_style_and_links():
    md = (
        "![beacon](https://tracker.example/b.gif) ![ok](fig.png) "
        '<img src="fig.png" srcset="https://tracker.example/s.gif 2x"> '
        '<picture><source srcset="https://tracker.example/p.gif"><img src="fig.png"></picture> '
        '<span style="background:url(https://tracker.example/c.gif)">css</span> '
        '<div style="background-image: url(&quot;https://tracker.example/d.gif&quot;)">d</div> '
        "[js](javascript:alert(1)) <a href='JAVASCRIPT:alert(2)'>js2</a> "
        "<a href='data:text/html,x'>data</a> <a href='file:///etc/passwd'>file</a> "
        "<a href='//tracker.example/'>rel</a> [web](https://example.org/page) "
        "[mail](mailto:a@b.c) [part](#P1) [local](notes.md)"
    )
    out = inert_markdown(md)
    assert not [t for t in _tags(out) if "tracker" in t], out  # no beacon in any form
    assert out.count("[image removed: remote URL]") == 1
    assert out.count('<img src="fig.png"') == 3
    assert not [t for t in _tags(out) if "srcset" in t or "style" in t], out
    assert not [t for t in _tags(out) if re.search(r"javascript|data:|file:", t, re.I)], out
    for kept in ("https://example.org/page", "mailto:a@b.c", "#P1", "notes.md"):
        assert f'href="{kept}"' in out
    assert "<a>rel</a>" in out and "<a>js</a>" in out and "<a>data</a>" in out


def test_the_feedback_and_formgrader_pages_fetch_nothing_remote(tmp_path):
    """The autograded notebook (its Markdown as InertMarkdown left it) rendered as the
    Formgrader and the feedback render it: no address outside the page itself."""
    from course_lib.grader.inert import InertMarkdown

    nb = nbformat.v4.new_notebook()
    nb.cells = [
        nbformat.v4.new_markdown_cell(
            "# P1\n![seen](https://tracker.example/b.gif) "
            '<img src="file:///etc/passwd"> <img src="x.png" srcset="//tracker.example/s 2x">'
            f' <span style="background:url(//tracker.example/c)">c</span> ![ok]({PNG})'
        )
    ]
    nb, _ = InertMarkdown()(nb, {})
    path = tmp_path / "graded.ipynb"
    nbformat.write(nb, path)
    c = Config()
    configure(c, tmp_path)
    for template in ("classic", "lab"):
        c.HTMLExporter.template_name = template
        page, _ = HTMLExporter(config=c).from_filename(str(path))
        body = page[page.index("<body") :]  # the template's own head loads its assets
        assert not [t for t in _tags(body) if re.search("tracker|file:", t)], template
        assert "[image removed: remote URL]" in body and "[image removed: file URL]" in body


# text shown as text (in a code block, after a blank line) that a second Markdown pass
# would make an image that loads, a live script link and raw HTML
SECOND_PASS = (
    "# P1 Title\n\n**Find** $x<y$, $a_1 * b_2$ and\n\n$$\\frac{a}{b} \\tag{1.2}$$\n\n"
    "| a | b |\n|---|---|\n| 1 | 2 |\n\n"
    "```\nfirst\n\n![t](https://tracker.example/p.gif) [x](javascript:alert(1))\n\n"
    "    <img src=x onerror=alert(2)>\n```\n"
)


def test_the_formgrader_renders_the_markdown_once_and_inert(tmp_path):
    """nbgrader's formgrade (and feedback) templates render a Markdown cell's source
    (InertMarkdown's HTML) with ``markdown2html`` again and no sanitiser: the page shows
    the Markdown rendered (heading, emphasis, table, math for MathJax), not escaped
    tags, and the second pass makes nothing of the text in the code block. (The
    feedback page of a graded submission: test_grading_hostile_more.py.)"""
    from nbgrader.server_extensions.formgrader import handlers

    from course_lib.grader.inert import InertMarkdown

    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_markdown_cell(SECOND_PASS)])
    nb, _ = InertMarkdown()(nb, {})
    c = Config()
    configure(c, tmp_path)
    c.HTMLExporter.template_name = "formgrade"  # as the Formgrader's handler renders
    c.HTMLExporter.extra_template_basedirs = [handlers.template_path]
    resources = {"assignment_id": "a", "notebook_id": "n", "submission_id": "s", "index": 0,
                 "total": 1, "base_url": "/", "student": "s", "last_name": "L",
                 "first_name": "F", "notebook_path": "/n.ipynb"}  # fmt: skip
    page, _ = HTMLExporter(config=c).from_notebook_node(nb, resources=resources)
    assert_rendered_once(page)


def assert_rendered_once(page: str) -> None:
    """:data:`SECOND_PASS` in ``page``: rendered, and nothing of its code block live."""
    cell = page[page.index('<div class="inert-markdown">') :]
    assert re.search(r'<h1 id="P1-Title">P1 Title', cell)  # rendered, not &lt;h1
    assert "<strong>Find</strong> $x&lt;y$, $a_1 * b_2$" in cell and "<td>2</td>" in cell
    assert "\\frac{a}{b} \\tag{1.2}" in cell and "&lt;h1" not in cell and "&lt;p&gt;" not in cell
    tags = _tags(cell)
    assert not [t for t in tags if re.search("tracker|javascript|onerror", t)], tags
    assert "![t](https://tracker.example/p.gif)" in cell  # shown as the text it was


def test_attachments_are_shown_bounded_or_noted_and_a_missing_one_does_not_raise():
    """A pasted image (a cell attachment) is shown as a ``data:`` image; one that is
    missing, not an image or over 2 MB is a note (nbconvert raises on a missing one,
    which failed the whole submission's grading)."""
    attachments = {"a.png": {"image/png": PNG.split(",", 1)[1]},
                   "big.png": {"image/png": "A" * 3_000_000},
                   "page.html": {"text/html": "<script>alert(1)</script>"}}  # fmt: skip
    md = " ".join(f"![{n}](attachment:{n})" for n in [*attachments, "missing.png"])
    out = inert_markdown(md, attachments)
    assert out.count(f'<img src="{PNG}"') == 1
    assert out.count("[image removed: attachment") == 2 and len(out) < 10_000
    assert out.count("[image removed: data URL that is not an image]") == 1  # the HTML one
    assert "<script" not in out
