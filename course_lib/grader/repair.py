"""Careless submissions are graded: the cell repairs made before nbgrader's own checks.

An everyday accident in JupyterLab or Colab leaves a notebook that nbgrader's
``OverwriteCells`` cannot read (``KeyError: 'grade_id'``): a duplicated answer or test
cell, a renamed grade id, a cell whose metadata was stripped, a graded cell deleted
next to another one. :class:`RepairCells` replaces nbgrader's ``DeduplicateIds`` in
the sanitizing step and applies one rule, against the cells of the source notebook as
recorded in the gradebook:

* a cell whose type is not the source cell's (a raw or Markdown cell holding a test
  cell's grade id) loses its nbgrader metadata;
* of several cells with the same grade id, **the first occurrence counts**; the later
  copies keep their code (it still runs) but lose their nbgrader metadata;
* a cell whose grade id the gradebook does not know (renamed, or made up) loses its
  nbgrader metadata the same way, and so does a cell with nbgrader metadata but no
  grade id, or whose grade id is no text (a list, a number: nbgrader ended with
  ``TypeError: unhashable type``, and the submission went ungraded);
* a cell with a known grade id gets the metadata the gradebook records for it (grade,
  solution, locked, points, schema version: an editor that dropped or changed them
  changes nothing);
* a graded (test) cell missing from the notebook is put back from the source, after
  the nearest earlier source cell that is present (nbgrader grades it as usual).

Before them, text that is not Unicode (a lone surrogate, which a JSON escape carries)
is made U+FFFD anywhere in the notebook, and cell metadata that hides a cell from every
page made of it (``transient``: nbconvert leaves out the input of a cell marked
``remove_source``, so the Formgrader showed none of that code) is removed.

Each repair is one line in the submission's notes (:mod:`.state`), shown in the
report and the student's feedback. Missing cell ids (nbformat 4.0-4.4) and Colab's or
JupyterLab's own metadata are left to nbformat and nbgrader, which accept them.
"""

from __future__ import annotations

from pathlib import Path

import nbformat
from nbgrader.preprocessors import NbGraderPreprocessor, OverwriteCells
from traitlets import Unicode

from . import state

__all__ = ["MAX_CELLS", "RepairCells", "first_copies"]

#: the most cells a submission may have: the largest notebook has 74, and each cell
#: costs the grader (5000 one-letter Markdown cells: 5.6 s of CPU for one HTML page,
#: which the feedback and every Formgrader view make; a 20 MB file holds 190 000)
MAX_CELLS = 1000


def _nbg(cell) -> dict:
    meta = cell.get("metadata", {}).get("nbgrader")
    return meta if isinstance(meta, dict) else {}


def _gid(cell) -> str | None:
    """A cell's grade id, if it is text (a list, a number or a table is none)."""
    gid = _nbg(cell).get("grade_id")
    return gid if isinstance(gid, str) else None


def _marked(cell) -> bool:
    return "nbgrader" in cell.get("metadata", {})


def first_copies(cells) -> dict[str, int]:
    """The rule for duplicates, one for the whole pipeline: {grade id: the index of its
    first cell}. :class:`RepairCells` strips the later copies before execution and
    :class:`course_lib.grader.trusted.TrustedGrades` scores only the first.

    Examples
    --------
    >>> cells = [{"metadata": {"nbgrader": {"grade_id": g}}} for g in "aba"]
    >>> first_copies(cells)
    {'a': 0, 'b': 1}
    """
    out: dict[str, int] = {}
    for i, cell in enumerate(cells):
        gid = _gid(cell)
        if gid is not None:
            out.setdefault(gid, i)
    return out


class RepairCells(NbGraderPreprocessor):
    """Duplicates, unknown ids and missing graded cells repaired (see the module)."""

    root = Unicode("", help="The course folder, where the notes are kept.").tag(config=True)

    def preprocess(self, nb, resources):
        from nbgrader.api import Gradebook

        if len(nb.cells) > MAX_CELLS:  # (make autograde refuses it before nbgrader)
            raise ValueError(f"{len(nb.cells)} cells, more than a submission may ({MAX_CELLS})")
        nbg = resources["nbgrader"]
        with Gradebook(nbg["db_url"]) as gb:
            source = gb.find_notebook(nbg["notebook"], nbg["assignment"])
            order = [c.name for c in source.source_cells]
            graded = {c.name: c for c in source.grade_cells}
            solution = {c.name for c in source.solution_cells}
            canon = {
                c.name: _canonical(c.name, c.locked, graded.get(c.name), c.name in solution)
                for c in source.source_cells
            }
            types = {c.name: c.cell_type for c in source.source_cells}
            notes = self._plain_text(nb) + self._shown(nb)
            notes += self._retype(nb, types) + self._dedupe(nb, canon)
            notes += self._restore(nb, order, graded, solution, gb, source)
        if notes and self.root:
            state.add_notes(Path(self.root), nbg["student"], nbg["assignment"], notes)
        for line in notes:
            self.log.warning("%s: %s", nbg["student"], line)
        return nb, resources

    @staticmethod
    def _plain_text(nb) -> list[str]:
        """Text that is not Unicode (a lone surrogate: a valid JSON escape) anywhere in
        the notebook made U+FFFD: nbgrader could not write the graded notebook (a
        ``UnicodeEncodeError``: the submission went ungraded)."""
        from .outputs import unicode_only

        fixed = unicode_only(nb)
        if fixed == nb:
            return []
        fixed = nbformat.from_dict(fixed)
        nb.clear()
        nb.update(fixed)
        return ["text that is not Unicode (a lone surrogate) was replaced by \ufffd"]

    @staticmethod
    def _shown(nb) -> list[str]:
        """Cell metadata that hides a cell's code from every page made of the notebook
        (nbconvert leaves out the input of a cell marked ``transient.remove_source``):
        the Formgrader showed the instructor none of the student's code there."""
        notes = []
        for i, cell in enumerate(nb.cells):
            meta = cell.get("metadata")
            if isinstance(meta, dict) and "transient" in meta:
                del meta["transient"]
                notes.append(f"cell {i + 1}'s metadata hid it from the pages: shown")
        return notes

    @staticmethod
    def _retype(nb, types: dict[str, str]) -> list[str]:
        """A cell of another type than the source cell whose grade id it holds (a raw
        or Markdown cell with a test cell's id, put before it: as "the first copy" it
        took that cell's place, which lost its points) is not that cell: its nbgrader
        metadata goes."""
        notes = []
        for i, cell in enumerate(nb.cells):
            gid = _gid(cell)
            if gid in types and cell.get("cell_type") != types[gid]:
                del cell.metadata["nbgrader"]
                notes.append(
                    f"cell {i + 1}, a {cell.get('cell_type')} cell, held the grade id of the "
                    f"{types[gid]} cell {gid}: graded as plain {cell.get('cell_type')}"
                )
        return notes

    @staticmethod
    def _dedupe(nb, known: dict[str, dict]) -> list[str]:
        notes: list[str] = []
        first = first_copies(nb.cells)
        for i, cell in enumerate(nb.cells):
            if not _marked(cell):
                continue
            gid = _gid(cell)
            if gid is None:
                if _nbg(cell).get("grade_id") is not None:
                    notes.append(f"cell {i + 1} had a grade id that is not text: ignored")
                elif any(_nbg(cell).get(k) for k in ("grade", "solution", "locked", "task")):
                    notes.append(f"cell {i + 1} had grading metadata without a grade id: ignored")
                why = None
            elif first[gid] != i:
                why = f"cell {gid} appears more than once: the first copy is graded"
            elif gid not in known:
                why = f"cell id {gid!r} is not in the assignment (renamed?): graded as plain code"
            else:
                meta = cell.metadata["nbgrader"]
                changed = [
                    k
                    for k, v in known[gid].items()
                    if k != "schema_version" and _same(meta.get(k)) != _same(v)
                ]
                if changed:
                    notes.append(f"cell {gid}: grading metadata {', '.join(changed)} put back")
                meta.update(known[gid])  # the gradebook says what the cell is
                continue
            del cell.metadata["nbgrader"]
            if why:
                notes.append(why)
        return notes

    @staticmethod
    def _restore(nb, order, graded, solution, gb, source) -> list[str]:
        notes = []
        present = {_gid(c) for c in nb.cells}
        cells = {c.name: c for c in source.source_cells}
        make = OverwriteCells()
        for pos, gid in enumerate(order):
            if gid not in graded or gid in present:
                continue
            cell = nbformat.from_dict(  # nested NotebookNodes, as nbgrader reads them
                make.missing_cell_transform(
                    cells[gid], graded[gid].max_score, is_solution=gid in solution
                )
            )
            at = 0
            for prev in [gid, *reversed(order[:pos])]:
                idx = _anchor(nb, prev, cells[prev].source)
                if idx is not None:
                    at = idx + 1
                    break
            nb.cells.insert(at, cell)
            present.add(gid)
            notes.append(
                f"test cell {gid} was missing (deleted, or its metadata stripped): "
                "restored from the assignment after its place and graded"
            )
        return notes


def _same(value):
    """A metadata value as compared: absent is False, numbers as floats."""
    if value is None or isinstance(value, bool):
        return bool(value)
    return float(value) if isinstance(value, int | float) else value


def _canonical(gid: str, locked: bool, graded, solution: bool) -> dict:
    """The nbgrader metadata of a source cell, as the gradebook records it."""
    meta = {
        "grade_id": gid,
        "grade": graded is not None,
        "solution": solution,
        "locked": bool(locked),
        "task": False,
        "schema_version": 3,
    }
    if graded is not None:
        meta["points"] = float(graded.max_score)
    return meta


def _visible(text: str) -> str:
    """The part of a test cell that students see (before the hidden tests), normalised."""
    return "\n".join(
        ln.rstrip() for ln in text.split("### BEGIN HIDDEN TESTS")[0].splitlines()
    ).strip()


def _anchor(nb, gid: str, source_text: str) -> int | None:
    """Where the source cell ``gid`` is in the notebook: the cell with that grade id,
    else a cell without metadata that holds its visible text (a stripped copy)."""
    for i, c in enumerate(nb.cells):
        if _gid(c) == gid:
            return i
    want = _visible(source_text)
    if not want:
        return None
    for i, c in enumerate(nb.cells):
        if not _marked(c) and _visible(c.get("source", "")) == want:
            return i
    return None
