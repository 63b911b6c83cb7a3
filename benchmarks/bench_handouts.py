"""``make handouts`` for every notebook, both editions, HTML + PDF + slider frames (target:
under 120 s on two cores from a built environment; no notebook's execution more than
twice its run under ``make regen``).

Run: ``python -m benchmarks handouts`` (a fresh clone's build: empty execution and PDF
caches in a temporary folder) or ``python -m benchmarks.bench_handouts --warm`` (the
executions and PDFs of ``build/`` reused, as a second ``make handouts``); ``--keep DIR``
builds the site into ``DIR`` and leaves it there.

It prints where the time went: per notebook, the execution (its cells, which is what
``make regen`` runs, and the slider frames rendered after them in the same kernel, split
into the ``draw`` calls and ``savefig``), the render, MathJax and write steps; per page,
loading it in chromium and printing each paper; and the CPU time of every process of the
build by kind (polled from ``/proc``: chromium's processes are not all reaped into
``getrusage``).

Measured 2026-12-21 06:02-06:12 UTC, fresh (empty caches), on the shared two-core machine
at load 6 rising to 18 (other helpers' tests), one run: 608 s of wall time, 387 s of CPU:
the kernels 233 s (the cells, what ``make regen`` runs, 143 s: 08 63 s, 01 17 s, 05 14 s,
03 14 s, 07 13 s, 02 8 s, 04 7 s, 06 6 s; the 311 slider frames 86 s: 05 19 s for 31
frames, 01 16 s for 78, 03 13 s, 07 12 s, 02 10 s, 04 6 s, 08 7 s, 06 5 s, i.e. 0.16 to
0.6 s a frame, most of it ``savefig``: matplotlib's text layout and glyphs, not the PNG
encoding, 11 ms a frame), chromium and Playwright's driver 116 s (16 pages, 7 s each: load
about 1 s, each paper's layout and tagged print about 2 to 3 s), the build process 24 s
(rendering, 6 to 8 s wall per notebook), MathJax under node 10 s. Each execution against
its cells alone (CPU): 02 2.17 x, 05 2.31 x (over the 2 x of the issue), 01, 03, 04, 06,
07 1.8 to 1.9 x, 08 1.10 x. The printer printed one page at a time (its 16 pages' wall
times summed to 473 s of the 608 s): it was the build's critical path.

After the printer prints two pages at a time (06:34-06:45 UTC, load 16 throughout): 653 s
of wall time, 433 s of CPU (kernels 258 s: cells 155 s, frames 98 s; chromium 126 s and
its driver 6 s; build 28 s; node 11 s): the same work, its CPU inflated by the load; the
executions were the critical path (08: 339 s). Executions against their cells (kernel
CPU): 02 2.00, 01 2.03, 04 1.81, 08 1.11, 03 2.10, 05 2.53, 06 1.62, 07 1.65. Both builds
wrote the same HTML, byte for byte, and PDFs whose pages render to the same pixels.

After 05's frames redraw one LoopExplorer, slider frames are drawn once (frame_png: no
savefig pre-draw for tight_layout's no-op layout engine), 08's animation likewise, and
each page is laid out for print once (10:10-10:21 UTC, load 10-14 throughout; ``--warm``
on emptied ``build/executed`` and ``build/pdf-cache``, so nothing was reused: a fresh
build): 491 s of wall time, 349 s of CPU: kernels 212 s (cells 134 s: 08 57 s; frames
72 s: 05 8.3 s for 31 frames, 19 s before), chromium 98 s and its driver 5 s, build 22 s,
node 9 s. Executions against their cells (kernel CPU): 02 1.84, 01 2.17, 04 1.80, 08 1.11,
05 1.61, 03 1.99, 06 1.81, 07 1.68. Two fresh runs earlier that hour (one before these
changes, one after) failed: 08's nonlinear-amplitude cell passed the 120 s cell limit
twice at load 15-20 (NOTEBOOK_CELL_TIMEOUT=1200 for the run above). 08's cells are its
formation simulations (cProfile: 63 % of the notebook in ``simulate_formation``, of which
the gain table's ~3700 Riccati designs are half, and their two PBH stabilizability checks
a third of those), code this issue does not own.

After 08's gain table designs each radius once (grown tables append, rows designed when
first used, the PBH test in one batched SVD), 01's slider figures are redrawn in place
with one shared Agg renderer per frame size, and 05's frames are blitted by its
LoopExplorer (2026-12-21 14:52-14:59 UTC, fresh, load 4 to 10; one BLAS thread, which
``run`` now sets: ``python -m benchmarks`` did not, and a run just before without it
spent 57 s of kernel CPU on 08's cells and 241 s in all): 216 s of CPU: kernels 117 s
(08's cells 28 s), chromium 69 s, its driver 3 s, build 13 s, executor workers 8 s, node
7 s; 405 s of wall time, 08's kernel (nice 10) getting 28 s of CPU in 371 s beside the
other helpers' jobs. Executions against their cells (kernel CPU, cells + frames): 01
1.64, 02 1.76, 03 1.80, 04 1.67, 05 1.17, 06 1.59, 07 1.47, 08 1.14. ``nice -n 10 make
handouts`` fresh just before (14:45-14:48, load 0 rising to 7.5): 186 s.

After the sliders finer than the eye needs were halved (01's stiffness 37 -> 19 positions,
02's fin area 30 -> 15, 03's fin gain 31 -> 16, 04's heave period 37 -> 19, 06's gain 29 ->
15, 08's Kp 40 -> 20: 321 frames -> 221), 2026-12-21 17:00-17:07 UTC, fresh, load 3 rising
to 10: 214.8 s of CPU, of which 08's whole execution twice (the stall watch gave up on its
interact cell's reply after 30 s at load 10 and ran the notebook again, about 27 s): kernels
125.9 s (cells 74.5 s, as before; frames 22.2 s, 31.7 s before), chromium 56.8 s (68.7 s;
pages up to 4.1 MB, 5.2 MB before), build 11.8 s, executor workers 7.6 s, node 6.4 s,
driver 2.8 s; without the retry about 188 s against 216 s. 432 s of wall time at that load.

03's rare minute (131 s of kernel CPU in one fresh build, 145 s for its pasted edition in
an idle make test, 9 to 14 s otherwise) was sympy's random generator: ``sp.factor`` of
03's 12-symbol characteristic polynomial (P13.7) picks random evaluation points, 0.1 s
for 37 of 40 sympy seeds and 57 to 63 s for the other three. 03 cancels the factor now
and ``course_lib.setup()`` seeds sympy (``tests/tooling/test_handout_execution.py``).
With that and the pages sharing Jinja's compiled templates, fresh, 2026-12-21 20:49-20:51
UTC, load 3.9 rising to 5.6: 116.3 s of wall time (met, at that load), 128.0 s of CPU:
kernels 72.4 s (cells with the kernels' start 53.0 s, 08 18.6 s; frames 15.6 s),
chromium 38.7 s and its driver 2.0 s, build 5.8 s, executor workers 5.0 s, node 3.9 s;
136.4 s of task-clock (``perf stat``). Again at 20:51-20:53, load 4.5 to 5.8: 121.1 s,
128.2 s of CPU. Executions against their cells (wall): 1.05 (08) to 1.53 (02). The same
benchmark at 20:28 (load 2.8 to 6.1) had every kind of work at about 1.6 times that CPU
(212.5 s; 08's cells 31.0 s): on this shared machine the CPU seconds of the same work vary
with what else runs, so compare runs made side by side.
"""

from __future__ import annotations

import os
import resource
import sys
import tempfile
from pathlib import Path

from tools import handout_pdf, handouts

from .timing import ProcessTreeCPU


def _kind(cmdline: str, comm: str) -> str:
    if "ipykernel" in cmdline:
        return "kernels"
    if "tex2svg" in cmdline:
        return "mathjax (node)"
    if "chrom" in comm or cmdline.startswith("/usr/lib/chromium"):
        return "chromium"
    if "playwright" in cmdline:
        return "playwright driver"
    if "python" in comm:
        return "executor workers"
    return "other"


def _self_cpu() -> float:
    me = resource.getrusage(resource.RUSAGE_SELF)
    return me.ru_utime + me.ru_stime


def run(warm: bool = False, keep: Path | None = None) -> dict:
    """One build into a temporary folder (or ``keep``, left there); returns its ``stats``
    with ``cpu`` by kind."""
    stats: dict = {}
    # one BLAS thread per kernel, as make exports it (python -m benchmarks does not):
    # OpenBLAS's idle threads spin (08's cells: 57 s of kernel CPU with two, 28 s with one)
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    with tempfile.TemporaryDirectory() as d:
        site = Path(d) / "site" if keep is None else keep
        if not warm:  # a fresh clone: nothing executed or printed yet
            os.environ["NOTEBOOK_CACHE_DIR"] = str(Path(d) / "executed")
            handout_pdf.PDF_CACHE = Path(d) / "pdf-cache"
        lines: list[str] = []
        load = os.getloadavg()[0]
        c0 = _self_cpu()
        with ProcessTreeCPU(kind=_kind) as poller:
            files = handouts.build(site, log=lines.append, stats=stats)
        stats["cpu"] = {"build process": _self_cpu() - c0, **poller.by_kind()}
        stats["load"] = (load, os.getloadavg()[0])
        stats["lines"] = lines
        stats["files"] = len(files)
        stats["pdf_files"] = sum(f.suffix == ".pdf" for f in files)
        stats["largest"] = max(f.stat().st_size for f in files if f.suffix == ".html") / 2**20
    return stats


def print_report(stats: dict, warm: bool) -> None:
    from .timing import report

    for line in stats["lines"]:
        print("   ", line)
    print("    per notebook (s; cells = what make regen runs, frames after them, same kernel):")
    print(
        f"    {'notebook':<28s} {'exec':>6s} {'reused':>6s} {'cells':>6s} {'c.cpu':>6s} "
        f"{'frames':>6s} {'f.cpu':>6s} {'draw':>6s} {'png':>6s} {'n':>4s} {'x':>5s} "
        f"{'render':>6s} {'mathjx':>6s}"
    )
    for stem, nb in stats["notebooks"].items():
        sl = nb["sliders"]
        fw = sum(s.get("wall", 0.0) for s in sl)
        fc = sum(s.get("cpu", 0.0) for s in sl)
        dr = sum(s.get("draw", 0.0) for s in sl)
        pn = sum(s.get("png", 0.0) for s in sl)
        cells_cpu = sl[0].get("kernel_cpu", float("nan")) if sl else float("nan")
        cells = nb["execution"] - fw
        ratio = nb["execution"] / cells if cells > 0 else float("nan")
        print(
            f"    {stem:<28s} {nb['execution']:6.1f} {'yes' if nb['reused'] else 'no':>6s} "
            f"{cells:6.1f} {cells_cpu:6.1f} {fw:6.1f} {fc:6.1f} {dr:6.1f} {pn:6.1f} "
            f"{nb['frames']:4d} {ratio:5.2f} {nb['render']:6.1f} {nb['typeset']:6.1f}"
        )
    pdfs = stats.get("pdfs", [])
    if pdfs:
        print("    per page printed (s): total, chromium start, load, A4, Letter (cached: copied)")
        for name, sec, steps in pdfs:
            if steps.get("cached"):
                print(f"    {name:<40s} {sec:6.1f}  cached")
                continue
            parts = [steps.get(k, 0.0) for k in ("start", "load", "A4", "Letter")]
            print(f"    {name:<40s} {sec:6.1f} " + " ".join(f"{x:6.1f}" for x in parts))
    what = (
        f"build {stats['files'] - stats['pdf_files']} HTML pages + {stats['pdf_files']} PDFs "
        f"({'warm' if warm else 'fresh'}; largest {stats['largest']:.1f} MB)"
    )
    report(what, stats["seconds"], target=120.0)
    cpu = stats["cpu"]
    total = sum(cpu.values())
    print(
        f"    CPU time of the build and its processes: {total:.1f} s "
        f"(>= {total / 2:.1f} s wall on 2 idle cores): "
        + ", ".join(f"{k} {v:.1f}" for k, v in sorted(cpu.items(), key=lambda kv: -kv[1]))
    )
    start, end = stats["load"]
    print(f"    load average at the start {start:.1f}, at the end {end:.1f}")


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    warm = "--warm" in argv
    keep = Path(argv[argv.index("--keep") + 1]) if "--keep" in argv else None
    print_report(run(warm, keep), warm)


if __name__ == "__main__":
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    main()
