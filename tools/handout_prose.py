"""Prose that points at what a handout page does not show (issue 22, item 1).

"The handout's slider moves ...", "keys as printed above", "the figure below",
"Figure 5.3": each such phrase in a markdown cell needs, on the same page of the same
edition, the thing it names nearby (in its ``##`` section, or within
:data:`WINDOW` cells in the direction it says): a slider player (or an animation), a
figure, or a printed output. :func:`absent_references` lists the phrases that point at
nothing, naming the notebook, the edition, the cell (its index in the source notebook) and
the phrase. It reads a notebook's stored outputs (what ``make regen`` writes and the
handout build shows), through the same preparation as the pages
(:func:`tools.handout_render.prepare`), so it needs no kernel and no browser.
"""

from __future__ import annotations

import base64
import json
import re
from dataclasses import dataclass

import nbformat

from . import handout_cells as hc
from .handout_render import SLIDER_META, PageState, prepare
from .student import student_notebook

WINDOW = 3  # cells beyond the section, in the phrase's direction
SOURCE_INDEX = "handout_source_index"
# (what it needs, direction, pattern); direction "above", "below" or "near" (either way)
PHRASES: list[tuple[str, str, re.Pattern]] = [
    ("player", "near", re.compile(r"\bsliders?\b|\bplayers?\b", re.I)),
    ("player", "above", re.compile(r"\banimation (?:above)\b", re.I)),
    ("player", "below", re.compile(r"\banimation (?:below)\b", re.I)),
    (
        "figure",
        "above",
        re.compile(
            r"\b(?:figures?|plots?|graphs?|panels?|curves?|pictures?|diagrams?) above\b"
            r"|\b(?:plotted|drawn|sketched) above\b",
            re.I,
        ),
    ),
    (
        "figure",
        "below",
        re.compile(
            r"\b(?:figures?|plots?|graphs?|panels?|curves?|pictures?|diagrams?) below\b"
            r"|\b(?:plotted|drawn|sketched) below\b",
            re.I,
        ),
    ),
    ("output", "above", re.compile(r"\b(?:printed|listed|tabulated|output|table) above\b", re.I)),
    ("output", "below", re.compile(r"\b(?:printed|listed|tabulated|output|table) below\b", re.I)),
]
FIGURE_REF = re.compile(r"\bFig(?:ure|\.)\s*(\d+\.\d+)\b")
QUOTED = re.compile(r"\"[^\"\n]*\"|“[^”]*”")
MD_TABLE = re.compile(r"^\s*\|?\s*:?-{3,}", re.M)


@dataclass
class Absent:
    notebook: str
    edition: str
    cell: int
    phrase: str
    needs: str
    direction: str

    def __str__(self) -> str:
        where = {"near": "near it", "above": "above it", "below": "below it"}[self.direction]
        return (
            f"{self.notebook} ({self.edition} edition), cell {self.cell}: "
            f"{self.phrase!r} but the page shows no {self.needs} {where}"
        )


def _fake_sliders(nb: nbformat.NotebookNode) -> list[dict]:
    """Frames for every ``handout_slider`` figure: its own image, twice (the prose check
    needs to know where players are, not what they show)."""
    found: dict[int, dict] = {}
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            tag = out.get("metadata", {}).get(SLIDER_META)
            if isinstance(tag, dict) and "image/png" in out.get("data", {}):
                png = out["data"]["image/png"]
                found[tag["index"]] = {
                    "name": tag["name"],
                    "label": tag["name"],
                    "values": [0.0, 1.0],
                    "value": 0.0,
                    "frames": [png, png],
                }
    n = max(found, default=-1) + 1
    blank = base64.b64encode(b"").decode()
    return [
        found.get(i, {"name": "", "label": "", "values": [0, 1], "value": 0, "frames": [blank]})
        for i in range(n)
    ]


def edition_notebook(nb: nbformat.NotebookNode, stem: str, edition: str, name: str = ""):
    """The cells of one edition's page, outputs prepared as the handout build does, each
    cell's source index in its metadata (:data:`SOURCE_INDEX`)."""
    nb = nbformat.from_dict(json.loads(json.dumps(nb)))
    for i, cell in enumerate(nb.cells):
        cell.metadata[SOURCE_INDEX] = i
    hc.number_figures(nb, stem)
    sliders = _fake_sliders(nb)
    if edition == "student":
        nb = student_notebook(nb, name or stem)
        hc.number_figures(nb, stem)  # as the handout build numbers the student edition
    prepare(nb, stem, edition, sliders, PageState())
    return nb


def shows(cell) -> set[str]:
    """What a prepared code cell shows: "player", "figure", "output" (a kind implies the
    ones after it: a player is a figure, a figure is an output), or "note" (a student note
    saying what the reader's own code draws there)."""
    kinds: set[str] = set()
    if cell.cell_type == "markdown":
        return {"output"} if MD_TABLE.search(cell.source) else kinds
    for out in cell.get("outputs", []):
        html_ = hc._text(out.get("data", {}).get("text/html", ""))
        if "handout-note" in html_:
            kinds.add("note")
            continue
        kinds.add("output")
        if "<figure" in html_ or hc.has_image(out):
            kinds.add("figure")
        if "handout-player" in html_ or 'class="animation"' in html_:
            kinds |= {"player", "figure"}
    return kinds


def _window(cells, k: int, direction: str, sections: list[str]) -> list:
    same = [j for j in range(len(cells)) if sections[j] == sections[k] and j != k]
    before = [j for j in same if j < k] + list(range(max(0, k - WINDOW), k))
    after = [j for j in same if j > k] + list(range(k + 1, min(len(cells), k + 1 + WINDOW)))
    picked = {"above": before, "below": after, "near": before + after}[direction]
    return [cells[j] for j in sorted(set(picked))]


def _answers(needs: str, kinds: set[str], edition: str) -> bool:
    """Whether a cell showing ``kinds`` is what a phrase needing ``needs`` points at. In the
    student edition a student note in place of a figure or player answers for it: the page
    says there what the reader's own code will draw."""
    if needs in kinds:
        return True
    return edition == "student" and needs in ("player", "figure") and "note" in kinds


def absent_references(nb: nbformat.NotebookNode, stem: str, edition: str) -> list[Absent]:
    """Every phrase of the edition's markdown that names a slider, figure or printed
    output the page does not show near it (see the module's docstring)."""
    page = edition_notebook(nb, stem, edition, stem)
    cells = page.cells
    sections = hc.section_titles(page)
    numbers = {
        n
        for c in cells
        for o in c.get("outputs", [])
        for n in re.findall(
            r'class="handout-fignum">Figure ([\d.]+)\.',
            hc._text(o.get("data", {}).get("text/html", "")),
        )
    }
    found: list[Absent] = []
    for k, cell in enumerate(cells):
        if cell.cell_type != "markdown":
            continue
        text = QUOTED.sub(" ", re.sub(r"`[^`]*`", " ", cell.source))
        index = cell.metadata.get(SOURCE_INDEX, k)
        for needs, direction, pattern in PHRASES:
            for m in pattern.finditer(text):
                near = _window(cells, k, direction, sections)
                side = {"above": text[: m.start()], "below": text[m.end() :]}.get(direction, text)
                if needs == "output" and MD_TABLE.search(side):
                    continue  # a markdown table of the same cell
                if not any(_answers(needs, shows(c), edition) for c in near):
                    found.append(Absent(stem, edition, index, m.group(0), needs, direction))
        for m in FIGURE_REF.finditer(text):
            if m.group(1) not in numbers:
                found.append(Absent(stem, edition, index, m.group(0), "such figure", "near"))
    return found
