"""The handouts' PDFs and screenshots (:mod:`tools.handouts`, step 3): Debian's chromium
driven by Playwright (no browser download), offline."""

from __future__ import annotations

import contextlib
import hashlib
import html
import os
import queue
import shutil
import subprocess
import threading
import time
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
# Two PDFs per page, one per paper (A4: 595 x 842 pt, Letter: 612 x 792 pt), with a
# document outline (bookmarks) from the headings and tagged for assistive technology.
PAPERS = {"A4": "", "Letter": ".letter"}  # paper -> suffix before ".pdf"
PDF_MARGIN = {"top": "14mm", "bottom": "16mm", "left": "14mm", "right": "14mm"}
# the printed line of each paper (its width less the side margins) in CSS px (96 per inch)
LINE_PX = {"A4": int((210 - 28) / 25.4 * 96), "Letter": int((8.5 * 25.4 - 28) / 25.4 * 96)}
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
        # (page, seconds to print its PDFs, {step: seconds}: "cached" (1.0 if copied from
        # the cache), "start" (chromium), "load", and each paper's print)
        self.seconds: list[tuple[str, float, dict]] = []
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
            with contextlib.ExitStack() as stack:
                page = None  # chromium starts at the first page the cache does not hold
                while (job := self.jobs.get()) is not None:
                    t0 = time.perf_counter()
                    steps: dict = {"cached": 1.0}
                    done = from_cache(*job)
                    if done is None:
                        steps["cached"] = 0.0
                        if page is None:
                            page = stack.enter_context(browser_page())
                            steps["start"] = time.perf_counter() - t0
                        done = print_pdf(page, *job, steps=steps)
                        to_cache(job[0], done, *job[1:])
                    self.written.extend(done)
                    self.seconds.append((job[0].stem, time.perf_counter() - t0, steps))
        except BaseException as exc:  # reported by close()
            self.error = exc
            while self.jobs.get() is not None:  # let close() finish
                pass


@contextlib.contextmanager
def browser_page():
    """A page of a fresh offline chromium (Playwright's sync API, in the calling thread)."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS)
        try:
            ctx = browser.new_context()
            ctx.route("**/*", _offline_route)
            yield ctx.new_page()
        finally:
            browser.close()


# --- the PDFs of a page unchanged since a build printed them ---------------------------
# build/pdf-cache/<key>.pdf, the key a digest of the HTML, its title and edition, the
# paper, this module's code and the chromium binary: a page whose HTML did not change
# is not printed again (the notebooks nobody touched, the tests' second build).
# HANDOUT_PDF_CACHE names another folder (the benchmark's fresh builds).
PDF_CACHE = Path(
    os.environ.get("HANDOUT_PDF_CACHE", Path(__file__).resolve().parents[1] / "build" / "pdf-cache")
)
PDF_CACHE_DAYS = 14  # entries unused for longer are removed


def cache_key(src: Path, title: str, edition: str, paper: str) -> str:
    h = hashlib.sha256()
    for part in (src.read_bytes(), title.encode(), edition.encode(), paper.encode()):
        h.update(len(part).to_bytes(8, "little") + part)
    h.update(Path(__file__).read_bytes())
    binary = Path(CHROMIUM)
    st = binary.stat() if binary.exists() else None
    h.update(f"{CHROMIUM}:{st and st.st_size}:{st and st.st_mtime_ns}".encode())
    return h.hexdigest()[:32]


def from_cache(src: Path, title: str, edition: str) -> list[Path] | None:
    """The PDFs of ``src`` copied from the cache, or None if it lacks one of them."""
    entries = [PDF_CACHE / f"{cache_key(src, title, edition, paper)}.pdf" for paper in PAPERS]
    if not all(e.exists() for e in entries):
        return None
    written = []
    for entry, paper in zip(entries, PAPERS, strict=True):
        shutil.copyfile(entry, pdf_path(src, paper))
        entry.touch()
        written.append(pdf_path(src, paper))
    return written


def to_cache(src: Path, pdfs: list[Path], title: str, edition: str) -> None:
    PDF_CACHE.mkdir(parents=True, exist_ok=True)
    for pdf, paper in zip(pdfs, PAPERS, strict=True):
        entry = PDF_CACHE / f"{cache_key(src, title, edition, paper)}.pdf"
        tmp = entry.with_suffix(f".{os.getpid()}.tmp")
        shutil.copyfile(pdf, tmp)
        tmp.replace(entry)  # whole or absent, with parallel builds
    old = time.time() - PDF_CACHE_DAYS * 86400
    for entry in PDF_CACHE.glob("*.pdf"):
        with contextlib.suppress(OSError):
            if entry.stat().st_mtime < old:
                entry.unlink()


def _offline_route(route) -> None:
    if route.request.url.startswith(("file:", "data:", "blob:")):
        route.continue_()
    else:
        route.abort()


def pdf_path(src: Path, paper: str) -> Path:
    """``05_x.student.html`` -> ``05_x.student.pdf`` (A4), ``05_x.student.letter.pdf``."""
    return src.with_name(f"{src.stem}{PAPERS[paper]}.pdf")


def print_pdf(page, src: Path, title: str, edition: str, steps: dict | None = None) -> list[Path]:
    """Print one HTML page to its PDFs beside it, A4 and Letter (``steps`` gets the wall
    time of loading the page and of each paper's print)."""
    steps = {} if steps is None else steps
    t0 = time.perf_counter()
    page.goto(src.as_uri(), wait_until="load")
    steps["load"] = time.perf_counter() - t0
    written = []
    for paper in PAPERS:
        t0 = time.perf_counter()
        pdf = pdf_path(src, paper)
        # the page laid out for print at this paper's line, so that its script zooms the
        # display equations wider than the line to fit (handoutFitMath)
        page.set_viewport_size({"width": LINE_PX[paper], "height": 1000})
        page.emulate_media(media="print")
        page.evaluate("() => window.handoutFitMath && window.handoutFitMath()")
        page.pdf(
            path=str(pdf),
            format=paper,
            margin=PDF_MARGIN,
            print_background=True,
            display_header_footer=True,
            header_template="<span></span>",
            footer_template=footer_template(title, edition),
            outline=True,
            tagged=True,
        )
        written.append(pdf)
        steps[paper] = time.perf_counter() - t0
    page.emulate_media(media="screen")
    return written


def screenshots(site: Path, shots: Path) -> list[Path]:
    """PNGs of every page of ``site``: the top of each HTML page, the whole page, and every
    PDF page (pdftoppm), for a person to look at."""
    shots.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    # the student site (student/) too; its index is shot as student.index
    htmls = sorted(site.glob("*.html")) + sorted(site.glob("student/*.html"))
    if Path(CHROMIUM).exists():
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(max_workers=1) as pool:
            written += pool.submit(_html_shots, htmls, shots).result()
    pdftoppm = shutil.which("pdftoppm")
    pdfs = sorted(site.glob("*.pdf")) + sorted(site.glob("student/*.pdf"))
    for pdf in pdfs if pdftoppm else []:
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
                name = (
                    "student.index"
                    if src.parent.name == "student" and src.stem == "index"
                    else src.stem
                )
                top, full = shots / f"{name}.png", shots / f"{name}.full.png"
                page.screenshot(path=str(top))
                page.screenshot(path=str(full), full_page=True)
                written += [top, full]
        finally:
            browser.close()
    return written
