"""Size and argument-check figures of ``course_lib`` (``make metrics``; run on demand).

Counted with :mod:`ast` and :mod:`tokenize` over every ``course_lib/*.py``:

* **body lines**: the source lines spanned by the statements of every function or
  method body (nested functions included, each line counted once per module), without
  the docstring. Decorators, signatures, blank lines and comment-only lines do not count.
* **check lines**: the body lines (same set, counted once) of

  - an ``if`` statement without ``else``/``elif`` whose body ends in ``raise`` of
    ``TypeError``, ``ValueError`` or ``ArgumentTypeError`` (type, value, shape and
    relational checks such as ``if wn_max <= wn_min: raise ValueError(...)``);
  - a statement whose value (an expression, an assignment, a ``return``) is a call to a
    name imported from ``course_lib._validate`` (or ``_checks``) or to an attribute of it
    (``positive("m", m)``, ``_validate.finite_array(...)``), i.e. a check written in the
    body rather than declared; the bare conversions ``as_array`` and ``as_state_space``
    (no check) do not count;
  - a statement calling a rule held by a module-level name (``RULE("x", x)``,
    ``FLOW["U"].check("U", U)``; ``.coerce`` is a conversion, not a check).

  ``_validate.py``, ``_rules.py`` and ``_checks.py`` themselves (the rule vocabulary and its
  building blocks, whose bodies are the checks) are listed but left out of the total. The
  ``@checked(...)`` declarations are decorator lines, not body lines; their count is
  shown in the ``decl`` column so that nothing moved there is hidden. Module-level rule
  tables (``_PLANT = dict(...)``) are neither. Semantic checks of a value (``if not
  stabilizable: raise ValueError``) count as checks, like the shape checks.
* **longest**: the longest single function body in lines (last line of the body minus the
  first line after the docstring, plus one), targets <= 80; **lines**: module length in
  lines, target <= 700.
* **object**: parameters annotated with a type expression that names ``object``;
  **ignores**: ``# type: ignore`` comments.
"""

from __future__ import annotations

import ast
import io
import sys
import tokenize
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "course_lib"
CHECK_ERRORS = {"TypeError", "ValueError", "ArgumentTypeError"}
EXCLUDED_FROM_TOTAL = {"_validate.py", "_rules.py", "_checks.py"}
CONVERSIONS = {"as_array", "as_state_space"}
VOCABULARY = ("_validate", "_rules", "_checks")


@dataclass
class ModuleFigures:
    name: str
    lines: int
    body: int
    checks: int
    decl: int
    longest: int
    longest_name: str
    objects: int
    ignores: int

    @property
    def share(self) -> float:
        return self.checks / self.body if self.body else 0.0


def _stmt_lines(stmt: ast.stmt, code_lines: set[int]) -> set[int]:
    end = stmt.end_lineno or stmt.lineno
    return {n for n in range(stmt.lineno, end + 1) if n in code_lines}


def _body_without_docstring(func: ast.FunctionDef | ast.AsyncFunctionDef) -> list[ast.stmt]:
    body = func.body
    if (
        body
        and isinstance(body[0], ast.Expr)
        and isinstance(body[0].value, ast.Constant)
        and isinstance(body[0].value.value, str)
    ):
        body = body[1:]
    return body


def _raises_check_error(stmt: ast.stmt) -> bool:
    if not isinstance(stmt, ast.Raise) or stmt.exc is None:
        return False
    exc = stmt.exc.func if isinstance(stmt.exc, ast.Call) else stmt.exc
    name = exc.attr if isinstance(exc, ast.Attribute) else getattr(exc, "id", "")
    return name in CHECK_ERRORS


def _validate_names(tree: ast.Module) -> tuple[set[str], set[str]]:
    """Names imported from ``_validate`` and names bound to the module itself."""
    funcs: set[str] = set()
    modules: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.module and node.module.endswith(VOCABULARY):
                funcs |= {a.asname or a.name for a in node.names}
            else:
                modules |= {a.asname or a.name for a in node.names if a.name in VOCABULARY}
        elif isinstance(node, ast.Import):
            modules |= {
                (a.asname or a.name).split(".")[-1]
                for a in node.names
                if a.name.endswith(VOCABULARY)
            }
    return funcs, modules


def _is_validate_call(node: ast.AST | None, funcs: set[str], modules: set[str]) -> bool:
    if not isinstance(node, ast.Call):
        return False
    f = node.func
    if isinstance(f, ast.Name):
        return f.id in funcs and f.id not in CONVERSIONS
    if isinstance(f, ast.Attribute) and f.attr in CONVERSIONS:
        return False
    return isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) and f.value.id in modules


def _root_name(expr: ast.AST) -> str:
    """The name at the root of ``a.b[c](d).e``: ``a``."""
    while isinstance(expr, ast.Attribute | ast.Subscript | ast.Call):
        expr = expr.func if isinstance(expr, ast.Call) else expr.value
    return expr.id if isinstance(expr, ast.Name) else ""


def _rule_tables(tree: ast.Module, funcs: set[str], modules: set[str]) -> set[str]:
    """Module-level names bound to a rule or to a table holding rules
    (``_RADIUS = v.Instance(...)``, ``FLOW = dict(U=v.Positive(), ...)``)."""
    names: set[str] = set()
    for stmt in tree.body:
        targets = stmt.targets if isinstance(stmt, ast.Assign) else []
        targets = [stmt.target] if isinstance(stmt, ast.AnnAssign) else targets
        value = getattr(stmt, "value", None)
        if value is None or not any(
            _is_validate_call(sub, funcs, modules) for sub in ast.walk(value)
        ):
            continue
        names |= {t.id for t in targets if isinstance(t, ast.Name)}
    return names


def _applies_rule(node: ast.AST | None, tables: set[str]) -> bool:
    """A call of a rule from a module-level table in a body (``RULE("x", x)``,
    ``FLOW["U"].check("U", U)``), but not its conversion (``.coerce``)."""
    if not isinstance(node, ast.Call) or not tables:
        return False
    f = node.func
    if isinstance(f, ast.Attribute) and f.attr in ("coerce", "dims", "bad_values"):
        return False
    return _root_name(f) in tables


def _is_check(stmt: ast.stmt, funcs: set[str], modules: set[str], tables: set[str]) -> bool:
    if isinstance(stmt, ast.If) and not stmt.orelse and stmt.body:
        return _raises_check_error(stmt.body[-1])
    value = getattr(stmt, "value", None)
    return isinstance(stmt, ast.Expr | ast.Assign | ast.AnnAssign | ast.Return) and (
        _is_validate_call(value, funcs, modules) or _applies_rule(value, tables)
    )


def _code_lines(source: str) -> tuple[set[int], int]:
    """Lines holding a token other than a comment or a newline; count of type ignores."""
    lines: set[int] = set()
    ignores = 0
    skip = {tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT}
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT and "type: ignore" in tok.string:
            ignores += 1
        if tok.type not in skip and tok.type != tokenize.ENDMARKER:
            lines.update(range(tok.start[0], tok.end[0] + 1))
    return lines, ignores


def _declaration_lines(
    node: ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef, code_lines: set[int]
) -> set[int]:
    """The lines of the ``@checked(...)`` decorators of a function or a class."""
    out: set[int] = set()
    for dec in node.decorator_list:
        call = dec.func if isinstance(dec, ast.Call) else dec
        if getattr(call, "id", getattr(call, "attr", "")) == "checked":
            out |= _stmt_lines(ast.Expr(dec, lineno=dec.lineno, end_lineno=dec.end_lineno),
                               code_lines)  # fmt: skip
    return out


def module_figures(path: Path) -> ModuleFigures:
    source = path.read_text()
    tree = ast.parse(source)
    code_lines, ignores = _code_lines(source)
    funcs, modules = _validate_names(tree)
    tables = _rule_tables(tree, funcs, modules)
    body: set[int] = set()
    checks: set[int] = set()
    decl: set[int] = set()
    longest, longest_name, objects = 0, "", 0
    for node in ast.walk(tree):
        if isinstance(node, ast.ClassDef):
            decl |= _declaration_lines(node, code_lines)
        if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        stmts = _body_without_docstring(node)
        decl |= _declaration_lines(node, code_lines)
        if stmts:
            span = (node.end_lineno or node.lineno) - stmts[0].lineno + 1
            if span > longest:
                longest, longest_name = span, node.name
        for stmt in stmts:
            body |= _stmt_lines(stmt, code_lines)
        for sub in ast.walk(ast.Module(body=stmts, type_ignores=[])):
            if isinstance(sub, ast.stmt) and _is_check(sub, funcs, modules, tables):
                checks |= _stmt_lines(sub, code_lines)
        args = node.args
        for arg in args.posonlyargs + args.args + args.kwonlyargs + [args.vararg, args.kwarg]:
            if arg is not None and arg.annotation is not None:
                names = {n.id for n in ast.walk(arg.annotation) if isinstance(n, ast.Name)}
                objects += "object" in names
    return ModuleFigures(
        path.name,
        len(source.splitlines()),
        len(body),
        len(checks & body),
        len(decl),
        longest,
        longest_name,
        objects,
        ignores,
    )


def collect(package: Path = PACKAGE) -> list[ModuleFigures]:
    return [module_figures(p) for p in sorted(package.glob("*.py"))]


def report(figures: list[ModuleFigures]) -> str:
    head = f"{'module':22} {'lines':>5} {'body':>5} {'checks':>6} {'share':>6} {'decl':>5} "
    head += f"{'longest':>7} {'(function)':24} {'object':>6} {'ignores':>7}"
    rows = [head]
    for m in figures:
        mark = " *" if m.name in EXCLUDED_FROM_TOTAL else ""
        rows.append(
            f"{m.name:22} {m.lines:5d} {m.body:5d} {m.checks:6d} {m.share:6.1%} {m.decl:5d} "
            f"{m.longest:7d} {m.longest_name:24} {m.objects:6d} {m.ignores:7d}{mark}"
        )
    counted = [m for m in figures if m.name not in EXCLUDED_FROM_TOTAL]
    body = sum(m.body for m in counted)
    checks = sum(m.checks for m in counted)
    top = max(figures, key=lambda m: m.longest)
    rows.append(
        f"{'total':22} {sum(m.lines for m in figures):5d} {body:5d} {checks:6d} "
        f"{checks / body:6.1%} {sum(m.decl for m in counted):5d} {top.longest:7d} "
        f"{top.longest_name:24} {sum(m.objects for m in figures):6d} "
        f"{sum(m.ignores for m in figures):7d}"
    )
    every_body = sum(m.body for m in figures)
    every_check = sum(m.checks for m in figures)
    rows.append(
        "* left out of the total (the rule vocabulary and its building blocks); with them: "
        f"{every_check} check lines of {every_body} body lines = {every_check / every_body:.1%}"
    )
    rows.append(
        f"targets: checks < 12 % of body lines, longest body <= 80, module <= 700 lines; "
        f"longest module: {max(m.lines for m in figures)}"
    )
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    package = Path(args[0]) if args else PACKAGE
    print(report(collect(package)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
