"""The figure-label lint (issue 22, item 4): every axis of every figure labelled with its
unit, ``name (unit)``.

A static reading of what draws the figures, with no kernel (``make test`` executes no
notebook for it): the code cells of each notebook whose stored outputs hold a figure (an
image, or an animation), the functions of the notebook those cells call (transitively),
and the functions of ``course_lib/plotting.py`` they call. In that code:

* every axis label given as text (``ax.set_xlabel("t (s)")``, ``plt.ylabel(...)``,
  ``ax.set(xlabel=..., ylabel=...)``, ``fig.supxlabel(...)``, an ``xlabel=`` keyword of any
  call) must end with its unit in parentheses: ``"t (s)"``, ``r"$\\psi$ (deg)"``,
  ``"g (m/(N s))"``, ``"Re L (-)"`` for a quantity without a unit; an f-string's literal
  end counts (``f"{name} (m)"``);
* a label that is not text the lint can read (a variable) is reported as unresolved,
  unless it is the parameter of a function whose every call in the notebook passes text
  (then those texts are checked);
* a figure cell must set at least one x label and one y label in the code it reaches,
  unless that code turns its axes off (``ax.axis("off")``: a picture, not a plot); an
  axis of categories (``barh(names, values)``, tick labels set to names) is labelled by
  its names, which carry no unit.

What it cannot see: how many axes a loop draws (one label call in a loop over the axes
counts once), and labels a figure gets from a library's defaults (python-control's
``bode_plot`` labels its own axes: the cells that call it must set the labels
themselves to pass). ``python -m tools.figure_labels`` prints the violations per notebook.
"""

from __future__ import annotations

import ast
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import nbformat

from .nbtools import ROOT, notebooks, read

PLOTTING = ROOT / "course_lib" / "plotting.py"
UNIT = re.compile(r"\((?:[^()]|\([^()]*\))*\)\s*\$?\s*$")
AXES = {"xlabel": "x", "ylabel": "y", "supxlabel": "x", "supylabel": "y"}
IMAGE_MIMES = ("image/png", "image/jpeg", "image/svg+xml")


@dataclass(frozen=True)
class Violation:
    notebook: str
    cell: int | str  # the cell's index in the notebook, or "plotting.<function>"
    problem: str

    def __str__(self) -> str:
        where = f"cell {self.cell}" if isinstance(self.cell, int) else self.cell
        return f"{self.notebook} {where}: {self.problem}"


@dataclass
class Label:
    axis: str  # "x" or "y"
    text: str | None  # None: not text the lint can read
    code: str  # the expression, as written
    param: str | None = None  # the enclosing function's parameter it names, if any
    node: ast.expr | None = None


def _python(source: str) -> ast.Module | None:
    """A code cell as Python (IPython magics and shell lines blanked)."""
    lines = ["" if ln.lstrip().startswith(("%", "!")) else ln for ln in source.splitlines()]
    try:
        return ast.parse("\n".join(lines))
    except SyntaxError:
        return None


def _text(node: ast.expr) -> str | None:
    """The text of a label expression: a string, or an f-string's literal parts (each
    formatted value as ``…``); None for anything else."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value
    if isinstance(node, ast.JoinedStr):
        return "".join(v.value if isinstance(v, ast.Constant) else "…" for v in node.values)
    return None


def _label(axis: str, node: ast.expr, params: set[str]) -> Label:
    name = node.id if isinstance(node, ast.Name) and node.id in params else None
    return Label(axis, _text(node), ast.unparse(node), name, node)


def categorical(node: ast.Call, name: str) -> str | None:
    """The axis that a call labels with category names instead of a quantity: tick labels
    set (``set_yticks(pos, labels=names)``, ``set_xticklabels``), or ``barh(names, values)``
    (y) and ``bar(names, values)`` with names a list (x)."""
    m = re.fullmatch(r"(?:set_)?([xy])ticks|(?:set_)?([xy])ticklabels", name)
    if m and (m.group(2) or len(node.args) > 1 or any(k.arg == "labels" for k in node.keywords)):
        return m.group(1) or m.group(2)
    if name == "barh":
        return "y"
    first = node.args[0] if node.args else None
    names = isinstance(first, ast.List) or (
        isinstance(first, ast.Call) and getattr(first.func, "id", "") == "list"
    )
    return "x" if name == "bar" and names else None


def labels_in(tree: ast.AST, params: set[str] = frozenset()) -> tuple[list[Label], bool]:
    """The axis labels that ``tree`` sets (a categorical axis as a label ``"(names)"``, see
    :func:`categorical`), and whether it turns axes off."""
    found: list[Label] = []
    off = False
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        func = node.func
        name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
        axis = categorical(node, name)
        if axis:
            found.append(Label(axis, "categories (names)", name))
        method = name.removeprefix("set_")
        if method in AXES and node.args:
            found.append(_label(AXES[method], node.args[0], params))
        for kw in node.keywords:
            if kw.arg in AXES:
                found.append(_label(AXES[kw.arg], kw.value, params))
        if name in ("axis", "set_axis_off") and (
            name == "set_axis_off"
            or (node.args and _text(node.args[0]) == "off")
            or (
                node.args and isinstance(node.args[0], ast.Constant) and node.args[0].value is False
            )
        ):
            off = True
    return found, off


def functions(tree: ast.AST) -> dict[str, ast.FunctionDef]:
    return {
        n.name: n
        for n in ast.walk(tree)
        if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)  # type: ignore[misc]
    }


def called(tree: ast.AST) -> set[str]:
    """Names of the functions and methods ``tree`` calls (``f(...)``, ``obj.f(...)``), and
    of the functions it passes as arguments (``handout_slider(draw, ...)``)."""
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            out.add(f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", ""))
            out.update(a.id for a in node.args if isinstance(a, ast.Name))
            out.update(k.value.id for k in node.keywords if isinstance(k.value, ast.Name))
    return out


def arguments_for(tree_cells: list[ast.AST], func: str, param: str, index: int) -> list[str | None]:
    """The texts passed for parameter ``param`` (position ``index``) in every call of
    ``func`` in the notebook (None where one is not text)."""
    out: list[str | None] = []
    for tree in tree_cells:
        for node in ast.walk(tree):
            if not isinstance(node, ast.Call):
                continue
            f = node.func
            if (f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")) != func:
                continue
            kw = next((k.value for k in node.keywords if k.arg == param), None)
            arg = kw if kw is not None else (node.args[index] if index < len(node.args) else None)
            if arg is not None:
                out.append(_text(arg))
    return out


def has_figure(cell) -> bool:
    for out in cell.get("outputs", []):
        data = out.get("data", {})
        if any(m in data for m in IMAGE_MIMES):
            return True
        html = data.get("text/html", "")
        if 'class="animation"' in ("".join(html) if isinstance(html, list) else html):
            return True
    return False


def _unit_problems(labels: list[Label]) -> list[str]:
    bad = []
    for lab in labels:
        if lab.text is None:
            bad.append(f"{lab.axis} label {lab.code} is not text the lint can read")
        elif lab.text.strip() and not UNIT.search(lab.text):
            bad.append(f"{lab.axis} label {lab.text!r} has no unit in parentheses")
    return bad


def plotting_functions() -> dict[str, ast.AST]:
    """The top-level functions and classes of ``course_lib/plotting.py`` (by name; a class
    stands for all its methods)."""
    tree = ast.parse(PLOTTING.read_text(encoding="utf-8"))
    return {
        n.name: n
        for n in tree.body
        if isinstance(n, ast.FunctionDef | ast.ClassDef)  # type: ignore[misc]
    }


def imported_plotting(trees: list[ast.AST]) -> set[str]:
    """The names a notebook takes from course_lib.plotting (``from course_lib.plotting
    import X``; ``plotting.X`` after ``from course_lib import plotting``)."""
    names: set[str] = set()
    module = False
    for tree in trees:
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module == "course_lib.plotting":
                names.update(a.asname or a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module == "course_lib":
                module |= any(a.name == "plotting" for a in node.names)
    if module:
        for tree in trees:
            for node in ast.walk(tree):
                if (
                    isinstance(node, ast.Attribute)
                    and isinstance(node.value, ast.Name)
                    and node.value.id == "plotting"
                ):
                    names.add(node.attr)
    return names


def literal_texts(trees: list[ast.AST]) -> dict[str, list[str | None]]:
    """Names bound to a literal list, tuple or dict of label texts in the notebook (the
    values, for ``labels[i]`` and ``AXES.get(name, default)``)."""
    out: dict[str, list[str | None]] = {}
    for tree in trees:
        for node in ast.walk(tree):
            if isinstance(node, ast.Assign) and len(node.targets) == 1:
                target, value = node.targets[0], node.value
                if not isinstance(target, ast.Name):
                    continue
                if isinstance(value, ast.List | ast.Tuple):  # type: ignore[misc]
                    out[target.id] = [_text(v) for v in value.elts]
                elif isinstance(value, ast.Dict):
                    out[target.id] = [_text(v) for v in value.values]
    for tree in trees:  # ``for ax, ylabel in zip(axs, LABELS)``: ylabel takes LABELS' texts
        for node in ast.walk(tree):
            if not isinstance(node, ast.For):
                continue
            targets, sources = [node.target], [node.iter]
            it = node.iter
            if (
                isinstance(node.target, ast.Tuple)
                and isinstance(it, ast.Call)
                and getattr(it.func, "id", "") == "zip"
            ):
                targets, sources = list(node.target.elts), list(it.args)
            for target, src in zip(targets, sources, strict=False):
                if not isinstance(target, ast.Name):
                    continue
                if isinstance(src, ast.List | ast.Tuple):  # type: ignore[misc]
                    out[target.id] = [_text(v) for v in src.elts]
                elif isinstance(src, ast.Name) and src.id in out:
                    out[target.id] = out[src.id]
    return out


def resolve(node: ast.expr, literals: dict[str, list[str | None]]) -> list[str | None] | None:
    """The texts a label expression can take: ``labels[i]`` (every entry), ``D.get(k,
    default)`` and ``D[k]`` (every value, and the default); None if not of that form."""
    if isinstance(node, ast.Name) and node.id in literals:
        return literals[node.id]
    if (
        isinstance(node, ast.Subscript)
        and isinstance(node.value, ast.Name)
        and node.value.id in literals
    ):
        return literals[node.value.id]
    if (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Attribute)
        and node.func.attr == "get"
        and isinstance(node.func.value, ast.Name)
        and node.func.value.id in literals
    ):
        extra = [_text(node.args[1])] if len(node.args) > 1 else []
        return literals[node.func.value.id] + extra
    return None


def lint_notebook(nb: nbformat.NotebookNode, name: str) -> list[Violation]:
    """The violations of one notebook (its figure cells and what they call)."""
    cells = [(i, c) for i, c in enumerate(nb.cells) if c.cell_type == "code"]
    trees = {i: _python(c.source) for i, c in cells}
    defs: dict[str, ast.FunctionDef] = {}
    for tree in trees.values():
        if tree is not None:
            defs.update(functions(tree))
    parsed = [t for t in trees.values() if t is not None]
    lib = {k: v for k, v in plotting_functions().items() if k in imported_plotting(parsed)}
    literals = literal_texts(parsed)
    out: list[Violation] = []
    reported: set[tuple] = set()
    for i, cell in cells:
        tree = trees[i]
        if tree is None or not has_figure(cell):
            continue
        # the cell, then every notebook or course_lib.plotting function it reaches
        todo, seen, reach = list(called(tree)), set(), [("cell", tree, set())]
        while todo:
            f = todo.pop()
            if f in seen or f not in defs and f not in lib:
                continue
            seen.add(f)
            node = defs.get(f) or lib[f]
            params = {a.arg for a in node.args.args + node.args.kwonlyargs} if f in defs else set()
            reach.append((f if f in defs else f"plotting.{f}", node, params))
            if f in defs:  # course_lib.plotting's own calls are its business
                todo += called(node)
        axes: set[str] = set()
        off = False
        for where, node, params in reach:
            labels, turned_off = labels_in(node, params)
            off |= turned_off
            resolved: list[Label] = []
            for lab in labels:
                axes.add(lab.axis)
                texts = resolve(lab.node, literals) if lab.text is None else None
                if texts and all(t is not None for t in texts):
                    resolved += [Label(lab.axis, t, lab.code) for t in texts]
                    continue
                if lab.text is None and lab.param and where in defs:
                    fn = defs[where]
                    index = (
                        [a.arg for a in fn.args.args].index(lab.param)
                        if lab.param in [a.arg for a in fn.args.args]
                        else 99
                    )
                    passed = arguments_for(parsed, where, lab.param, index)
                    default = _default(fn, lab.param)
                    texts = [*passed, *([default] if default is not None else [])]
                    if texts and all(t is not None for t in texts):
                        resolved += [Label(lab.axis, t, lab.code) for t in texts]
                        continue
                resolved.append(lab)
            for problem in _unit_problems(resolved):
                key = (where, problem) if where != "cell" else (i, problem)
                if key in reported:
                    continue
                reported.add(key)
                at = i if where == "cell" else (where if where.startswith("plotting.") else i)
                suffix = (
                    ""
                    if where in ("cell",) or where.startswith("plotting.")
                    else (f" (in {where})")
                )
                out.append(Violation(name, at, problem + suffix))
        missing = [a for a in ("x", "y") if a not in axes]
        if missing and not off:
            out.append(Violation(name, i, f"a figure with no {' and no '.join(missing)} label"))
    return out


def _default(fn: ast.FunctionDef, param: str) -> str | None:
    args = fn.args.args
    defaults = dict(
        zip(
            [a.arg for a in args[len(args) - len(fn.args.defaults) :]],
            fn.args.defaults,
            strict=True,
        )
    )
    defaults.update(
        {a.arg: d for a, d in zip(fn.args.kwonlyargs, fn.args.kw_defaults, strict=True) if d}
    )
    node = defaults.get(param)
    return _text(node) if node is not None else None


# --- the words around a figure: captions, student notes, player labels -----------------
# A subscript or power written as ASCII (``K_v``, ``ω_n``, ``rho^(-1/4)``; a name of the code
# such as ``p8_slopes`` too) outside ``$...$`` math and ``code``: the handout prints it raw
# where the figure beside it typesets it.
ASCII_MATH = re.compile(r"(?<![\w\\])[^\W_]+'?_[^\W_]+|\w\^[(\w]")
MATH_OR_CODE = re.compile(r"\$[^$]*\$|`[^`]*`")


def ascii_math(nb: nbformat.NotebookNode) -> list[str]:
    """Each caption, student note and ``handout_slider`` label of ``nb`` that writes a
    subscript or a power as ASCII outside math and code: ``"caption: K_v of the sail"``."""
    texts: list[tuple[str, str]] = []
    for cell in nb.cells:
        meta = cell.get("metadata", {}).get("handout", {})
        for key in ("caption", "student_note"):
            if isinstance(meta.get(key), str):
                texts.append((key, meta[key]))
        tree = _python(cell.source) if cell.cell_type == "code" else None
        for node in ast.walk(tree) if tree else ():
            name = getattr(getattr(node, "func", None), "attr", None) or getattr(
                getattr(node, "func", None), "id", None
            )
            if isinstance(node, ast.Call) and name == "handout_slider":
                for kw in node.keywords:
                    if kw.arg == "label" and _text(kw.value) is not None:
                        texts.append(("slider label", _text(kw.value)))
    return [
        f"{kind}: {text}" for kind, text in texts if ASCII_MATH.search(MATH_OR_CODE.sub("", text))
    ]


def lint(paths: list[Path] | None = None) -> dict[str, list[Violation]]:
    """Violations per notebook (every notebook of the course by default)."""
    return {p.name: lint_notebook(read(p), p.name) for p in (paths or notebooks())}


def main(argv: list[str]) -> int:
    paths = [Path(a) for a in argv] or None
    found = lint(paths)
    for name, bad in found.items():
        print(f"{name}: {len(bad)} violations")
        for v in bad:
            print(f"  {v}")
    words = {p.name: ascii_math(read(p)) for p in (paths or notebooks())}
    for name, bad in words.items():
        for text in bad:
            print(f"{name}: ASCII math in {text}")
    return 1 if any(found.values()) or any(words.values()) else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
