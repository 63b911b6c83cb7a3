"""Run every benchmark module (``python -m benchmarks [name ...]``); those of
:data:`ON_DEMAND` (the whole test suite: ``python -m benchmarks tests``) only when named."""

from __future__ import annotations

import importlib
import pkgutil
import sys
from pathlib import Path

ON_DEMAND = {"bench_tests"}


def main(argv: list[str]) -> int:
    here = Path(__file__).parent
    names = sorted(m.name for m in pkgutil.iter_modules([str(here)]) if m.name.startswith("bench_"))
    if argv:
        names = [n for n in names if any(a in n for a in argv)]
    else:
        names = [n for n in names if n not in ON_DEMAND]
    for name in names:
        print(f"== {name}", flush=True)
        importlib.import_module(f"benchmarks.{name}").main()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
