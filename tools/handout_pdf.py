"""The handouts' PDFs and screenshots (:mod:`tools.handouts`, step 3): Debian's chromium
driven by Playwright (no browser download), offline."""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import html
import os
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
    """Prints pages to PDF in its own thread: one chromium for the whole build, started at
    the first page that :func:`from_cache` does not hold, printing ``tabs`` pages at a time
    (each in a browser context of its own, so in a renderer process of its own: loading a
    page and laying it out for print is single-threaded work of that page's renderer).
    Playwright's async API on the thread's own asyncio loop: :meth:`submit` hands a page
    over from any thread, :meth:`close` waits for every page and returns the PDFs."""

    def __init__(self, tabs: int = 2) -> None:
        self.tabs = max(1, tabs)
        self.written: list[Path] = []
        # (page, seconds to print its PDFs, {step: seconds}: "cached" (1.0 if copied from
        # the cache), "start" (chromium and the tab), "load", and each paper's print)
        self.seconds: list[tuple[str, float, dict]] = []
        self.error: BaseException | None = None
        self.loop = asyncio.new_event_loop()
        self.jobs: asyncio.Queue = asyncio.Queue()
        self.thread = threading.Thread(target=self._run, name="pdf-printer", daemon=True)
        self.thread.start()

    def submit(self, src: Path, title: str, edition: str) -> None:
        self.loop.call_soon_threadsafe(self.jobs.put_nowait, (src, title, edition))

    def close(self) -> list[Path]:
        for _ in range(self.tabs):
            self.loop.call_soon_threadsafe(self.jobs.put_nowait, None)
        self.thread.join()
        self.loop.close()
        if self.error is not None:
            raise RuntimeError(f"printing the PDFs failed: {self.error}") from self.error
        return self.written

    def _run(self) -> None:
        try:
            self.loop.run_until_complete(self._main())
        except BaseException as exc:  # reported by close()
            self.error = self.error or exc

    async def _main(self) -> None:
        async with contextlib.AsyncExitStack() as stack:
            browser = None
            starting = asyncio.Lock()

            async def start():
                nonlocal browser
                async with starting:  # one chromium, started by the first tab needing it
                    if browser is None:
                        browser = await stack.enter_async_context(offline_browser())
                return browser

            await asyncio.gather(*(self._tab(start) for _ in range(self.tabs)))

    async def _tab(self, start) -> None:
        page = None
        while (job := await self.jobs.get()) is not None:
            if self.error is not None:
                continue  # another tab failed: let close() finish
            t0 = time.perf_counter()
            steps: dict = {"cached": 1.0}
            try:
                done = from_cache(*job)
                if done is None:
                    steps["cached"] = 0.0
                    if page is None:
                        ctx = await (await start()).new_context()
                        await ctx.route("**/*", _offline_route)
                        page = await ctx.new_page()
                        steps["start"] = time.perf_counter() - t0
                    src, title, edition = job
                    done = await print_pdf(page, src, title, edition, steps=steps)
                    to_cache(src, done, title, edition)
            except BaseException as exc:
                self.error = exc
                continue
            self.written.extend(done)
            self.seconds.append((job[0].stem, time.perf_counter() - t0, steps))


@contextlib.asynccontextmanager
async def offline_browser():
    """A fresh chromium (Playwright's async API) for offline pages."""
    from playwright.async_api import async_playwright

    async with async_playwright() as p:
        browser = await p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS)
        try:
            yield browser
        finally:
            await browser.close()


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


async def _offline_route(route) -> None:
    if route.request.url.startswith(("file:", "data:", "blob:")):
        await route.continue_()
    else:
        await route.abort()


def pdf_path(src: Path, paper: str) -> Path:
    """``05_x.student.html`` -> ``05_x.student.pdf`` (A4), ``05_x.student.letter.pdf``."""
    return src.with_name(f"{src.stem}{PAPERS[paper]}.pdf")


async def print_pdf(
    page, src: Path, title: str, edition: str, steps: dict | None = None
) -> list[Path]:
    """Print one HTML page to its PDFs beside it, A4 and Letter (``steps`` gets the wall
    time of loading the page and of each paper's print)."""
    steps = {} if steps is None else steps
    t0 = time.perf_counter()
    # The page is loaded already in print media at the first paper's line (the tab stays
    # in print media from page to page): it is laid out once for print, not first for
    # the screen and again on each switch of media.
    first = next(iter(PAPERS))
    await page.set_viewport_size({"width": LINE_PX[first], "height": 1000})
    await page.emulate_media(media="print")
    await page.goto(src.as_uri(), wait_until="load")
    steps["load"] = time.perf_counter() - t0
    written = []
    for paper in PAPERS:
        t0 = time.perf_counter()
        pdf = pdf_path(src, paper)
        # the page laid out for print at this paper's line, so that its script zooms the
        # display equations wider than the line to fit (handoutFitMath)
        if paper != first:
            await page.set_viewport_size({"width": LINE_PX[paper], "height": 1000})
        await page.evaluate("() => window.handoutFitMath && window.handoutFitMath()")
        await page.pdf(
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
    for pdf in pdfs if pdftoppm is not None else []:
        (shots / "pdf").mkdir(exist_ok=True)
        prefix = shots / "pdf" / pdf.stem
        assert pdftoppm is not None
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
