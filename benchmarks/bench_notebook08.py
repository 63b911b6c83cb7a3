"""CPU of notebook 08 (formation Nyquist): ``python -m benchmarks notebook08`` (not a test).

Issue 28: ``make test`` executes 08 about three times (strict nbval's shared execution,
the pasted-solutions edition, the variant run), and 08 was the costliest notebook: 29 s
of kernel CPU an execution, 20 s of it in one cell, the six nonlinear PID runs
(``AMPLITUDES``) and the 0.4 x run on a finer table, whose diverging runs schedule
their gains on radii up to 200 m: about 3564 LQR designs (one ``control.lqr`` each,
3.3 ms) and the Runge-Kutta loop.

1. ``kernel``: one execution of ``notebooks/08_formation_nyquist.ipynb`` as the tools
   run it (:func:`tools.nbtools.execute`, a fresh kernel), the kernel's CPU seconds
   (:class:`benchmarks.timing.ProcessTreeCPU`) and the wall time;
2. ``simulations``: the seven nonlinear runs of that cell in this process, the gain
   design cache emptied first (what a student's first run of the cell pays), CPU s.

The load average is printed beside them (a loaded machine inflates the wall time, less
the CPU). Results in ``build/bench/notebook08.json``.

Measured (this machine, 2 cores, other sessions' work beside it), main at 0841151 ->
this branch (batched Riccati designs in blocks, ahead of the table's growth, cached by
value; cell 51 reusing the 0.1 x run), 2026-12-22 00:32 to 00:43: the kernel 42.7 s
(load 1.3 to 1.9) and 46.4 s (5.5 to 4.1) -> 35.7 s (3.5 to 2.6) and 39.5 s (5.6);
``simulations`` 20.3 and 19.3 s -> 8.2 and 7.4 s. Every printed number of 08 unchanged.
"""

from __future__ import annotations

import json
import os
import time
import warnings

import nbformat
import numpy as np

from tools.nbtools import ROOT, execute

from .timing import ProcessTreeCPU, report

NOTEBOOK = ROOT / "notebooks" / "08_formation_nyquist.ipynb"
OUT = ROOT / "build" / "bench" / "notebook08.json"
AMPLITUDES = (0.1, 0.2, 0.3, 0.4, 0.6, 1.0)  # the notebook's, fraction of the case-1 manoeuvre


def _kind(cmdline: str, comm: str) -> str:
    """``kernel`` for a notebook's kernel, ``other`` for any other process.

    >>> _kind("python -m ipykernel_launcher -f k.json", "python")
    'kernel'
    """
    return "kernel" if "ipykernel" in cmdline else "other"


def kernel_cpu() -> dict[str, float]:
    """One execution of 08 in a fresh kernel: the kernel's CPU s and the wall s."""
    nb = nbformat.read(NOTEBOOK, as_version=4)
    t0 = time.perf_counter()
    with ProcessTreeCPU(kind=_kind) as tree:
        execute(nb, NOTEBOOK.parent, name=NOTEBOOK.name)
    wall = time.perf_counter() - t0
    return {"kernel_cpu_s": tree.by_kind().get("kernel", 0.0), "wall_s": wall}


def _case1_runs() -> list[dict]:
    """The arguments of the notebook's nonlinear cell (its ``scaled_case1`` and the
    0.4 x run on the 0.02 m table), from the course data."""
    import course_lib
    from course_lib import formation as fm
    from course_lib import kelly
    from course_lib.data import values

    thesis = course_lib.load_data("formation_thesis")
    case1, gains = values(thesis["case1"]), values(thesis["controllers"])
    params, rho, xd = kelly.load_params("stabiltest")
    alpha0, _ = kelly.equilibrium(params, rho, xd)
    lap = fm.laplacian(fm.ring_adjacency(6), normalise=True)
    i = np.arange(1, 7)
    zref = lap @ np.column_stack([np.full(6, rho), -2 * np.pi * i / 6])
    pid = fm.PID(gains["PID_Kp"], gains["PID_Ti"], gains["PID_Td"])
    common = dict(
        plant="nonlinear", model="derived", rho_ref=rho, omega_ref=case1["omega_ref"], t_final=60.0
    )
    runs = []
    for scale in (*AMPLITUDES, 0.4):
        x0 = np.zeros((6, 6))
        x0[:, 0] = rho + scale * (np.asarray(case1["r0"]) - rho)
        x0[:, 1] = x0[:, 2] = case1["beta0"]
        x0[:, 2] += alpha0
        runs.append(dict(params=params, lap=lap, z_ref=scale * zref, x0=x0, controller=pid))
        runs[-1].update(common)
    runs[-1]["rho_grid"] = np.round(np.arange(0.02, 2 * rho + 1e-9, 0.02), 10)
    return runs


def simulation_cpu() -> dict[str, float]:
    """CPU s of the notebook's seven nonlinear runs in this process, cache emptied."""
    from course_lib import formation_sim

    runs = _case1_runs()
    getattr(formation_sim, "_design_cache", {}).clear()
    cache_clear = getattr(getattr(formation_sim, "_design_point", None), "cache_clear", None)
    if cache_clear is not None:  # an older tree's lru_cache
        cache_clear()
    t0 = time.process_time()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for kwargs in runs:
            try:
                formation_sim.simulate_formation(**kwargs)
            except RuntimeError:
                pass
    return {"simulations_cpu_s": time.process_time() - t0}


def main() -> None:
    load0 = os.getloadavg()[0]
    figures = simulation_cpu()
    report(
        "08's nonlinear cell in this process (7 runs, cold cache), CPU",
        figures["simulations_cpu_s"],
    )
    figures.update(kernel_cpu())
    report("08 executed in a fresh kernel, the kernel's CPU", figures["kernel_cpu_s"])
    report("08 executed in a fresh kernel, wall", figures["wall_s"])
    figures["load"] = [load0, os.getloadavg()[0]]
    print(f"load average before and after: {load0:.2f}, {figures['load'][1]:.2f}")
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(figures, indent=1) + "\n")


if __name__ == "__main__":
    main()
