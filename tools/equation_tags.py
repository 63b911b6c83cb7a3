"""Write each notebook's equation numbers into its markdown (issue 22, item 6).

The handouts number the display equations of a notebook's markdown (5.1), (5.2)... at
build time (:func:`tools.handout_render.typeset`); JupyterLab's MathJax numbers nothing
(no ``tags`` setting, and ``\\eqref`` across cells gives (???)). This tool writes the
numbers the handout assigns today into the source as explicit ``\\tag{5.2}``, which both
render, so that a reader sees the same numbers in JupyterLab, on the web page and on
paper:

* each numbered display equation without a ``\\tag`` gets ``\\tag{N.k}``, the number the
  renderer gives it (found by typesetting the notebook's markdown as the handout does:
  same parser, same MathJax, same order);
* each ``\\eqref{label}`` / ``\\ref{label}`` in the markdown becomes the written number,
  ``equation (5.2)`` (or ``(5.2)`` after the word "equation" or in a list of numbers),
  which the handout turns into a link to the equation
  (:func:`tools.handout_render.eq_xrefs`) and JupyterLab shows as it is.

The rewrite is mechanical and idempotent: a second run changes nothing, since every
numbered equation then carries its tag and the renderer keeps an explicit tag's number
(and numbers an untagged equation after it from there: no number twice).

Usage: ``python -m tools.equation_tags [--check] [NOTEBOOK ...]`` (default: every
notebook in ``notebooks/``). ``--check`` writes nothing and exits 1 if a notebook would
change.
"""

from __future__ import annotations

import json
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import nbformat
from nbconvert.filters.markdown_mistune import MarkdownWithMath

from .handout_cells import chapter_of
from .handout_render import HandoutRenderer, PageState, typeset
from .nbtools import notebooks, read, write

# the environments that number themselves: a tag goes inside, before the end
NUMBERING_ENV = re.compile(
    r"^\\begin\{(equation|align|gather|multline|flalign|alignat)\}.*\\end\{\1\}$", re.S
)
TAG_TEXT = re.compile(r"<mlabeledtr><mtd><mtext>\(([^()]*)\)</mtext>")
LABEL = re.compile(r"\\label\{([^{}]+)\}")


class EquationTagError(ValueError):
    """A display equation the tool cannot tag mechanically (say, one with two numbers)."""


@dataclass
class Display:
    """One display equation of the markdown: its cell, TeX and assigned numbers."""

    cell: int
    tex: str
    tags: list[str]


def displays(nb: nbformat.NotebookNode, stem: str) -> list[Display]:
    """The markdown's display equations in page order, with the numbers the handout's
    renderer gives them (:func:`tools.handout_render.typeset`, one node run)."""
    state = PageState()
    where: list[int] = []
    for i, cell in enumerate(nb.cells):
        if cell.cell_type != "markdown":
            continue
        MarkdownWithMath(renderer=HandoutRenderer(state, escape=False)).render(cell.source)
        where += [i] * (len(state.math) - len(where))
    exprs = [(tex, display, display) for tex, display, _ in state.math]
    page = typeset([exprs], [chapter_of(stem)])["pages"][0]
    if page["errors"]:
        j, msg = page["errors"][0]
        raise EquationTagError(f"{stem}: TeX error in {state.math[j][0]!r}: {msg}")
    return [
        Display(where[j], tex, TAG_TEXT.findall(page["math"][j]))
        for j, (tex, display, _) in enumerate(state.math)
        if display
    ]


def tagged(tex: str, tag: str) -> str:
    """``tex`` with ``\\tag{tag}``: inside a numbering environment, before its end."""
    if NUMBERING_ENV.match(tex):
        end = tex.rindex("\\end{")
        return f"{tex[:end].rstrip()} \\tag{{{tag}}}\n{tex[end:]}"
    return f"{tex} \\tag{{{tag}}}"


def written_ref(source: str, start: int, tag: str, eq: bool) -> str:
    """The written number replacing a reference at ``source[start]``: ``(5.2)`` after
    "equation(s)", "eq." or another number of a list, else ``equation (5.2)``; ``5.2``
    for a ``\\ref``."""
    if not eq:
        return tag
    before = source[max(0, start - 40) : start]
    listed = r"(?:[Ee]quations?|[Ee]qs?\.)\s*$|\)(?:,\s*|,?\s+(?:and|or|to)\s+)$"
    return f"({tag})" if re.search(listed, before) else f"equation ({tag})"


def replace_refs(source: str, labels: dict[str, str]) -> str:
    """Every ``\\eqref{L}`` and ``\\ref{L}`` of a known label as its written number (a
    ``$…$`` holding only the reference loses its dollars)."""
    ref = re.compile(r"\$\s*\\(eq)?ref\{([^{}]+)\}\s*\$|\\(eq)?ref\{([^{}]+)\}")
    out, last = [], 0
    for m in ref.finditer(source):
        label = m.group(2) or m.group(4)
        if label not in labels:
            continue
        eq = bool(m.group(1) if m.group(2) else m.group(3))
        out.append(source[last : m.start()])
        done = "".join(out)  # the text so far, its references already written
        out.append(written_ref(done, len(done), labels[label], eq))
        last = m.end()
    return "".join(out) + source[last:]


def tag_notebook(nb: nbformat.NotebookNode, stem: str) -> tuple[nbformat.NotebookNode, int]:
    """The notebook with its numbers written in (a copy) and the number of edits."""
    for cell in nb.cells:
        caption = str(cell.get("metadata", {}).get("handout", {}))
        if "$$" in caption or "\\begin{" in caption:
            raise EquationTagError(f"{stem}: display math in a caption is numbered out of order")
    new = nbformat.from_dict(json.loads(json.dumps(nb)))
    edits = 0
    labels: dict[str, str] = {}
    cursor: dict[int, int] = {}
    for d in displays(new, stem):
        if len(d.tags) > 1:
            raise EquationTagError(
                f"{stem} cell {d.cell}: {len(d.tags)} numbers in one display "
                f"({', '.join(d.tags)}): tag each line by hand"
            )
        for label in LABEL.findall(d.tex):
            if d.tags:
                labels[label] = d.tags[0]
        source = new.cells[d.cell].source
        at = source.find(d.tex, cursor.get(d.cell, 0))
        if at < 0:
            raise EquationTagError(f"{stem} cell {d.cell}: cannot find {d.tex[:40]!r}")
        end = at + len(d.tex)
        if d.tags and "\\tag" not in d.tex:  # numbered by the renderer: write it down
            new_tex = tagged(d.tex, d.tags[0])
            source = source[:at] + new_tex + source[end:]
            end = at + len(new_tex)
            edits += 1
        new.cells[d.cell].source = source
        cursor[d.cell] = end
    for cell in new.cells:
        if cell.cell_type == "markdown":
            text = replace_refs(cell.source, labels)
            edits += text != cell.source
            cell.source = text
    return new, edits


def main(argv: list[str]) -> int:
    check = "--check" in argv
    paths = [Path(a) for a in argv if not a.startswith("-")] or notebooks()
    changed = 0
    for path in paths:
        nb = read(path)
        new, edits = tag_notebook(nb, path.stem)
        if not edits:
            print(f"{path.name}: unchanged")
            continue
        changed += 1
        print(f"{path.name}: {edits} edits{' (not written: --check)' if check else ''}")
        if not check:
            write(new, path)
    return 1 if check and changed else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
