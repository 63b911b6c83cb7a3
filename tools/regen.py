"""Re-execute notebooks in place (``make regen``) so their stored outputs are fresh.

Runs each notebook top to bottom in the project's environment with its folder as
working directory, then normalises metadata so that two runs give identical files.
"""

from __future__ import annotations

import sys
from pathlib import Path

from .nbtools import execute, normalise, notebooks, read, write


def regen(path: Path, timeout: int | None = None) -> None:
    """Execute ``path`` (a time limit per cell, one retry of the whole notebook on a
    timeout or a dead kernel: :func:`tools.nbtools.execute`) and store its outputs."""
    nb = execute(read(path), path.parent, name=path.name, timeout=timeout)
    write(normalise(nb), path)


def main(argv: list[str]) -> int:
    if any(a.startswith("-") for a in argv):
        print("usage: python -m tools.regen [NOTEBOOK ...]   (default: every notebook)")
        return 0 if argv[0] in ("-h", "--help") else 2
    paths = [Path(a) for a in argv] or notebooks()
    for p in paths:
        print(f"executing {p} ...", flush=True)
        regen(p)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
