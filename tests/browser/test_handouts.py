"""The handouts in chromium, offline: every page loads with no network request, its math
is all typeset (as many expressions on the page as in the edition's markdown), every
slider player changes its image, the problem anchors exist, each page stays under the
size budget, and each PDF has numbered pages naming its problems.

Two sites are built once per content (``tests/browser/conftest.py``): the real notebooks
(``tools.handouts.build``, the same code as ``make handouts``, reading each notebook's one
execution, ``tools.executed``, which strict nbval and the stored-outputs check read too) and the
fixture notebooks of ``tests/handout_fixtures`` (converted to the handout conventions, with
a slider; and one written the old way).
The top of every page goes to ``build/screenshots/``; a page whose checks fail adds its
whole length, and a PDF whose checks fail every page (``pdftoppm``), as the evidence.
``make handouts-screenshots`` writes all of them for a person to look at (taken by every
run, the whole pages cost 2 to 4 s of chromium's CPU each and the PDFs' pages 2 s of
``pdftoppm`` per 40 pages: about 70 s of CPU of ``make test``).
"""

from __future__ import annotations

import html
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from tools import handouts
from tools.nbtools import notebooks, read
from tools.student import student_notebook

MAX_PAGE_BYTES = 15 * 1024 * 1024
PAPERS = {"": (595.3, 841.9), ".letter": (612.0, 792.0)}  # PDF suffix -> A4, Letter (pt)
# the printable width of the narrower paper (A4: 210 mm less 2 x 14 mm) in CSS pixels
PRINT_WIDTH_PX = int((210 - 28) / 25.4 * 96)
MARKERS = re.compile(
    r"### (BEGIN|END) (SOLUTION|HIDDEN TESTS)|NBVAL_|#\s*fmt:\s*skip|#\s*noqa|#\s*type:\s*ignore"
    r"|No description has been provided"
)
EDITIONS = ("instructor", "student")
# each page's path in the site: the student edition is a site of its own, student/
PAGES = [
    f"{p.stem}.instructor.html" if ed == "instructor" else f"student/{p.stem}.student.html"
    for p in notebooks()
    for ed in EDITIONS
]


def split_name(name: str) -> tuple[str, str]:
    """``student/05_x.student.html`` -> (``05_x``, ``student``)."""
    stem, edition, _ = Path(name).name.split(".")
    return stem, edition


PDFTOTEXT = shutil.which("pdftotext")


def math_in_markdown(md: str) -> int:
    """Math expressions in markdown, counted independently of the handout's parser:
    ``$$…$$``, ``\\[…\\]``, ``$…$``, ``\\(…\\)`` and bare environments, outside code."""
    md = re.sub(r"^(```|~~~).*?^\1[^\n]*$", " ", md, flags=re.S | re.M)
    md = re.sub(r"(`+)(?!`)(.+?)(?<!`)\1(?!`)", " ", md, flags=re.S)
    md = md.replace("\\$", " ")
    n = 0
    for pattern in (
        r"\$\$.+?\$\$",
        r"\\\[.+?\\\]",
        r"\$[^$]+?\$",
        r"\\\(.+?\\\)",
        r"\\begin\{([A-Za-z]+\*?)\}.*?\\end\{\1\}",
        r"\\(?:eq)?ref\{[^{}]+\}",  # a bare reference in prose is typeset too
    ):
        n += len(re.findall(pattern, md, flags=re.S))
        md = re.sub(pattern, " ", md, flags=re.S)
    return n


def edition_source(path: Path, edition: str):
    nb = read(path)
    return nb if edition == "instructor" else student_notebook(nb, path.name)


def expected_math(path: Path, edition: str) -> int:
    nb = edition_source(path, edition)
    return sum(math_in_markdown(c.source) for c in nb.cells if c.cell_type == "markdown")


def expected_players(path: Path, edition: str) -> int:
    """Cells calling handout_slider whose figure the edition keeps (the student edition
    clears outputs unless a cell is tagged student-output)."""
    nb = edition_source(path, edition)
    n = 0
    for c in nb.cells:
        if c.cell_type != "code":
            continue
        code = "\n".join(line.split("#")[0] for line in c.source.splitlines())
        calls = len(re.findall(r"\bhandout_slider\(", code))
        if edition == "student" and "student-output" not in c.metadata.get("tags", []):
            calls = 0
        n += calls
    return n


# the fixtures site and fixture_site: tests/browser/conftest.py (built once per content)


def open_offline(browser, url: str, width: int = 1100):
    """A page whose every non-file request is counted, recorded and blocked."""
    ctx = browser.new_context(viewport={"width": width, "height": 900})
    page = ctx.new_page()
    problems: list[str] = []
    page.on(
        "console",
        lambda m: problems.append(f"console {m.type}: {m.text}") if m.type == "error" else None,
    )
    page.on("pageerror", lambda e: problems.append(f"page error: {e}"))

    def route(r):
        if r.request.url.startswith(("file:", "data:", "blob:")):
            r.continue_()
        else:
            problems.append(f"network request: {r.request.url}")
            r.abort()

    page.route("**/*", route)
    page.goto(url)
    page.wait_for_load_state("load")
    return ctx, page, problems


MATH_REPORT = """() => {
  const md = [...document.querySelectorAll('.jp-MarkdownCell mjx-container')];
  const all = [...document.querySelectorAll('mjx-container')];
  const bad = all.map(e => e.textContent).filter(
      t => t.includes('&') || t.includes('\\\\begin') || t.includes('\\\\\\\\'));
  const svgless = all.filter(e => !e.querySelector('svg')).length;
  const errors = document.querySelectorAll('.tex-error, [data-mjx-error], mjx-merror').length;
  const text = [...document.querySelectorAll('.jp-MarkdownCell')].map(e => e.innerText).join('\\n');
  return {markdown: md.length, bad: bad.slice(0, 5), svgless, errors,
          rawBegin: text.includes('\\\\begin'), rawDollars: (text.match(/\\$\\$/g) || []).length};
}"""


def check_math(page, expected: int) -> list[str]:
    r = page.evaluate(MATH_REPORT)
    out = []
    if r["markdown"] != expected:
        out.append(f"{r['markdown']} typeset expressions in markdown, source has {expected}")
    if r["bad"]:
        out.append(f"literal &, \\begin or \\\\ in rendered math: {r['bad']}")
    if r["svgless"] or r["errors"]:
        out.append(f"{r['svgless']} expressions without SVG, {r['errors']} TeX errors")
    if r["rawBegin"] or r["rawDollars"]:
        out.append("raw LaTeX left in the markdown text")
    return out


def move_sliders(page) -> list[str]:
    """Move every player's slider to the other end with the keyboard; the image changes."""
    problems = []
    players = page.locator(".handout-player")
    for i in range(players.count()):
        player = players.nth(i)
        img = player.locator("img")
        rng = player.locator("input[type=range]")
        player.scroll_into_view_if_needed()
        before = img.get_attribute("src")
        label_before = player.locator("output").inner_text()
        at_end = rng.evaluate("e => e.value === e.max")
        rng.focus()
        page.keyboard.press("Home" if at_end else "End")
        after = img.get_attribute("src")
        label_after = player.locator("output").inner_text()
        if before == after or label_before == label_after:
            problems.append(f"slider {i + 1} ({player.get_attribute('data-name')}) did not move")
        # its label's math typeset (an svg), no raw TeX ($k_p$) or ASCII subscript (k_p)
        shown = player.locator("label").first
        text = shown.inner_text()
        if "$" in text or "\\" in text or re.search(r"\w_\w", text):
            problems.append(f"slider {i + 1}'s label is raw text: {text!r}")
    return problems


def cut_off_in_print(page) -> list[str]:
    """In print media at the PDF's printable width, code, outputs, figures and equations
    must fit: nothing wider than the page that would be cut at the right margin."""
    page.emulate_media(media="print")
    page.set_viewport_size({"width": PRINT_WIDTH_PX, "height": 1000})
    wide = page.evaluate(
        """(w) => [...document.querySelectorAll('pre, img, mjx-container > svg, table')]
             .filter(e => e.offsetParent !== null)
             .filter(e => e.scrollWidth > e.clientWidth + 1
                          || e.getBoundingClientRect().right > w + 1)
             .map(e => e.tagName + ': '
                       + (e.textContent || e.getAttribute('src') || '').slice(0, 50))""",
        PRINT_WIDTH_PX,
    )
    page.emulate_media(media="screen")
    return wide[:5]


PAGE_REPORT = """() => {
  const visible = e => e.offsetParent !== null;
  const clipped = [...document.querySelectorAll('body *')].filter(e => {
      const st = getComputedStyle(e);
      return ['hidden', 'clip'].includes(st.overflowX) && visible(e)
             && e.scrollWidth > e.clientWidth + 1 && !e.closest('mjx-assistive-mml')
             && e.tagName !== 'MJX-ASSISTIVE-MML';
  }).map(e => e.tagName + '.' + e.className + ': ' + (e.textContent || '').slice(0, 60));
  const figs = [...document.querySelectorAll('figure.handout-figure')].map(f => [
      f.id, (f.querySelector('.handout-fignum') || {}).textContent || '',
      (f.querySelector('img') || {alt: f.getAttribute('aria-label') || ''}).alt || '']);
  const noted = [...document.querySelectorAll('.handout-note .handout-fignum')]
      .map(e => e.textContent);
  const imgs = [...document.querySelectorAll('.jp-OutputArea img')]
      .filter(i => !i.closest('.handout-player') && !i.closest('.animation'))
      .filter(i => !i.closest('figure.handout-figure')).length;
  const code = [...document.querySelectorAll('.jp-InputArea, .jp-OutputArea')]
      .map(e => e.textContent).join('\\n');
  const links = [...document.querySelectorAll('a[href]')].map(a => a.getAttribute('href'));
  const ids = [...document.querySelectorAll('[id]')].map(e => e.id);
  return {clipped: clipped.slice(0, 5), figs, noted, unfigured: imgs, code, links, ids,
          verified: document.querySelectorAll('details.handout-verified').length,
          notes: document.querySelectorAll('.handout-note').length,
          wide: document.documentElement.scrollWidth};
}"""


def page_problems(page, site: Path, name: str) -> list[str]:
    """Code that is clipped, figures unnumbered or without a real alt text, markers in
    the page, links to nowhere."""
    r = page.evaluate(PAGE_REPORT)
    out = []
    if r["clipped"]:
        out.append(f"clipped with no scrollbar: {r['clipped']}")
    numbers = [num for _, num, _ in r["figs"]]
    if r["unfigured"]:
        out.append(f"{r['unfigured']} output images outside a numbered figure")
    bad_alt = [fid for fid, _, alt in r["figs"] if not alt.strip() or "No description" in alt]
    if bad_alt:
        out.append(f"figures without an alt text: {bad_alt}")
    keys = [tuple(int(x) for x in re.findall(r"\d+", n)) for n in numbers]
    if (
        keys != sorted(keys)
        or len(set(keys)) != len(keys)
        or not all(re.fullmatch(r"Figure \d+\.\d+\.", n) for n in numbers)
    ):
        out.append(f"figure numbers not 'Figure N.k.' in order: {numbers}")
    # the figures this edition shows, and the notes standing for the student's, are
    # numbered 1, 2, 3... with no gap (a note may stand for several: "Figure 5.3, 5.4.")
    shown = sorted(
        (int(k) for n in numbers + r["noted"] for k in re.findall(r"\d+\.(\d+)", n)),
    )
    if shown != list(range(1, len(shown) + 1)):
        out.append(f"figure numbers with a gap or twice: {shown}")
    m = MARKERS.search(r["code"])
    if m:
        out.append(f"marker or tooling comment on the page: {m.group(0)!r}")
    for href in r["links"]:
        if href.startswith(("http:", "https:", "mailto:")):
            continue
        target, _, frag = href.partition("#")
        if target and not (site / name).parent.joinpath(target).exists():
            out.append(f"link to a missing file: {href}")
        elif not target and frag and frag not in r["ids"]:
            out.append(f"link to a missing anchor: {href}")
    stem, edition = split_name(name)
    if edition == "instructor" and f"student/{stem}.student.html" not in r["links"]:
        out.append("no link to the student edition")
    outside = [h for h in r["links"] if "instructor" in h or h.startswith(("..", "/"))]
    if edition == "student" and outside:  # no way from a student page to a solution
        out.append(f"links outside the student site: {outside}")
    return out


SCREEN_ZOOM = 0.75  # the template's handoutScreenZoom: smaller than that, an equation scrolls


def hidden_in_scroll_box(page) -> list[str]:
    """On screen a display equation that fits the line at 3/4 of its size or more is zoomed
    to fit, not cut at the line's end (03's (3.2) showed "(3" at 1440 px)."""
    return page.evaluate(
        """min => [...document.querySelectorAll('mjx-container[display="true"]')].map(c => {
            const svg = c.querySelector("svg"), par = c.parentElement;
            if (!svg || !par) return null;
            const right = par.getBoundingClientRect().right
                - parseFloat(getComputedStyle(par).paddingRight || 0);
            const box = svg.getBoundingClientRect();
            const fit = (right - box.left) / box.width;
            return box.right > right + 1 && fit >= min
                ? `${c.textContent.slice(0, 30)} (${Math.round(box.right - right)} px past)`
                : null;
        }).filter(x => x)""",
        SCREEN_ZOOM,
    )


def narrow_problems(page) -> list[str]:
    """At 400 px wide the page has no horizontal scroll of its own."""
    page.set_viewport_size({"width": 400, "height": 800})
    wide = page.evaluate("document.documentElement.scrollWidth")
    page.set_viewport_size({"width": 1100, "height": 900})
    return [f"{wide} px wide at a 400 px viewport"] if wide > 401 else []


def pdf_outline(pdf: Path) -> list[str]:
    """The bookmark titles of a PDF, read from its outline dictionaries (chromium writes
    them as plain objects: no object streams)."""
    raw = pdf.read_bytes()
    if b"/Outlines" not in raw:
        return []
    titles = []
    for m in re.finditer(rb"/Title\s*(<[0-9A-Fa-f\s]+>|\((?:\\.|[^\\)])*\))", raw):
        t = m.group(1)
        if t.startswith(b"<"):
            b = bytes.fromhex(re.sub(rb"\s", b"", t[1:-1]).decode())
            titles.append(
                b[2:].decode("utf-16-be") if b[:2] == b"\xfe\xff" else b.decode("latin-1")
            )
        else:
            titles.append(re.sub(rb"\\([()\\])", rb"\1", t[1:-1]).decode("latin-1"))
    return titles


def broken_numbers(pdf_txt: str, page_txt: str) -> list[str]:
    """PDF lines that start with a fragment of a longer token of the page: a number or a
    name broken across lines (``0e+00`` of ``2.0000e+00``). The page's own tokens that start
    that way are no break."""
    starts = set()
    for tok in page_txt.split():
        for cut in range(min(len(tok), 40)):
            starts.add(tok[cut:])
    whole = set(page_txt.split())
    bad = []
    for line in pdf_txt.splitlines():
        first = line.strip().split(" ")[0] if line.strip() else ""
        if not first or not re.match(r"[\d.]", first):
            continue
        if first not in whole and first in starts:
            bad.append(line.strip()[:60])
    return bad


INLINE_TAGS = re.compile(r"</?(?:span|a|em|strong|code|b|i|sub|sup|mark|kbd)\b[^>]*>")


def page_tokens_text(page_html: str) -> str:
    """A page's text as a reader sees its words: inline tags (a highlighted code token's
    ``<span>``, a link) join what they split, block tags separate (``(b * b + t) ** 2))``
    is the token ``2))``, not ``2`` and ``))``)."""
    src = re.sub(r"<(script|style|svg)\b.*?</\1>", " ", page_html, flags=re.S)
    src = re.sub(r'<span class="hl"', " <span", src)  # a line of a <pre> (hang_lines)
    src = INLINE_TAGS.sub("", src)
    return html.unescape(re.sub(r"<[^>]+>", " ", src))


def pdf_text(pdf: Path) -> str:
    return subprocess.run(
        [PDFTOTEXT, "-layout", str(pdf), "-"], capture_output=True, text=True, check=True
    ).stdout


def pdf_pages(pdf: Path) -> tuple[int, tuple[float, float]]:
    """Number of pages and the page size in points (pdfinfo)."""
    info = subprocess.run(["pdfinfo", str(pdf)], capture_output=True, text=True, check=True)
    n = int(re.search(r"^Pages:\s+(\d+)", info.stdout, flags=re.M).group(1))
    size = re.search(r"^Page size:\s+([\d.]+) x ([\d.]+) pts", info.stdout, flags=re.M)
    return n, (float(size.group(1)), float(size.group(2)))


def pdf_screenshots(pdf: Path, shots: Path) -> None:
    folder = shots / "pdf"
    folder.mkdir(exist_ok=True)
    if shutil.which("pdftoppm"):
        subprocess.run(
            ["pdftoppm", "-r", "45", "-png", str(pdf), str(folder / pdf.stem)], check=True
        )


def check_pdf(
    pdf: Path, problems: list[str], paper=PAPERS[""], text: str | None = None
) -> list[str]:
    """The paper size, page count, footer and problems of ``pdf`` (``text``: its
    ``pdf_text``, read here if not given)."""
    if not pdf.exists():
        return [f"{pdf.name} was not written"]
    if PDFTOTEXT is None:
        pytest.skip("pdftotext not found (Debian's poppler-utils)")
    n, (w, h) = pdf_pages(pdf)
    text = pdf_text(pdf) if text is None else text
    out = []
    if abs(w - paper[0]) > 1.5 or abs(h - paper[1]) > 1.5:  # chromium rounds to 1/100 in
        out.append(f"{pdf.name}: page {w} x {h} pt, not {paper[0]} x {paper[1]}")
    if not 1 <= n <= 80:
        out.append(f"{pdf.name}: {n} pages")
    if f"page {n} of {n}" not in text:
        out.append(f"{pdf.name}: no 'page {n} of {n}' footer on its last page")
    missing = [p for p in problems if not re.search(rf"\b{re.escape(p)}\b", text)]
    if missing:
        out.append(f"{pdf.name}: problems missing from its text: {missing}")
    return out


# Defects of the handouts found by these checks on the full build (issue 22, open), each
# expected to fail until fixed (strict: a fix makes the test say so)
KNOWN_DEFECTS: dict[tuple[str, str], str] = {}


def _pages(kind: str) -> list:
    return [
        pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=KNOWN_DEFECTS[(kind, n)]))
        if (kind, n) in KNOWN_DEFECTS
        else n
        for n in PAGES
    ]


def test_index_lists_problems_and_summaries(browser, site, shots):
    ctx, page, problems = open_offline(browser, (site / "index.html").as_uri())
    hrefs = page.eval_on_selector_all("a", "els => els.map(e => e.getAttribute('href'))")
    text = page.inner_text("body")
    page.screenshot(path=str(shots / "index.png"), full_page=True)
    ctx.close()
    assert not problems, problems
    assert set(PAGES) <= set(hrefs)
    for path in notebooks():
        for p in handouts.problems_of(read(path)):
            if re.fullmatch(r"P\d+", p):
                assert f"{path.stem}.instructor.html#{p}" in hrefs
        summary = handouts.lead_of(read(path), path.stem)["summary"]
        assert summary and summary[:40] in " ".join(text.split()), path.name
    # the student site's index: its own pages, nothing of the instructor edition
    ctx, page, problems = open_offline(browser, (site / "student" / "index.html").as_uri())
    hrefs = page.eval_on_selector_all("a", "els => els.map(e => e.getAttribute('href'))")
    page.screenshot(path=str(shots / "student.index.png"), full_page=True)
    ctx.close()
    assert not problems, problems
    assert {Path(p).name for p in PAGES if p.startswith("student/")} <= set(hrefs)
    assert not [h for h in hrefs if "instructor" in h or h.startswith(("..", "/"))], hrefs


def missing_anchors(page, path: Path) -> list[str]:
    """The problems of ``path`` (P22, ...) without exactly one element of that id on its
    instructor page (``05_ship_steering.instructor.html#P26`` opens P26's section)."""
    probs = [p for p in handouts.problems_of(read(path)) if re.fullmatch(r"P\d+", p)]
    return [p for p in probs if page.locator(f"[id='{p}']").count() != 1]


ANIMATED = {"08_formation_nyquist.instructor.html"}  # pages that must hold an animation


def animation_problems(page, shots: Path, name: str) -> list[str]:
    """Every ``to_jshtml`` animation on the page advances after Play, offline (then is
    paused again, for the page's other checks); a page of ``ANIMATED`` has one."""
    out = []
    anims = page.locator("div.animation")
    if name in ANIMATED and anims.count() == 0:
        out.append("no to_jshtml animation on the page")
    for i in range(anims.count()):
        anim = anims.nth(i)
        img = anim.locator("img").first
        img.scroll_into_view_if_needed()
        first = img.get_attribute("src")
        anim.locator("button[title='Play']").click(timeout=5000)
        page.wait_for_timeout(1500)
        later = img.get_attribute("src")
        if i == 0:
            page.screenshot(path=str(shots / f"{Path(name).stem}.animation.png"))
        anim.locator("button[title='Pause']").click(timeout=5000)
        if first == later:
            out.append(f"animation {i + 1} did not advance after Play")
    return out


@pytest.mark.parametrize("name", _pages("page"))
def test_page_offline_math_sliders_size(browser, site, shots, name):
    """Each page, loaded once for all its checks: offline, its math, sliders, figures,
    links, size, print width and narrow screens, and (instructor pages) its problem
    anchors and its animations."""
    stem, edition = split_name(name)
    path = next(p for p in notebooks() if p.stem == stem)
    ctx, page, problems = open_offline(browser, (site / name).as_uri())
    anchors = missing_anchors(page, path) if edition == "instructor" else []
    animation = animation_problems(page, shots, name)
    imgs = page.eval_on_selector_all(
        "img", "els => els.map(e => [e.complete && e.naturalWidth > 0, e.src.slice(0, 30)])"
    )
    broken = [src for ok, src in imgs if not ok]
    math = check_math(page, expected_math(path, edition))
    n_players = page.locator(".handout-player").count()
    sliders = move_sliders(page)
    page.evaluate("window.scrollTo(0, 0)")
    shot = Path(name).name
    page.screenshot(path=str(shots / shot.replace(".html", ".png")))
    cut = cut_off_in_print(page)
    apparatus = page_problems(page, site, name)
    narrow = narrow_problems(page)
    page.emulate_media(media="screen")
    page.set_viewport_size({"width": 1100, "height": 900})
    scrolled = hidden_in_scroll_box(page)
    players = expected_players(path, edition)
    too_big = (site / name).stat().st_size > MAX_PAGE_BYTES
    found = [scrolled, cut, apparatus, narrow, problems, broken, math, sliders, too_big,
             anchors, animation]  # fmt: skip
    if any(found) or n_players != players or (edition == "instructor" and not imgs):
        page.evaluate("window.scrollTo(0, 0)")  # the evidence: the whole page
        page.evaluate("window.scrollTo(0, 0)")
        page.screenshot(path=str(shots / shot.replace(".html", ".full.png")), full_page=True)
    ctx.close()
    assert not scrolled, f"equations past the line at 1100 px that fit zoomed: {scrolled}"
    assert not cut, f"cut off at the right margin in print: {cut}"
    assert not apparatus, apparatus
    assert not narrow, narrow
    assert not problems, problems
    assert not broken, f"images that did not load: {broken}"
    if edition == "instructor":
        assert imgs, "an instructor page with no figure"
    assert not math, math
    assert n_players == players
    assert not sliders, sliders
    assert not too_big, f"{name}: {(site / name).stat().st_size} bytes"
    assert not anchors, f"{name}: no single anchor for {anchors}"
    assert not animation, animation


@pytest.mark.parametrize("name", _pages("pdf"))
def test_pdf_pages_and_problems(site, shots, name):
    """A4 and Letter, numbered pages naming the problems, bookmarks from the headings, no
    number or name broken across lines."""
    stem, edition = split_name(name)
    path = next(p for p in notebooks() if p.stem == stem)
    if not Path(handouts.CHROMIUM).exists():
        pytest.skip("chromium missing: make handouts skips the PDFs")
    probs = [p for p in handouts.problems_of(read(path)) if re.fullmatch(r"P\d+", p)]
    sections = [t for t, _ in handouts.sections_of(read(path))]
    page_txt = page_tokens_text((site / name).read_text(encoding="utf-8"))
    bad = []
    for suffix, paper in PAPERS.items():
        pdf = site / name.replace(".html", f"{suffix}.pdf")
        text = pdf_text(pdf) if pdf.exists() and PDFTOTEXT is not None else None
        found = check_pdf(pdf, probs, paper, text)
        if text is not None:
            outline = pdf_outline(pdf)
            if len(outline) < len(sections):
                found.append(f"{pdf.name}: {len(outline)} bookmarks for {len(sections)} sections")
            broken = broken_numbers(text, page_txt)
            if broken:
                found.append(f"{pdf.name}: lines starting inside a number or name: {broken[:5]}")
            if found:  # the evidence: every page of this PDF
                pdf_screenshots(pdf, shots)
        bad += found
    assert not bad, bad


def test_fixture_site(browser, fixture_site, shots):
    """The converted fixture: math of every kind, a working player, anchors, navigation,
    a PDF; the old-style one still builds."""
    out, src = fixture_site
    converted, old = src
    name = f"{converted.stem}.instructor.html"
    ctx, page, problems = open_offline(browser, (out / name).as_uri() + "#P91")
    math = check_math(page, expected_math(converted, "instructor"))
    sliders = move_sliders(page)
    n_players = page.locator(".handout-player").count()
    toc = page.eval_on_selector_all(".handout-toc a", "els => els.map(e => e.textContent)")
    nav = page.eval_on_selector_all(".handout-nav a", "els => els.map(e => e.getAttribute('href'))")
    target = page.evaluate(
        "() => { const t = document.querySelector(':target');"
        " return t && [t.id, t.parentElement.tagName, t.parentElement.textContent]; }"
    )
    static_hidden = page.evaluate(
        "() => { const p = document.querySelector('.handout-player');"
        " const s = p.closest('figure').querySelector('img.handout-static');"
        " return getComputedStyle(s).display === 'none'; }"
    )
    page.screenshot(path=str(shots / "fixture.instructor.png"), full_page=True)
    apparatus = page_problems(page, out, name)
    book = page.evaluate(
        r"""() => ({
          caption: document.querySelector('figure.handout-figure figcaption').textContent,
          alt: document.querySelector('figure.handout-figure img').alt,
          eqref: [...document.querySelectorAll('.jp-MarkdownCell mjx-container a')]
                   .map(a => [a.getAttribute('href'), a.closest('mjx-container').textContent]),
          tags: [...document.querySelectorAll('.jp-MarkdownCell mjx-container')]
                   .map(m => m.textContent).filter(t => /\(91\.\d+\)/.test(t)).length,
          xrefs: [...document.querySelectorAll('a.xref, .jp-MarkdownCell a[href$=".html"]')]
                   .map(a => [a.getAttribute('href'), a.textContent]),
        })"""
    )
    page.emulate_media(media="print")
    player_in_print = page.evaluate(
        "getComputedStyle(document.querySelector('.handout-player')).display"
    )
    ctx.close()
    assert not problems, problems
    assert not math, math
    assert n_players == 1 and not sliders, sliders
    sections = ["1. The lag and its step response (P90)", "2. The gain's margin (P91)"]
    assert [t.rstrip("¶") for t in toc] == [*sections, "Discussion"]
    assert "index.html" in nav and f"{old.stem}.instructor.html" in nav
    assert target and target[:2] == ["P91", "H2"] and "(P91)" in target[2], target
    assert static_hidden and player_in_print == "none"
    assert not apparatus, apparatus
    assert book["caption"].startswith("Figure 91.1. The step response"), book
    assert book["alt"] == "The step response y(t) under the gain kp (the slider's value).", book
    assert book["tags"] >= 4, book  # the display equations are numbered (91.k)
    assert any("(91." in text for _, text in book["eqref"]), book  # \eqref, a link
    assert ["#sec-2", "section 2"] in book["xrefs"], book
    assert ["92_old_style.instructor.html", "the old notebook"] in book["xrefs"], book
    assert ["92_old_style.instructor.html", "notebook 92"] in book["xrefs"], book
    assert not check_pdf(out / name.replace(".html", ".pdf"), ["P90", "P91"])
    # the old-style notebook: no lead, no sections with problems, still a page with math
    ctx, page, problems = open_offline(
        browser, (out / "student" / f"{old.stem}.student.html").as_uri()
    )
    math = check_math(page, expected_math(old, "student"))
    ctx.close()
    assert not problems and not math, (problems, math)


def test_page_tokens_join_highlighted_code():
    page = (
        '<pre><span class="hl"><span class="mi">2</span><span class="p">))</span></span>'
        '<span class="hl">x</span></pre><p>a</p><p>b</p>'
    )
    assert page_tokens_text(page).split() == ["2))", "x", "a", "b"]


def test_broken_numbers_finds_a_number_split_across_lines():
    page = "Nv = -0.00385 and x = 2.0000e+00, [[0.0498]] 1. Steps"
    assert broken_numbers("Nv = -\n0.00385 and x = 2.000\n0e+00,\n1. Steps", page) == [
        "0.00385 and x = 2.000",
        "0e+00,",
    ]
    assert broken_numbers("Nv = -0.00385 and\nx = 2.0000e+00, [[0.0498]]\n1. Steps", page) == []


def test_search_and_sidebar_work_offline(browser, fixture_site, shots):
    """The search box finds a word of the other notebook's page (and of this one) with no
    network, links to its section; on a wide screen the contents stay beside the page
    while it scrolls."""
    out, src = fixture_site
    converted, old = src
    assert (out / "search-index.js").exists()
    student = out / "student"
    ctx, page, problems = open_offline(
        browser, (student / f"{converted.stem}.student.html").as_uri()
    )
    box = page.locator(".handout-search input")
    box.fill("something display")  # both words in the old-style notebook's section only
    hits = page.eval_on_selector_all(
        ".handout-search-results a", "els => els.map(e => e.getAttribute('href'))"
    )
    page.screenshot(path=str(shots / "search.png"))
    box.fill("margin delay")  # section 2 of this notebook, in both editions
    local = page.eval_on_selector_all(
        ".handout-search-results a", "els => els.map(e => e.getAttribute('href'))"
    )
    box.fill("zyzzyva")
    none = page.inner_text(".handout-search-results")
    page.set_viewport_size({"width": 1500, "height": 700})
    page.evaluate("window.scrollTo(0, document.body.scrollHeight)")
    toc = page.evaluate(
        "() => { const t = document.querySelector('.handout-toc');"
        " const r = t.getBoundingClientRect();"
        " return [r.top, r.bottom, r.right, getComputedStyle(t).position]; }"
    )
    main_left = page.evaluate("document.querySelector('main').getBoundingClientRect().left")
    page.screenshot(path=str(shots / "sidebar.png"))
    page.set_viewport_size({"width": 400, "height": 800})
    narrow = page.evaluate("document.documentElement.scrollWidth")
    ctx.close()
    assert not problems, problems
    assert hits and all(h.startswith(f"{old.stem}.") for h in hits), hits
    assert f"{converted.stem}.student.html#sec-2" not in local  # anchors are heading ids
    assert any(h.startswith(f"{converted.stem}.student.html#") for h in local), local
    # the student site's search finds student pages only (the instructor site's, both)
    assert not [h for h in hits + local if "instructor" in h], (hits, local)
    assert "No section" in none
    assert toc[3] == "fixed" and 0 <= toc[0] < 700 and toc[2] <= main_left + 1, (toc, main_left)
    assert narrow <= 401, narrow
