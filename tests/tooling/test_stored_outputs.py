"""Stored outputs are what the tools make: ``make regen`` on a fresh clone leaves no diff.

Each notebook's file must be, byte for byte, what ``make regen`` would write from its one
execution in this run (``tools.executed``, the execution strict nbval checks): the same
text outputs, images, output metadata (``handout_slider``) and normalised cell
metadata. The test costs no execution of its own; it runs on the worker of its
notebook's nbval cells (the same xdist group).

Images are excluded, on purpose: they are the same from run to run on one machine
(matplotlib's Agg renderer, the lock's fonts, one BLAS thread, no date in the PNG), but
OpenBLAS picks its kernel by processor (an AVX-512 kernel on the machines that wrote
the earlier outputs, the Zen kernel here: the round-off of a zero eigenvalue differs,
-3.6e-16 against -1.4e-16), and a last-bit difference in plotted data can move a pixel.
A stored image that differs only in pixels is not a wrong number; nbval does not compare
images either, and the numbers behind every plot are printed and compared as text. Their
presence, their output metadata (``handout_slider``) and every text output are compared.
"""

from __future__ import annotations

import json

import nbformat
import pytest

from tools.nbtools import notebooks
from tools.nbtools import text as regen_text  # what make regen writes (tools.nbtools.write)

NOTEBOOKS = notebooks()


def without_images(nb: nbformat.NotebookNode) -> nbformat.NotebookNode:
    """A copy of ``nb`` with every image's bytes replaced by a placeholder."""
    out = nbformat.from_dict(json.loads(json.dumps(nb)))
    for cell in out.cells:
        for o in cell.get("outputs", []):
            for mime in [m for m in o.get("data", {}) if m.startswith("image/")]:
                o["data"][mime] = "IMAGE"
    return out


def differences(stored: nbformat.NotebookNode, fresh: nbformat.NotebookNode) -> list[str]:
    """Where two notebooks differ, cell by cell and output by output, briefly."""
    if len(stored.cells) != len(fresh.cells):
        return [f"{len(stored.cells)} cells stored, {len(fresh.cells)} made"]
    out = []
    for i, (a, b) in enumerate(zip(stored.cells, fresh.cells, strict=True)):
        if a == b:
            continue
        if a.get("metadata") != b.get("metadata") or a.get("source") != b.get("source"):
            out.append(f"cell {i}: source or cell metadata")
        outs_a, outs_b = a.get("outputs", []), b.get("outputs", [])
        if len(outs_a) != len(outs_b):
            out.append(f"cell {i}: {len(outs_a)} outputs stored, {len(outs_b)} made")
            continue
        for k, (x, y) in enumerate(zip(outs_a, outs_b, strict=True)):
            keys = sorted(
                f"data[{m}]" for m in set(x.get("data", {})) | set(y.get("data", {}))
                if x.get("data", {}).get(m) != y.get("data", {}).get(m)
            )  # fmt: skip
            keys += [f for f in ("metadata", "text", "name") if x.get(f) != y.get(f)]
            if keys:
                out.append(f"cell {i} output {k}: {', '.join(keys)}")
        if a.get("execution_count") != b.get("execution_count"):
            out.append(f"cell {i}: execution_count")
    return out


@pytest.mark.parametrize(
    "path",
    [
        pytest.param(p, id=p.stem, marks=pytest.mark.xdist_group(f"notebooks/{p.name}"))
        for p in NOTEBOOKS
    ],
)
def test_stored_outputs_are_what_make_regen_writes(path, executed_notebook):
    run = executed_notebook(path)
    assert not run.errors(), run.errors()
    stored = without_images(nbformat.read(path, as_version=4))
    made = without_images(run.notebook)
    if regen_text(made) == regen_text(stored):
        return
    where = differences(stored, made)
    pytest.fail(
        f"{path.name} is not what `make regen` writes (run it and commit the notebook): "
        + "; ".join(where[:12])
        + (f"; and {len(where) - 12} more" if len(where) > 12 else "")
    )


def test_the_check_sees_a_changed_image_a_missing_output_and_its_metadata():
    nb = nbformat.v4.new_notebook()
    png = {"image/png": "iVBORw0KGgo=", "text/plain": "<Figure>"}
    nb.cells = [nbformat.v4.new_code_cell("f()", execution_count=1)]
    nb.cells[0].outputs = [nbformat.v4.new_output("display_data", data=png, metadata={"m": 1})]
    other = nbformat.from_dict(json.loads(json.dumps(nb)))
    assert differences(nb, other) == [] and regen_text(nb) == regen_text(other)
    other.cells[0].outputs[0].data["image/png"] = "iVBORw0KGgp="
    other.cells[0].outputs[0].metadata = {}
    assert differences(nb, other) == ["cell 0 output 0: data[image/png], metadata"]
    assert regen_text(nb) != regen_text(other)
    # the test compares without the pixels: only the metadata difference remains
    assert differences(without_images(nb), without_images(other)) == ["cell 0 output 0: metadata"]
    other.cells[0].outputs = []
    assert differences(without_images(nb), without_images(other)) == [
        "cell 0: 1 outputs stored, 0 made"
    ]
