"""Summarise a per-worker timeline of a test run (``tests/timeline.py``).

Run ``PYTEST_ADDOPTS="-p tests.timeline" make test``, then ``python -m
benchmarks.timeline [FOLDER]`` (default ``build/timeline``): for each xdist worker, when it
started its first test and ended its last, its wall time in tests against the CPU seconds
the phases cost it, and each test file (or xdist group's file) it ran, in order, with the
wall and CPU time and the phases that raised; then the idle spans between its tests.
``--groups``: each xdist group's wall and CPU seconds, longest first, in the form of
``tests/conftest.py``'s ``LONGEST_FIRST`` (the order make test hands the groups out), and
the sum of every group's, the workers' collection (group ``(collection)``) included.

A line's CPU is the worker's own, its reaped children's and the processes' below it
(``cpu_below``: a fork server's graders and their kernels, which the worker never reaps;
``tests/timeline.py``).
"""

from __future__ import annotations

import argparse
import collections
import json
from pathlib import Path

from tools.nbtools import BUILD


def cpu_of(d: dict) -> float:
    """A line's CPU seconds: the worker's own, its reaped children's, and the processes'
    below it (lines written before ``cpu_below`` existed have none)."""
    return d["cpu_self"] + d["cpu_children"] + d.get("cpu_below", 0.0)


def load(folder: Path) -> dict[str, list[dict]]:
    """Each worker's phases, in start order (a pytest a test started left out)."""
    by_worker = {}
    for f in sorted(folder.glob("*.jsonl")):
        lines = [json.loads(x) for x in f.read_text(encoding="utf-8").splitlines() if x]
        if not lines:
            continue
        own = collections.Counter(d["pid"] for d in lines).most_common(1)[0][0]
        by_worker[f.stem] = sorted((d for d in lines if d["pid"] == own), key=lambda d: d["start"])
    return by_worker


def summary(by_worker: dict[str, list[dict]], min_wall: float = 3.0) -> str:
    """The report printed by :func:`main`."""
    if not by_worker:
        return "no timeline"
    tests = {w: [d for d in ph if d["phase"] != "collect"] for w, ph in by_worker.items()}
    tests = {w: ph for w, ph in tests.items() if ph}  # a process that only collected
    if not tests:
        return "no test ran"
    t0 = min(d["start"] for phases in tests.values() for d in phases)
    out = []
    for worker, phases in tests.items():
        wall = sum(d["end"] - d["start"] for d in phases)
        cpu = sum(cpu_of(d) for d in phases)
        collect = sum(cpu_of(d) for d in by_worker[worker] if d["phase"] == "collect")
        out.append(
            f"{worker}: {phases[0]['start'] - t0:.0f} s to {phases[-1]['end'] - t0:.0f} s "
            f"after the first test; in tests {wall:.0f} s wall, {cpu:.0f} s CPU; "
            f"its start and collection {collect:.0f} s CPU"
        )
        files: dict[str, list] = {}
        for d in phases:
            name = d["test"].split("::")[0]
            e = files.setdefault(name, [d["start"], d["end"], 0.0, 0.0, 0, 0])
            e[1] = d["end"]
            e[2] += d["end"] - d["start"]
            e[3] += cpu_of(d)
            e[4] += d["phase"] == "call"
            e[5] += bool(d.get("raised"))
        for name, (a, b, w, c, n, bad) in files.items():
            if w >= min_wall:
                raised = f", {bad} raised" if bad else ""
                out.append(
                    f"  {a - t0:6.0f} to {b - t0:6.0f} s  wall {w:6.1f}  CPU {c:6.1f}  "
                    f"{n:4d} tests{raised}  {name}"
                )
        idle = [
            (phases[i + 1]["start"] - phases[i]["end"], phases[i]["test"])
            for i in range(len(phases) - 1)
        ]
        idle = [(s, t) for s, t in idle if s > 2]
        if idle:
            total = sum(s for s, _ in idle)
            out.append(f"  idle between tests: {total:.0f} s in {len(idle)} spans over 2 s")
    return "\n".join(out)


def groups(by_worker: dict[str, list[dict]], top: int = 40, by_cpu: bool = False) -> str:
    """Each xdist group's wall and CPU seconds (all its phases), longest (``by_cpu``: the
    costliest) first, and their sums over every group."""
    wall: dict[str, float] = collections.defaultdict(float)
    cpu: dict[str, float] = collections.defaultdict(float)
    for phases in by_worker.values():
        for d in phases:
            g = d.get("group") or d["test"].split("::")[0]
            wall[g] += d["end"] - d["start"]
            cpu[g] += cpu_of(d)
    rows = sorted(wall, key=lambda g: -(cpu if by_cpu else wall)[g])[:top]
    lines = [f'    "{g}",  # {wall[g]:.0f} s wall, {cpu[g]:.0f} s CPU' for g in rows]
    lines.append(
        f"    # all {len(wall)} groups: {sum(wall.values()):.0f} s wall, "
        f"{sum(cpu.values()):.0f} s CPU"
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", nargs="?", type=Path, default=BUILD / "timeline")
    ap.add_argument("--min-wall", type=float, default=3.0, help="files below this: left out")
    ap.add_argument("--groups", action="store_true", help="the groups' times, longest first")
    ap.add_argument("--by-cpu", action="store_true", help="--groups, the costliest first")
    a = ap.parse_args(argv)
    if a.groups or a.by_cpu:
        print(groups(load(a.folder), by_cpu=a.by_cpu))
    else:
        print(summary(load(a.folder), a.min_wall))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
