"""The cells of a handout page (:mod:`tools.handouts`, step 2, before nbconvert): what each
edition shows of a code cell.

* **Code** reads as a worked solution: the ``### BEGIN/END SOLUTION`` markers and the
  ``### BEGIN HIDDEN TESTS`` ... ``### END HIDDEN TESTS`` blocks are removed (the student
  edition has had them replaced by stubs already, :mod:`tools.student`), and so are the
  tooling comments (``# NBVAL_IGNORE_OUTPUT``, ``# fmt: skip``, ``# noqa``,
  ``# type: ignore``), which speak to nbval, ruff and mypy, not to a reader.
* **Outputs**: the ``verified [P26] ... (matches the key, rtol ...)`` lines of
  ``course_lib.verify`` become one quiet mark per cell (a ``<details>`` "✓ verified" with
  the lines inside); stray reprs (``<function ...>``, ``<... at 0x...>``) are dropped.
* **Figures** are numbered ``Figure N.k`` (N the notebook's number, k in the order of the
  instructor edition, so that both editions give a figure the same number), with the cell's
  ``metadata.handout.caption`` as caption and alt text (else an alt text from the axis
  labels the cell's code sets, else the figure's number and section); the offline player of
  a ``handout_slider`` figure goes inside the same ``<figure>`` (on screen the player,
  in print the static figure).
* **Student notes**: in the student edition, a code cell whose output is not shown and
  whose metadata has ``handout.student_note`` gets that sentence, styled as a note, in place
  of the output (with the number of the figure it stands for).
"""

from __future__ import annotations

import html
import io
import re
import tokenize

import nbformat

from .course import cells

FIGURE_META = "handout_figure"  # output metadata: the figure's number ("5.3")
FIGURES_META = "handout_figures"  # cell metadata: the numbers of the cell's figures
IMAGE_MIMES = ("image/png", "image/jpeg", "image/svg+xml")
VERIFIED = re.compile(r"^verified \[(?P<problem>[^\]]+)\] (?P<rest>.*)$")
TOOLING = re.compile(
    r"\s*#\s*(?:NBVAL_\w*|fmt:\s*(?:skip|off|on)\b|noqa\b|type:\s*ignore\b|pragma:\s*no cover\b)"
    r".*$"
)
STRAY_REPR = re.compile(
    r"^\[?<[\w.]+(?:[ .][^\n]*)?>\]?$|\bat 0x[0-9a-f]+>|^(?:Text|Line2D)\(", re.S
)
LABEL_CALL = re.compile(
    r"""\b(?:set_)?(xlabel|ylabel|title|suptitle)\s*[(=]\s*[rfb]?(["'])(.+?)\2"""
)


# --- code ------------------------------------------------------------------------------
def _comment_cuts(source: str) -> dict[int, int]:
    """Line number (0-based) -> column where a tooling comment starts."""
    cuts: dict[int, int] = {}
    text = cells.python_text(source)
    try:
        tokens = list(tokenize.generate_tokens(io.StringIO(text + "\n").readline))
    except (tokenize.TokenError, IndentationError, SyntaxError):
        tokens = []
        for n, line in enumerate(text.splitlines()):
            m = TOOLING.search(line)
            if m and "'" not in line[: m.start()] and '"' not in line[: m.start()]:
                cuts[n] = m.start()
        return cuts
    for tok in tokens:
        if tok.type != tokenize.COMMENT:
            continue
        m = TOOLING.search(tok.string)
        if m:
            row, col = tok.start
            cuts[row - 1] = col + m.start()
    return cuts


def clean_source(source: str) -> tuple[str, int]:
    """The code as a reader sees it: no solution markers, no hidden-test blocks, no
    tooling comments. Returns (code, number of hidden-test blocks removed)."""
    lines = source.splitlines()
    cuts = _comment_cuts(source)
    out: list[str] = []
    hidden = 0
    in_hidden = False
    for n, line in enumerate(lines):
        s = line.strip()
        if s.startswith(cells.BEGIN_HIDDEN):
            in_hidden, hidden = True, hidden + 1
            while out and not out[-1].strip():  # the gap before it goes with it
                out.pop()
            continue
        if s.startswith(cells.END_HIDDEN):
            in_hidden = False
            continue
        if in_hidden or s.startswith((cells.BEGIN_SOLUTION, cells.END_SOLUTION)):
            continue
        if n in cuts:
            kept = line[: cuts[n]].rstrip()
            if not kept.strip():
                continue  # the line was only the tooling comment
            line = kept
        out.append(line)
    while out and not out[-1].strip():
        out.pop()
    return "\n".join(out), hidden


# --- outputs ---------------------------------------------------------------------------
def _text(value) -> str:
    return "".join(value) if isinstance(value, list) else str(value)


def is_stray_repr(out: dict) -> bool:
    """An ``Out[]`` that is only a Python object's repr (``<function f(x)>``)."""
    if out.get("output_type") != "execute_result":
        return False
    data = out.get("data", {})
    if set(data) != {"text/plain"}:
        return False
    return bool(STRAY_REPR.search(_text(data["text/plain"]).strip()))


def verified_mark(lines: list[str], hidden: int) -> str:
    """One quiet mark for a cell's ``verified`` lines: "✓ verified", details inside."""
    items = []
    for line in lines:
        m = VERIFIED.match(line)
        rest = m.group("rest") if m else line
        what, _, how = rest.partition("  (")
        how = how.rstrip(")")
        items.append(
            f"<li><code>[{html.escape(m.group('problem') if m else '?')}] "
            f"{html.escape(what.strip())}</code>"
            + (f" <span>{html.escape(how)}</span>" if how else "")
            + "</li>"
        )
    n = len(lines)
    count = f" ({n})" if n > 1 else ""
    second = (
        f"<p>Also checked a second, independent way ({hidden} hidden "
        f"check{'s' if hidden != 1 else ''}, in the tests of the grading).</p>"
        if hidden
        else ""
    )
    title = html.escape("; ".join(lines), quote=True)
    return (
        f'<details class="handout-verified" title="{title}">'
        f"<summary>✓ verified{count}</summary><ul>{''.join(items)}</ul>{second}</details>"
    )


def clean_outputs(cell: nbformat.NotebookNode, hidden: int) -> None:
    """Drop stray reprs; gather the ``verified`` lines into one mark at the cell's end."""
    kept, verified = [], []
    for out in cell.get("outputs", []):
        if is_stray_repr(out):
            continue
        if out.get("output_type") == "stream" and out.get("name") == "stdout":
            lines = _text(out["text"]).splitlines(keepends=True)
            rest = [ln for ln in lines if not VERIFIED.match(ln.rstrip("\n"))]
            verified += [ln.rstrip("\n") for ln in lines if VERIFIED.match(ln.rstrip("\n"))]
            if not "".join(rest).strip():
                continue
            out["text"] = "".join(rest)
        kept.append(out)
    if verified:
        kept.append(
            nbformat.v4.new_output(
                "display_data", data={"text/html": verified_mark(verified, hidden)}
            )
        )
    cell.outputs = kept


INTERACT = re.compile(r"(?<![\w.])(?:widgets\.)?interact\(")
WIDGET_NOTE = (
    '<p class="handout-widget-note">In JupyterLab this cell shows live sliders (they need '
    "a running kernel); the handout has no output for it.</p>"
)


def widget_note(cell: nbformat.NotebookNode) -> None:
    """An ``interact(...)`` cell with no output (its sliders live only in a kernel) gets one
    quiet line saying so, instead of code that seems to draw nothing."""
    if cell.cell_type != "code" or cell.get("outputs") or handout_meta(cell).get("student_note"):
        return
    if INTERACT.search(cell.source):
        cell.outputs = [nbformat.v4.new_output("display_data", data={"text/html": WIDGET_NOTE})]


# --- figures ---------------------------------------------------------------------------
def chapter_of(stem: str) -> str:
    m = re.match(r"(\d+)", stem)
    return str(int(m.group(1))) if m else stem


def has_image(out: dict) -> bool:
    return any(m in out.get("data", {}) for m in IMAGE_MIMES)


def number_figures(nb: nbformat.NotebookNode, stem: str) -> int:
    """Number the figures this edition shows, ``N.1``, ``N.2``… in order: stamp every figure
    output with its number and each cell with the numbers of its figures.

    Called on the instructor notebook, then on the student edition made from it: there a
    figure the edition drops leaves no gap, and a cell whose figures need the student's code
    (no outputs, a ``handout.student_note`` standing for them) takes as many numbers as it
    had figures, so the note reads "Figure N.k" for the figure the student will draw.
    Returns the number of figures."""
    chapter, k = chapter_of(stem), 0
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        figs = [o for o in cell.get("outputs", []) if has_image(o) or _is_animation(o)]
        had = len(cell.metadata.get(FIGURES_META, []))
        stands_for = (
            had if not cell.get("outputs") and handout_meta(cell).get("student_note") else 0
        )
        numbers = [f"{chapter}.{k + j + 1}" for j in range(len(figs) or stands_for)]
        k += len(numbers)
        for out, number in zip(figs, numbers, strict=False):
            out.setdefault("metadata", {})[FIGURE_META] = number
        if numbers:
            cell.metadata[FIGURES_META] = numbers
        else:
            cell.metadata.pop(FIGURES_META, None)
    return k


def _is_animation(out: dict) -> bool:
    return 'class="animation"' in _text(out.get("data", {}).get("text/html", ""))


def handout_meta(cell) -> dict:
    meta = cell.get("metadata", {}).get("handout", {})
    return meta if isinstance(meta, dict) else {}


def plain_tex(text: str) -> str:
    """Caption text for an alt attribute: markdown and ``$`` delimiters dropped."""
    text = re.sub(r"\$+", "", text)
    text = re.sub(r"\\(?:mathrm|text|mathbf|operatorname)\{([^}]*)\}", r"\1", text)
    text = re.sub(r"\\([A-Za-z]+)", r"\1", text)
    text = re.sub(r"[*_`{}]", "", text)
    return " ".join(text.split())


def axis_alt(sources: list[str]) -> str:
    """An alt text from the titles and axis labels the code sets (``set_xlabel("t (s)")``,
    ``ax.set(ylabel=...)``), or "" if it sets none."""
    found: dict[str, list[str]] = {}
    for src in sources:
        for m in LABEL_CALL.finditer(src):
            kind, label = m.group(1), m.group(3)
            if "{" in label:  # an f-string: keep the words
                label = re.sub(r"\{[^}]*\}", "…", label)
            found.setdefault(kind, [])
            if label not in found[kind]:
                found[kind].append(label)
    parts = []
    titles = found.get("suptitle", []) + found.get("title", [])
    if titles:
        parts.append("; ".join(titles[:3]))
    ys, xs = found.get("ylabel", []), found.get("xlabel", [])
    if ys and xs:
        parts.append(f"{', '.join(ys[:3])} against {', '.join(xs[:2])}")
    elif ys or xs:
        parts.append(", ".join((ys or xs)[:3]))
    return plain_tex(". ".join(parts))


def figure_html(out: dict, number: str, caption_html: str, alt: str, player: str = "") -> str:
    """A numbered ``<figure>``: the static image (hidden on screen when a player follows),
    the player, the caption."""
    data = out["data"]
    attrs = ""
    meta = out.get("metadata", {})
    for mime in IMAGE_MIMES:
        if mime in data:
            size = meta.get(mime, {}) if isinstance(meta.get(mime), dict) else {}
            for dim in ("width", "height"):
                if dim in size:
                    attrs += f' {dim}="{int(size[dim])}"'
            if mime == "image/svg+xml":
                src = "data:image/svg+xml;charset=utf-8," + html.escape(
                    _text(data[mime]).replace("#", "%23"), quote=True
                )
            else:
                src = f"data:{mime};base64,{_text(data[mime]).strip()}"
            break
    fid = "figure-" + number.replace(".", "-")
    static = "handout-static" + (" has-player" if player else "")
    img = f'<img class="{static}" src="{src}" alt="{html.escape(alt, quote=True)}"{attrs}>'
    cap = f'<figcaption><span class="handout-fignum">Figure {number}.</span> {caption_html}'
    return f'<figure class="handout-figure" id="{fid}">{img}{player}{cap}</figcaption></figure>'


def section_titles(nb: nbformat.NotebookNode) -> list[str]:
    """The ``##`` section each cell is in ("" before the first)."""
    current, out = "", []
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            for line in cell.source.splitlines():
                m = re.match(r"^##\s+(.+?)\s*$", line)
                if m:
                    current = m.group(1)
        out.append(current)
    return out


def defined_functions(nb: nbformat.NotebookNode) -> dict[str, str]:
    """``def name`` -> the source of the cell that defines it (for alt texts)."""
    found: dict[str, str] = {}
    for cell in nb.cells:
        if cell.cell_type == "code":
            for m in re.finditer(r"^\s*def\s+(\w+)\s*\(", cell.source, flags=re.M):
                found[m.group(1)] = cell.source
    return found


def figures(nb: nbformat.NotebookNode, render_md, players: dict[int, str]) -> int:
    """Replace every numbered figure output by its ``<figure>`` (``players``: slider index
    -> player HTML, put inside the figure of its static image). Returns how many."""
    sections, defs, n = section_titles(nb), defined_functions(nb), 0
    for cell, section in zip(nb.cells, sections, strict=True):
        if cell.cell_type != "code":
            continue
        caption = handout_meta(cell).get("caption", "")
        for out in cell.get("outputs", []):
            number = out.get("metadata", {}).get(FIGURE_META)
            if number is None or not (has_image(out) or _is_animation(out)):
                continue
            n += 1
            if caption:
                alt, cap_html = plain_tex(caption), render_md(caption)
            else:
                called = [defs[f] for f in re.findall(r"\b(\w+)\s*\(", cell.source) if f in defs]
                alt = axis_alt([cell.source, *called])
                alt = alt or f"Figure {number}, section {plain_tex(section) or 'of the notebook'}"
                cap_html = ""
            if _is_animation(out):
                body = _text(out["data"]["text/html"])
                # the animation's frame is an <img> of its own: it gets the figure's alt text
                alt_attr = f'<img alt="{html.escape(alt, quote=True)}" '
                body = re.sub(r"<img (?![^>]*\balt=)", alt_attr.replace("\\", "\\\\"), body)
                fid = "figure-" + number.replace(".", "-")
                out["data"] = {
                    "text/html": f'<figure class="handout-figure" id="{fid}" aria-label='
                    f'"{html.escape(alt, quote=True)}">{body}<figcaption><span '
                    f'class="handout-fignum">Figure {number}.</span> {cap_html}'
                    "</figcaption></figure>"
                }
                continue
            tag = out.get("metadata", {}).get("handout_slider")
            player = players.get(tag["index"], "") if isinstance(tag, dict) else ""
            new = figure_html(out, number, cap_html, alt, player)
            out.clear()
            out.update(nbformat.v4.new_output("display_data", data={"text/html": new}, metadata={}))
    return n


def student_notes(nb: nbformat.NotebookNode, render_md) -> int:
    """In place of the missing output of each cell with ``handout.student_note``: the
    sentence, as a note (numbered as the figure it stands for). Returns how many."""
    n = 0
    for cell in nb.cells:
        if cell.cell_type != "code" or cell.get("outputs"):
            continue
        note = handout_meta(cell).get("student_note")
        if not note:
            continue
        numbers = cell.metadata.get(FIGURES_META, [])
        label = (
            f'<span class="handout-fignum">Figure {", ".join(numbers)}.</span> ' if numbers else ""
        )
        fid = f' id="figure-{numbers[0].replace(".", "-")}"' if numbers else ""
        cell.outputs = [
            nbformat.v4.new_output(
                "display_data",
                data={
                    "text/html": f'<div class="handout-note" role="note"{fid}>'
                    f'<span class="handout-note-label">Your output:</span> '
                    f"{label}{render_md(note)}</div>"
                },
            )
        ]
        n += 1
    return n
