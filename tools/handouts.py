"""Build the handouts (``make handouts``): HTML and PDF, instructor and student editions.

For every notebook, ``build/handouts/`` gets ``NN_x.instructor.html``, ``NN_x.student.html``
(solutions stubbed, solution cells and outputs removed; see :mod:`tools.student`), a PDF of
each, and ``index.html`` listing the problem sets with the problems each covers.

1. **Execute** each notebook (nbclient, two at a time on two cores), then, in the same
   kernel, call :func:`course_lib.notebook.slider_frames` to render every position of the
   sliders that ``handout_slider`` recorded (:mod:`tools.executed`: the execution the
   tests check, reused from ``build/executed/`` while nothing it depends on changed).
2. **Render** each edition (:mod:`tools.handout_render`, :mod:`tools.handout_nav`) with
   nbconvert (template ``tools/templates/offline``): every ``$…$``, ``$$…$$`` and LaTeX
   environment in markdown, and every LaTeX output, is typeset to SVG at build time by
   MathJax 3 under node (``tools/mathjax``, installed with ``npm ci`` from the committed
   lock file); a table of contents, previous/next links and an anchor per problem
   (``#P26``) are added; after each ``handout_slider`` figure an offline player (a range
   input over the precomputed frames) is embedded.
3. **Print** each page to PDF (:mod:`tools.handout_pdf`) with Debian's chromium driven
   by Playwright (no browser download); without chromium the HTML is still written and
   the PDFs are reported as skipped.

The pages load nothing from the network: no CDN script, font or stylesheet.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import re
import shutil
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import nbformat

from .executed import Execution, executed
from .handout_cells import chapter_of, number_figures
from .handout_nav import (  # noqa: F401  (the handout API, used by the tests)
    finish,
    index_page,
    lead_of,
    nav_html,
    problems_of,
    sections_of,
    toc_html,
)
from .handout_pdf import CHROMIUM, CHROMIUM_FLAGS, PdfPrinter, screenshots  # noqa: F401
from .handout_render import (  # noqa: F401
    SLIDER_META,
    HandoutRenderer,
    Page,
    PageState,
    ensure_mathjax,
    hang_pres,
    player_html,
    prepare,
    render,
    slider_players,
    typeset,
)
from .handout_search import sections as search_sections
from .handout_search import write_index
from .nbtools import BUILD, ROOT, notebooks, read
from .student import student_notebook

OUT = BUILD / "handouts"
EDITIONS = ("instructor", "student")
# The student edition is a site of its own, ``build/handouts/student/``: its pages, PDFs,
# index and search index, and nothing of the instructor edition (no worked solution,
# hidden test or key value is reachable from a student page, its links or its search).
# The instructor site (``build/handouts/``) links to it and searches both editions.
STUDENT_DIR = "student"


def edition_dir(out: Path, edition: str) -> Path:
    """The folder of an edition's pages: ``out`` (instructor) or ``out/student``."""
    return out / STUDENT_DIR if edition == "student" else out


# --- 1. execution and slider frames (tools.executed) -----------------------------------
class NotebookFailed(RuntimeError):
    """A notebook raised while the handout build executed it."""


def execute(
    path: Path, timeout: int | None = None
) -> tuple[nbformat.NotebookNode, list[dict], float, bool]:
    """The execution of ``path`` in a fresh kernel, its sliders' frames rendered there
    (:func:`tools.executed.executed`: from ``build/executed/`` when nothing it depends on
    changed, as when the tests have run it already).

    ``timeout``: the time limit of one cell, s (default :func:`tools.nbtools.cell_timeout`);
    a cell that times out, or a kernel that dies, runs the notebook once more (see
    :func:`tools.nbtools.execute`). Returns the executed, normalised notebook (widget
    views dropped), the frames of every ``handout_slider`` in call order, the wall
    time in seconds of the execution (of the run that made it) and whether it was read
    from ``build/executed/``. Raises :class:`NotebookFailed` if a cell raised.
    """
    run: Execution = executed(path, timeout=timeout)
    if run.errors():
        raise NotebookFailed(f"{path.name}: {run.errors()[0]}")
    run.notebook = current_text(run.notebook, read(path))
    if run.frames:
        n = sum(len(f["frames"]) for f in run.frames)
        how = "from build/executed" if run.cached else "rendered"
        print(f"{path.stem}: {n} slider frames {how}", flush=True)
    return run.notebook, run.frames, run.seconds, run.cached


def current_text(done: nbformat.NotebookNode, source: nbformat.NotebookNode):
    """The notebook as it is now, with the outputs of ``done``. An execution is reused
    (:mod:`tools.executed`) while the code cells are unchanged, whatever their markdown
    and metadata (captions, student notes) say: those come from the source."""
    code = [c for c in done.cells if c.cell_type == "code"]
    mine = [c for c in source.cells if c.cell_type == "code"]
    if [c.source for c in code] != [c.source for c in mine]:
        return done  # not the same program (cannot happen with a matching key)
    new = nbformat.from_dict(json.loads(json.dumps(source)))
    for cell, ran in zip((c for c in new.cells if c.cell_type == "code"), code, strict=True):
        cell.outputs = ran.outputs
        cell.execution_count = ran.get("execution_count")
    return new


def _execute_job(path: str) -> tuple[str, list[dict], float, bool]:
    nb, frames, seconds, cached = execute(Path(path))
    return nbformat.writes(nb), frames, seconds, cached


# --- the build ----------------------------------------------------------------------------
def neighbours(paths: list[Path], stem: str, edition: str) -> tuple[str | None, str | None]:
    """The previous and next pages of the same edition (in file order)."""
    stems = [p.stem for p in paths]
    k = stems.index(stem)
    prev = f"{stems[k - 1]}.{edition}.html" if k > 0 else None
    nxt = f"{stems[k + 1]}.{edition}.html" if k + 1 < len(stems) else None
    return prev, nxt


def write_notebook_pages(
    path: Path,
    nb: nbformat.NotebookNode,
    sliders: list[dict],
    paths: list[Path],
    out: Path,
    log,
    seconds: dict | None = None,
) -> tuple[list[Page], list[Path], int]:
    """Both editions of one executed notebook: render, typeset, navigate, write
    (``seconds`` gets the wall time of each step: render, typeset, write)."""
    seconds = {} if seconds is None else seconds
    t0 = time.perf_counter()
    stem = path.stem
    nb = nbformat.from_dict(json.loads(json.dumps(nb)))
    number_figures(nb, stem)
    student = student_notebook(nb, path.name)
    number_figures(student, stem)  # the figures it shows and the notes standing for figures
    stems = [p.stem for p in paths]
    pages = [
        render(nb, stem, "instructor", sliders, stems),
        render(student, stem, "student", sliders, stems),
    ]
    # display equations of the markdown are numbered (N.k); LaTeX outputs are not
    exprs = [[(t, d, d and w == "markdown") for t, d, w in p.state.math] for p in pages]
    t1 = time.perf_counter()
    mj = typeset(exprs, [chapter_of(stem)] * len(pages))
    t2 = time.perf_counter()
    written, errors = [], 0
    for page, typeset_page in zip(pages, mj["pages"], strict=True):
        for j, msg in typeset_page["errors"]:
            log(f"{page.name}: TeX error in {page.state.math[j][0]!r}: {msg}")
            errors += 1
        prev, nxt = neighbours(paths, stem, page.edition)
        target = edition_dir(out, page.edition) / page.name
        text = finish(page, typeset_page, mj["css"], prev, nxt)
        target.write_text(text, encoding="utf-8")
        page.search = search_sections(text, page.name, page.title, page.edition)
        written.append(target)
    seconds.update(render=t1 - t0, typeset=t2 - t1, write=time.perf_counter() - t2)
    return pages, written, errors


def section_targets(nb: nbformat.NotebookNode) -> dict[str, str]:
    """Each non-numbered item of the sections' problem lists (``thesis §4``) -> the anchor
    of the first numbered section naming it (``sec-4``, which the renderer puts there)."""
    found: dict[str, str] = {}
    for title, probs in sections_of(nb):
        m = re.match(r"(\d+)\.\s", title)
        if m is None:
            continue
        for item in probs:
            found.setdefault(item, f"sec-{m.group(1)}")
    return found


def index_row(path: Path, nb: nbformat.NotebookNode, editions=EDITIONS) -> dict:
    """One problem set of an index page: the files of ``editions``, relative to the
    folder of the first (the instructor site's index links into ``student/``)."""
    info = lead_of(nb, path.stem)
    here = edition_dir(Path(), editions[0])
    files = {ed: edition_dir(Path(), ed).relative_to(here) for ed in editions}
    return {
        "stem": path.stem,
        "title": info["title"],
        "summary": info["summary"],
        "problems": problems_of(nb),
        "page": f"{path.stem}.{editions[0]}.html",
        **{ed: (files[ed] / f"{path.stem}.{ed}.html").as_posix() for ed in editions},
        **{f"{ed}_pdf": (files[ed] / f"{path.stem}.{ed}.pdf").as_posix() for ed in editions},
        **{
            f"{ed}_letter_pdf": (files[ed] / f"{path.stem}.{ed}.letter.pdf").as_posix()
            for ed in editions
        },
        "sections": section_targets(nb),
    }


def write_indexes(out: Path, paths, rows, student_rows, found) -> list[Path]:
    """The index page and search index of each site: the instructor site's over both
    editions (the student pages' entries under ``student/``), the student site's over
    the student pages only."""
    student = edition_dir(out, "student")
    entries = [s for p in paths for s in found[p]]
    mine = [s for s in entries if s["e"] == "student"]
    both = [{**s, "p": f"{STUDENT_DIR}/{s['p']}"} if s["e"] == "student" else s for s in entries]
    (out / "index.html").write_text(index_page([rows[p] for p in paths]), encoding="utf-8")
    (student / "index.html").write_text(
        index_page([student_rows[p] for p in paths], edition="student"), encoding="utf-8"
    )
    return [
        out / "index.html",
        write_index(out, both),
        student / "index.html",
        write_index(student, mine),
    ]


def build(
    out: Path = OUT,
    sources: list[Path] | None = None,
    *,
    pdf: bool = True,
    jobs: int = 2,
    log=print,
    stats: dict | None = None,
) -> list[Path]:
    """Execute, render, typeset and print every notebook; returns the files written.

    A pipeline: ``jobs`` notebooks execute at a time in their own kernels while the pages
    of those already done are rendered here and printed to PDF by a chromium thread.
    ``stats`` (a dict) gets where the time went: ``notebooks`` (per notebook: its
    execution's wall time and whether it was reused, its sliders' ``timing`` from
    :func:`course_lib.notebook.slider_frames`, the render, typeset and write times),
    ``pdfs`` (per page: ``(name, seconds, steps)``, see :class:`PdfPrinter`) and
    ``seconds`` (the whole build).
    """
    stats = {} if stats is None else stats
    stats.setdefault("notebooks", {})
    out = out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    stale = edition_dir(out, "student")
    if stale.is_dir():  # a student site holds exactly what this build writes there
        shutil.rmtree(stale)
    stale.mkdir()
    paths = list(sources) if sources is not None else notebooks()
    t0 = time.perf_counter()
    ensure_mathjax()
    printer = PdfPrinter() if pdf and Path(CHROMIUM).exists() else None
    rows: dict[Path, dict] = {}
    student_rows: dict[Path, dict] = {}
    found: dict[Path, list[dict]] = {}  # the search index's sections of each notebook
    written: list[Path] = []
    errors = n_math = n_players = 0

    def done(
        path: Path, nb: nbformat.NotebookNode, sliders: list[dict], seconds: float, cached: bool
    ) -> None:
        nonlocal errors, n_math, n_players
        steps: dict = {}
        t_render = time.perf_counter()
        pages, files, errs = write_notebook_pages(path, nb, sliders, paths, out, log, steps)
        t_render = time.perf_counter() - t_render
        stats["notebooks"][path.stem] = {
            "execution": seconds,
            "reused": cached,
            "sliders": [{"name": s["name"], **s.get("timing", {})} for s in sliders],
            "frames": sum(len(s["frames"]) for s in sliders),
            **steps,
        }
        errors += errs
        n_math += sum(len(p.state.math) for p in pages)
        n_players += sum(p.players for p in pages)
        written.extend(files)
        found[path] = [s for p in pages for s in p.search]
        rows[path] = index_row(path, nb)
        student_rows[path] = index_row(path, nb, editions=("student",))
        log(
            f"{path.stem}: executed in {seconds:.1f} s (or reused: tools.executed), "
            f"{len(sliders)} sliders, both pages rendered and typeset in {t_render:.1f} s"
        )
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
            # spawned, not forked: a fork of this process (threads of the printer, a
            # zmq context) left both kernels of a build idle and their clients waiting
            # (seen in make test: the cell timeout then fires, and the build runs again)
            ctx = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
                futures = {pool.submit(_execute_job, str(p)): p for p in order}
                for fut in as_completed(futures):
                    text, sliders, seconds, cached = fut.result()
                    nb = nbformat.reads(text, as_version=4)
                    done(futures[fut], nb, sliders, seconds, cached)
    finally:
        pdfs = printer.close() if printer is not None else []
    written += write_indexes(out, paths, rows, student_rows, found)
    log(
        f"{len(paths)} notebooks: {len(paths) * 2} pages, {n_math} math expressions "
        f"({errors} TeX errors), {n_players} slider players"
    )
    if printer is not None:
        per = ", ".join(f"{name} {sec:.1f} s" for name, sec, _ in printer.seconds)
        log(f"printed {len(pdfs)} PDFs ({per})")
        stats["pdfs"] = list(printer.seconds)
        written += pdfs
    elif pdf:
        log(
            f"PDFs SKIPPED: {CHROMIUM} not found (install Debian's chromium: "
            "`make browser`, or apt-get install chromium); the HTML handouts are written"
        )
    stats["seconds"] = time.perf_counter() - t0
    log(f"handouts built in {stats['seconds']:.1f} s")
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
