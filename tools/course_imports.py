"""Which files of ``course_lib`` a program can import: the part of course_lib that an
execution's key covers (:mod:`tools.executed`), so that a change to a module a notebook
does not import keeps that notebook's execution (and the handout site's share of it).

The answer errs on the side of too much, never too little (a stale execution would hide a
failure). A module counts when the program, or a module that counts, names it in any way
Python could import it:

* an ``import`` or ``from ... import`` statement anywhere in the file (inside a function,
  under ``if TYPE_CHECKING``, relative or absolute); ``from pkg import name`` counts
  ``pkg.name`` as well, in case ``name`` is a submodule;
* an attribute chain ``course_lib.a.b`` in the code (the lazily importing package:
  ``course_lib.steering.f`` after a bare ``import course_lib``), or the text
  ``course_lib.a.b`` in a string (``verify_method``'s
  ``reference="course_lib.steering:nomoto"``); docstrings and comments do not count;
* a string constant equal to the name of a module of the same package (the package's
  lazy ``__getattr__`` table, ``{"verify": "answers"}``; in a notebook, of course_lib:
  ``getattr(course_lib, "steering")``);
* importing a submodule imports every package above it (their ``__init__.py``).

Where a program binds the package itself to another name (``import course_lib as cl``)
or a cell cannot be parsed, the whole of course_lib counts. Every execution checks the
answer: the course_lib modules its kernel actually loaded must all be in it
(:func:`tools.executed.run` asks the kernel, :func:`tools.executed.executed` refuses to
keep an execution whose key missed one).
"""

from __future__ import annotations

import ast
import functools
import re
from collections.abc import Iterable
from pathlib import Path

PACKAGE = "course_lib"
MENTION = re.compile(rf"\b{PACKAGE}((?:\.[A-Za-z_]\w*)*)")
EVERYTHING = "*"  # the result when the program's imports cannot be bounded


def module_file(root: Path, dotted: str) -> Path | None:
    """The file of module ``dotted`` under ``root`` (a module or a package), or None."""
    base = root.joinpath(*dotted.split("."))
    for f in (base.with_suffix(".py"), base / "__init__.py"):
        if f.is_file():
            return f
    return None


def _parse(source: str) -> ast.Module | None:
    try:
        return ast.parse(source)
    except SyntaxError:
        pass
    try:  # a notebook cell with IPython syntax (magics, shell escapes)
        from IPython.core.inputtransformer2 import TransformerManager

        return ast.parse(TransformerManager().transform_cell(source))
    except (SyntaxError, ImportError):
        return None


DOCUMENTED = (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)


def _dotted(node: ast.Attribute) -> str | None:
    """``course_lib.a.b`` for the attribute chain ``course_lib.a.b``, else None."""
    parts = [node.attr]
    value = node.value
    while isinstance(value, ast.Attribute):
        parts.append(value.attr)
        value = value.value
    if isinstance(value, ast.Name) and value.id == PACKAGE:
        return ".".join([PACKAGE, *reversed(parts)])
    return None


@functools.lru_cache(maxsize=4096)  # a key reads the same modules for every notebook
def names_in(source: str, package: str | None = None) -> frozenset[str]:
    """The dotted names under course_lib that ``source`` (a module of ``package``, or a
    notebook's code when None) could import, or ``{EVERYTHING}``."""
    tree = _parse(source)
    if tree is None:
        return frozenset({EVERYTHING})
    docstrings: set[int] = set()  # ast.walk visits a node before its body
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, DOCUMENTED):
            first = node.body[0] if node.body else None
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                docstrings.add(id(first.value))
        elif isinstance(node, ast.Attribute):
            dotted = _dotted(node)
            if dotted is not None:
                found.add(dotted)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            if id(node) in docstrings:
                continue  # prose (and doctests, which no kernel runs)
            found.update(PACKAGE + m.group(1) for m in MENTION.finditer(node.value))
            if node.value.isidentifier():  # getattr(course_lib, "steering"), a lazy table
                found.add(f"{package or PACKAGE}.{node.value}")
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == PACKAGE and alias.asname not in (None, PACKAGE):
                    return frozenset({EVERYTHING})  # the package under another name
                found.add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                if package is None:
                    continue  # a relative import in a notebook: not course_lib's
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1])
                module = f"{base}.{node.module}" if node.module else base
            else:
                module = node.module or ""
            found.add(module)
            found.update(f"{module}.{alias.name}" for alias in node.names)
    return frozenset(n for n in found if n == PACKAGE or n.startswith(PACKAGE + "."))


def _with_parents(dotted: str) -> list[str]:
    parts = dotted.split(".")
    return [".".join(parts[: i + 1]) for i in range(len(parts))]


def closure(root: Path, sources: Iterable[str]) -> list[Path] | None:
    """The files of course_lib (under ``root``) that programs ``sources`` can import,
    directly or through each other, sorted; None when that cannot be bounded (then every
    file of course_lib counts)."""
    todo: list[str] = []
    for source in sources:
        todo += names_in(source)
    seen: set[str] = set()
    files: set[Path] = set()
    while todo:
        name = todo.pop()
        if name == EVERYTHING:
            return None
        for dotted in _with_parents(name):
            if dotted in seen:
                continue
            seen.add(dotted)
            f = module_file(root, dotted)
            if f is None:
                continue  # an attribute (course_lib.verify), not a module
            files.add(f)
            package = dotted if f.name == "__init__.py" else dotted.rpartition(".")[0]
            todo += names_in(f.read_text(encoding="utf-8"), package)
    return sorted(files)
