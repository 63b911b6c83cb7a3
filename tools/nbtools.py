"""Shared notebook helpers for the tools: reading, normalising, writing."""

from __future__ import annotations

import copy
import json
import os
import sys
from pathlib import Path

import nbformat

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOK_DIR = ROOT / "notebooks"
BUILD = ROOT / "build"

KERNELSPEC = {"display_name": "Python 3 (ipykernel)", "language": "python", "name": "python3"}
LANGUAGE_INFO = {"name": "python", "pygments_lexer": "ipython3", "file_extension": ".py"}
WIDGET_MIME = "application/vnd.jupyter.widget-view+json"
# The time limit of one cell when the tools execute a notebook (handouts, regen and the
# tests), in seconds; NOTEBOOK_CELL_TIMEOUT overrides it. The slowest cell measured,
# cell 23 of 08, takes 18 to 37 s under strict nbval on the loaded two-core machine
# (the handouts' slider frames at most 8 s, those of 05), and passed 120 s twice in a
# row at a load of 15 to 20 (the handout build then failed): hence 300. A kernel can
# stall: ipykernel 7 sometimes leaves an execute request unread (the kernel idles, the
# client waits for ever; ipykernel issue 1554). The limit catches that; the notebook
# runs once more.
CELL_TIMEOUT = 300
RETRIES = 1


def notebooks() -> list[Path]:
    return sorted(NOTEBOOK_DIR.glob("*.ipynb"))


def read(path: Path) -> nbformat.NotebookNode:
    return nbformat.read(path, as_version=4)


def cell_timeout() -> int:
    return int(os.environ.get("NOTEBOOK_CELL_TIMEOUT", CELL_TIMEOUT))


def execute(
    nb: nbformat.NotebookNode,
    cwd: Path,
    *,
    name: str = "notebook",
    timeout: int | None = None,
    retries: int = RETRIES,
    **client_options,
) -> nbformat.NotebookNode:
    """Run a copy of ``nb`` top to bottom in a fresh ``python3`` kernel in ``cwd``.

    Every cell has ``timeout`` seconds (default :func:`cell_timeout`). When a cell times
    out or the kernel dies, the whole notebook runs again from a fresh copy in a fresh
    kernel, up to ``retries`` times, each retry said on stderr; the last failure is
    raised (``nbclient``'s ``CellTimeoutError`` or ``DeadKernelError``). An error
    raised by a cell is not retried. Returns the executed copy; ``nb`` is not changed.
    """
    from nbclient import NotebookClient
    from nbclient.exceptions import CellTimeoutError, DeadKernelError

    options = {"record_timing": False, "store_widget_state": True} | client_options
    # (store_widget_state=False trips an nbclient bug with Output widgets)
    limit = cell_timeout() if timeout is None else timeout
    for attempt in range(retries + 1):
        run = copy.deepcopy(nb)
        client = NotebookClient(
            run,
            timeout=limit,
            kernel_name="python3",
            resources={"metadata": {"path": str(cwd)}},
            **options,
        )
        try:
            client.execute()
        except (CellTimeoutError, DeadKernelError) as exc:
            if attempt == retries:
                raise
            what = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
            print(
                f"{name}: {type(exc).__name__}: {what} - executing it again in a fresh "
                f"kernel (retry {attempt + 1} of {retries})",
                file=sys.stderr,
                flush=True,
            )
            continue
        return run
    raise AssertionError("unreachable")


def normalise(nb: nbformat.NotebookNode) -> nbformat.NotebookNode:
    """Fixed metadata, no timings, no widget views (their model ids are random)."""
    nb.metadata = nbformat.from_dict({"kernelspec": KERNELSPEC, "language_info": LANGUAGE_INFO})
    for i, cell in enumerate(nb.cells):
        cell.id = f"cell-{i:03d}"
        cell.metadata.pop("execution", None)
        cell.metadata.pop("collapsed", None)
        cell.metadata.pop("scrolled", None)
        if cell.cell_type == "code":
            kept: list = []
            for out in cell.outputs:
                data = out.get("data", {})
                if WIDGET_MIME in data:
                    continue
                out.get("metadata", {}).pop("execution", None)
                # merge consecutive chunks of one stream (how they are split varies by run)
                if (
                    out.get("output_type") == "stream"
                    and kept
                    and kept[-1].get("output_type") == "stream"
                    and kept[-1].get("name") == out.get("name")
                ):
                    kept[-1]["text"] = "".join(kept[-1]["text"]) + "".join(out["text"])
                    continue
                kept.append(out)
            cell.outputs = kept
    nb.nbformat, nb.nbformat_minor = 4, 5
    return nb


def text(nb: nbformat.NotebookNode) -> str:
    """The file text of ``nb`` as the tools write it (``make regen``, the editions)."""
    return json.dumps(nb, indent=1, ensure_ascii=False, sort_keys=True) + "\n"


def write(nb: nbformat.NotebookNode, path: Path) -> None:
    path.write_text(text(nb), encoding="utf-8")
