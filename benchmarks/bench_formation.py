"""Speed of the formation analysis and simulation (``python -m benchmarks formation``).

Targets (issue 3):

* ring of N vehicles: the per-eigenvalue verdict equals the brute-force verdict (eigenvalues
  of the whole interconnected loop) for every N <= 200 tried, is >= 100x faster at N = 200,
  and N = 100,000 vehicles take < 2 s;
* nonlinear simulation of 6 vehicles over 60 s < 5 s, of 60 vehicles < 60 s;
* one slider redraw of the explore cell (loop, eigenvalues, determinant Nyquist per
  eigenvalue, drawing) < 200 ms.

Issue 26 (the determinant-Nyquist path after the round-3 numerics of issue 23), measured
2026-12-20 with ``ring_checks`` on the shared 2-core machine under a load average of 13-20
(eight helpers at work), runs interleaved: main (e922580) 74x and 64x (547.6 ms and
237.6 ms for the 101 loops against 40.28 s and 15.15 s of brute force); the nyquist
branch 244x and 174x (203.3 ms and 79.0 ms against 49.62 s and 13.74 s); 40/40 identical
verdicts in all four runs. The gain came from vectorising the per-gain work (one
verdict pass for all gains, batched norms, no second eigenvalue pass in ``verdicts``,
only the new steps recomputed in each refinement pass).
"""

from __future__ import annotations

import time

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from benchmarks.timing import median_time, report  # noqa: E402
from course_lib import formation as fm  # noqa: E402
from course_lib import kelly  # noqa: E402
from course_lib import nyquist as nyq  # noqa: E402


def _plant() -> object:
    p, rho, xd = kelly.load_params("stabiltest")
    return kelly.closed_loop_plant(p, rho, xd).P


def _per_eigenvalue_nyquist(loop: object, n: int) -> bool:
    vals, _ = fm.distinct_eigenvalues(fm.ring_eigenvalues(n))
    rows = fm.verdicts(loop, vals[vals > 1e-9])
    return all(r.stable for r in rows)


def ring_checks() -> None:
    plant = _plant()
    cases = {
        "PID Kp=1": fm.PID(1.0, 2.0, 1.0),
        "PI Ti=1": fm.PID(1.0, 1.0),
        "PID Kp=8 (below Kp*)": fm.PID(8.0, 2.0, 1.0),
        "PID Kp=8.3 (above Kp*)": fm.PID(8.3, 2.0, 1.0),
    }
    sizes = [3, 4, 5, 6, 7, 10, 25, 50, 101, 200]
    mismatches = 0
    for label, k in cases.items():
        loop = fm.loop_transfer(plant, k)
        for n in sizes:
            lap = fm.laplacian(fm.ring_adjacency(n), normalise=True)
            per_nyq = _per_eigenvalue_nyquist(loop, n)
            per_fast, _ = fm.ring_verdict(loop, n)
            brute = fm.brute_force_stable(loop, lap)
            if not (per_nyq == per_fast == brute):
                mismatches += 1
                print(
                    f"  MISMATCH {label} N={n}: nyquist {per_nyq}, poles {per_fast}, brute {brute}"
                )
    total = len(cases) * len(sizes)
    print(
        "ring verdicts, per-eigenvalue (Nyquist and poles) vs brute force: "
        f"{total - mismatches}/{total} identical"
    )

    loop = fm.loop_transfer(plant, fm.PID(1.0, 2.0, 1.0))
    lap200 = fm.laplacian(fm.ring_adjacency(200), normalise=True)
    t_brute = median_time(lambda: fm.brute_force_stable(loop, lap200), repeat=1, warmup=0)
    t_nyq = median_time(lambda: _per_eigenvalue_nyquist(loop, 200), repeat=5)
    t_fast = median_time(lambda: fm.ring_verdict(loop, 200), repeat=7)
    report("N = 200, brute force (eigenvalues of the 1990-state loop)", t_brute)
    report("N = 200, per-eigenvalue determinant Nyquist (101 loops)", t_nyq)
    report("N = 200, per-eigenvalue closed-loop poles (101 loops)", t_fast)
    print(
        f"speed-up at N = 200: Nyquist {t_brute / t_nyq:.0f}x, poles {t_brute / t_fast:.0f}x "
        "(target >= 100x)"
    )
    t_big = median_time(lambda: fm.ring_verdict(loop, 100_000), repeat=3)
    report("N = 100,000, per-eigenvalue closed-loop poles (50,001 loops)", t_big, target=2.0)


def simulations() -> None:
    p, rho, xd = kelly.load_params("stabiltest")
    alpha0, _ = kelly.equilibrium(p, rho, xd)
    for n, target in ((6, 5.0), (60, 60.0)):
        lap = fm.laplacian(fm.ring_adjacency(n), normalise=True)
        # a gentle "wave" formation about the common orbit, started on the orbit itself
        phase = 2 * np.pi * np.arange(n) / n
        goal = np.column_stack([rho + 0.2 * np.sin(phase), 0.2 * np.cos(phase)])
        zr = fm.formation_offsets(lap, goal)
        x0 = np.zeros((n, 6))
        x0[:, 0] = rho
        x0[:, 2] = alpha0
        x0[:, 4] = x0[:, 5] = xd
        k = fm.PID(1.0, 2.0, 1.0)
        for plant in ("nonlinear", "lpv"):
            model = "derived" if plant == "nonlinear" else "thesis"
            t0 = time.perf_counter()
            sim = fm.simulate_formation(p, lap, zr, x0, k, plant=plant, model=model, t_final=60.0)
            dt = time.perf_counter() - t0
            err = sim.formation_error()[-1].max()
            report(f"{n} vehicles, 60 s, plant={plant} (final error {err:.1e})", dt, target=target)


def slider() -> None:
    plant = _plant()
    fig, ax = plt.subplots(figsize=(5, 4.2))

    def redraw(kp: float = 1.3, ti: float = 2.0, td: float = 1.0, n: int = 20) -> None:
        ax.cla()
        loop = fm.loop_transfer(plant, fm.PID(kp, ti, td))
        vals, _ = fm.distinct_eigenvalues(fm.ring_eigenvalues(n))
        nonzero = vals[vals > 1e-9]
        for res in nyq.det_nyquist_many(loop, nonzero, n=200):
            w = res.values / np.maximum(np.abs(res.values), 1e-300) * np.log1p(np.abs(res.values))
            ax.plot(w.real, w.imag, lw=0.9)
        ax.set_title("redraw")
        fig.canvas.draw()

    report(
        "slider redraw, 6 vehicles (3 Nyquist curves)", median_time(lambda: redraw(n=6)), target=0.2
    )
    report(
        "slider redraw, 20 vehicles (10 Nyquist curves)",
        median_time(lambda: redraw(n=20)),
        target=0.2,
    )
    plt.close(fig)


def main() -> None:
    ring_checks()
    simulations()
    slider()


if __name__ == "__main__":
    main()
