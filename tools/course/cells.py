"""Our exercise markers, parsed once for every tool (student edition, nbgrader course).

A code cell of an instructor notebook (see CONTRIBUTING.md, "Exercise conventions"):

* ``### BEGIN SOLUTION`` ... ``### END SOLUTION``: a region, the student's part;
* ``name = ...  # shape, unit`` lines before a region: stub declarations;
* top-level ``course_lib.verify(...)`` statements after the last region of the cell:
  graded answers, each followed by an optional ``### BEGIN HIDDEN TESTS`` ...
  ``### END HIDDEN TESTS`` block (the second way, hidden from students);
* ``course_lib.answers.verify_method(...)`` statements inside such a hidden block:
  graded *method tests*, the student's function called at grading time on inputs the
  student never sees (CONTRIBUTING.md, "Exercise conventions").

:func:`exercise` splits such a cell into the answer part (everything before the first
graded verify) and its graded verifies; :func:`strip_markers` makes the student text.
"""

from __future__ import annotations

import ast
import re
import symtable
from dataclasses import dataclass, field

BEGIN_SOLUTION = "### BEGIN SOLUTION"
END_SOLUTION = "### END SOLUTION"
BEGIN_HIDDEN = "### BEGIN HIDDEN TESTS"
END_HIDDEN = "### END HIDDEN TESTS"
#: nbgrader's default Python stub (ClearSolutions.code_stub), used by the student edition too
STUB = "# YOUR CODE HERE\nraise NotImplementedError()"
SOLUTION_TAG = "solution"
VERIFY = re.compile(r"\bverify\(")
TOLERANCES = ("rtol", "atol")
_HIDDEN_AFTER = "a hidden block must follow a graded verify"


class ConventionError(ValueError):
    """A cell breaks the exercise conventions (the message names the cell and the rule)."""


@dataclass
class Graded:
    """One graded answer: a top-level ``verify`` statement and its hidden block, or a
    method test (``verify_method`` in a hidden block)."""

    statement: str  # the verify statement's text (one or more lines)
    problem: str
    name: str
    hidden: str = ""  # the hidden block's code, markers removed ("" if none)
    kind: str = "value"  # "value" (verify) or "method" (verify_method)
    value: str = ""  # the source of the graded value (verify's third argument)
    method: dict = field(default_factory=dict)  # function, cases, reference, rtol, atol


@dataclass
class Exercise:
    """A code cell with at least one region."""

    answer: str  # stubs, regions and given code up to the first graded verify
    graded: list[Graded] = field(default_factory=list)
    stubs: list[str] = field(default_factory=list)  # names declared by `name = ...` lines


def _marker(line: str) -> str | None:
    s = line.strip()
    for m in (BEGIN_SOLUTION, END_SOLUTION, BEGIN_HIDDEN, END_HIDDEN):
        if s.startswith(m):
            return m
    return None


def python_text(source: str) -> str:
    """The cell as plain Python: IPython magics and shell lines become comments."""
    out = []
    for line in source.splitlines():
        s = line.lstrip()
        out.append(line[: len(line) - len(s)] + "#" + s if s[:1] in ("%", "!") else line)
    return "\n".join(out)


def is_verify_call(node: ast.stmt) -> bool:
    """``verify(...)`` or ``course_lib.verify(...)`` as a statement of its own."""
    if not isinstance(node, ast.Expr) or not isinstance(node.value, ast.Call):
        return False
    f = node.value.func
    return (isinstance(f, ast.Name) and f.id == "verify") or (
        isinstance(f, ast.Attribute)
        and f.attr == "verify"
        and isinstance(f.value, ast.Name)
        and f.value.id == "course_lib"
    )


def verify_labels(node: ast.stmt, where: str) -> tuple[str, str]:
    """The literal (problem, name) of a verify statement."""
    call = node.value  # type: ignore[attr-defined]
    args = list(call.args[:2])
    kw = {k.arg: k.value for k in call.keywords}
    for label in ("problem", "name")[len(args) :]:
        if label in kw:
            args.append(kw[label])
    try:
        problem, name = (ast.literal_eval(a) for a in args)
    except (ValueError, TypeError, SyntaxError) as exc:
        raise ConventionError(f"{where}: verify needs literal problem and name strings") from exc
    if not isinstance(problem, str) or not isinstance(name, str):
        raise ConventionError(f"{where}: verify needs literal problem and name strings")
    value = call.args[2] if len(call.args) > 2 else kw.get("value")
    if _makes_a_bool(value):
        raise ConventionError(
            f"{where}: verify [{problem}] {name} must hand in the answer itself, not "
            f"{ast.unparse(value)}: an unset answer (...) would become a valid bool"
        )
    return problem, name


def _makes_a_bool(node: ast.expr | None) -> bool:
    """``bool(x)``, ``not x`` or ``x == c`` (``!=``, ``is``, ``is not``) of a bare answer ``x``:
    each turns an unset ``x = ...`` into a bool (``bool(...)`` is True), so a blank
    submission would match a key. An expression that fails on ``...`` (``x < 0``,
    ``bool(np.all(x))``) is fine: the unset answer raises and scores nothing."""
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "bool":
        return len(node.args) == 1 and _bare(node.args[0])
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
        return _bare(node.operand)
    if isinstance(node, ast.Compare):
        equality = all(isinstance(op, ast.Eq | ast.NotEq | ast.Is | ast.IsNot) for op in node.ops)
        return equality and any(_bare(x) for x in (node.left, *node.comparators))
    return False


def _bare(node: ast.expr) -> bool:
    """A name, attribute or item: what may hold a student's unset answer (``...``)."""
    return isinstance(node, ast.Name | ast.Attribute | ast.Subscript)


def check_markers(source: str, where: str) -> None:
    """Raise ConventionError unless the markers pair up, unnested."""
    open_: str | None = None
    pairs = {BEGIN_SOLUTION: END_SOLUTION, BEGIN_HIDDEN: END_HIDDEN}
    for n, line in enumerate(source.splitlines(), 1):
        m = _marker(line)
        if m is None:
            continue
        if m in pairs:
            if open_:
                raise ConventionError(f"{where} line {n}: {m} inside {open_} (nested)")
            open_ = m
        else:
            if open_ is None or pairs[open_] != m:
                raise ConventionError(f"{where} line {n}: {m} without its BEGIN")
            open_ = None
    if open_:
        raise ConventionError(f"{where}: {open_} without its END")


def has_region(source: str) -> bool:
    return any(_marker(line) == BEGIN_SOLUTION for line in source.splitlines())


def is_method_call(node: ast.stmt) -> bool:
    """``course_lib.answers.verify_method(...)`` (or ``verify_method(...)``) as a statement."""
    if not isinstance(node, ast.Expr) or not isinstance(node.value, ast.Call):
        return False
    f = node.value.func
    if isinstance(f, ast.Name):
        return f.id == "verify_method"
    return isinstance(f, ast.Attribute) and f.attr == "verify_method"


def method_test(node: ast.stmt, where: str) -> dict:
    """The literal parts of a ``verify_method(problem, name, function, cases=...,
    reference="module:function", rtol=..., atol=...)`` statement."""
    call = node.value  # type: ignore[attr-defined]
    names = ("problem", "name", "function", "cases", "reference")
    args = dict(zip(names, call.args, strict=False))
    args.update({k.arg: k.value for k in call.keywords if k.arg})
    missing = [n for n in names if n not in args]
    if missing:
        raise ConventionError(f"{where}: verify_method needs {', '.join(missing)}")
    if not isinstance(args["function"], ast.Name):
        raise ConventionError(f"{where}: verify_method's function must be a name")
    out = {"function": args["function"].id}
    for label in ("problem", "name", "cases", "reference", "rtol", "atol"):
        if label not in args:
            continue
        try:
            out[label] = ast.literal_eval(args[label])
        except (ValueError, TypeError, SyntaxError) as exc:
            raise ConventionError(f"{where}: verify_method's {label} must be a literal") from exc
    if not isinstance(out["cases"], list | tuple) or not out["cases"]:
        raise ConventionError(f"{where}: verify_method's cases must be a non-empty list")
    if not isinstance(out["reference"], str) or ":" not in out["reference"]:
        raise ConventionError(f"{where}: verify_method's reference must be 'module:function'")
    return out


def exercise(source: str, where: str = "cell") -> Exercise | None:
    """Split a code cell with regions into its answer part and graded statements.

    Returns None for a cell without a region. Raises ConventionError where the
    conventions are broken (a hidden block not right after a graded verify unless it
    holds method tests, other code after the first graded statement, labels or method
    arguments that are not literals).
    """
    check_markers(source, where)
    if not has_region(source):
        if any(_marker(line) == BEGIN_HIDDEN for line in source.splitlines()):
            raise ConventionError(f"{where}: a hidden block in a cell without a region")
        return None
    lines = source.splitlines()
    last_end = max(i for i, line in enumerate(lines) if _marker(line) == END_SOLUTION)
    try:
        tree = ast.parse(python_text(source))
    except SyntaxError as exc:
        raise ConventionError(f"{where}: not valid Python ({exc.msg}, line {exc.lineno})") from exc
    hidden_ranges = [r for r in _hidden_ranges(lines) if r[0] > last_end]
    early = [lo for lo, _ in _hidden_ranges(lines) if lo < last_end]
    if early:
        raise ConventionError(
            f"{where} line {early[0] + 1}: a hidden block must follow a graded verify"
        )
    top = [s for s in tree.body if s.lineno - 1 > last_end]
    stubs = _stub_names(tree, lines)
    methods = [s for s in top if is_method_call(s) and _in(s, hidden_ranges)]
    starts = [s.lineno - 1 for s in top if is_verify_call(s) and not _in(s, hidden_ranges)]
    starts += [_in(s, hidden_ranges)[0] for s in methods]  # type: ignore[index]
    if not starts:
        if _hidden_ranges(lines):
            raise ConventionError(f"{where}: a hidden block without a graded verify before it")
        return Exercise(answer=source.rstrip(), stubs=stubs)
    first = min(starts)
    answer = "\n".join(lines[:first]).rstrip()
    graded: list[Graded] = []
    ends: list[tuple[int, Graded]] = []  # last line index of each graded verify
    for stmt in top:
        if stmt.lineno - 1 < first:
            continue
        span = _in(stmt, hidden_ranges)
        at = f"{where} line {stmt.lineno}"
        if span is not None:
            if is_method_call(stmt):
                m = method_test(stmt, at)
                text = "\n".join(lines[stmt.lineno - 1 : stmt.end_lineno or stmt.lineno])
                graded.append(Graded(text, m["problem"], m["name"], kind="method", method=m))
            continue
        if not is_verify_call(stmt):
            raise ConventionError(
                f"{at}: only graded verify statements (each with its "
                "hidden block) may follow the first graded verify of a cell"
            )
        problem, name = verify_labels(stmt, at)
        end = stmt.end_lineno or stmt.lineno
        value = _value_source(source, stmt)
        g = Graded("\n".join(lines[stmt.lineno - 1 : end]), problem, name, value=value)
        graded.append(g)
        ends.append((end - 1, g))
    # each hidden block belongs to the graded verify just before it (a block of method
    # tests only may stand alone)
    for lo, hi in hidden_ranges:
        owners = [g for e, g in ends if e < lo]
        body = [s for s in top if _in(s, [(lo, hi)])]
        if not owners:
            if body and all(is_method_call(s) for s in body):
                continue
            raise ConventionError(
                f"{where} line {lo + 1}: a hidden block must follow a graded verify"
            )
        g = owners[-1]
        if g.hidden:
            raise ConventionError(f"{where} line {lo + 1}: two hidden blocks after one verify")
        g.hidden = "\n".join(lines[lo + 1 : hi])
    graded.sort(key=lambda g: source.find(g.statement))
    return Exercise(answer=answer, graded=graded, stubs=stubs)


def _value_source(source: str, stmt: ast.stmt) -> str:
    """The source of a verify statement's value argument (its third)."""
    call = stmt.value  # type: ignore[attr-defined]
    node = (
        call.args[2]
        if len(call.args) > 2
        else next((k.value for k in call.keywords if k.arg == "value"), None)
    )
    if node is None:
        raise ConventionError(f"line {stmt.lineno}: verify needs the value to grade")
    return ast.get_source_segment(python_text(source), node) or ""


def to_check(source: str) -> str:
    """Every ``verify(...)`` call as the student's ``check(...)``: the same problem, name
    and value, without ``rtol``/``atol`` (the key's rule decides, never the caller)."""
    text = python_text(source)
    try:
        tree = ast.parse(text)
    except SyntaxError:
        return VERIFY.sub("check(", source)
    calls = [
        n
        for n in ast.walk(tree)
        if isinstance(n, ast.Call)
        and (
            (isinstance(n.func, ast.Name) and n.func.id == "verify")
            or (isinstance(n.func, ast.Attribute) and n.func.attr == "verify")
        )
    ]
    if not calls:
        return source
    offsets = _line_offsets(source)
    edits = []
    for n in calls:
        if not any(k.arg in TOLERANCES for k in n.keywords):
            lo = _index(source, offsets, n.func.end_lineno, n.func.end_col_offset)  # type: ignore[arg-type]
            edits.append((lo - len("verify"), lo, "check"))
            continue
        func = ast.get_source_segment(text, n.func) or "verify"
        parts = [ast.get_source_segment(text, a) or "" for a in n.args]
        parts += [
            f"{k.arg}={ast.get_source_segment(text, k.value)}"
            for k in n.keywords
            if k.arg not in TOLERANCES
        ]
        lo = _index(source, offsets, n.lineno, n.col_offset)
        hi = _index(source, offsets, n.end_lineno, n.end_col_offset)  # type: ignore[arg-type]
        new = func[: -len("verify")] + "check(" + ", ".join(parts) + ")"
        edits.append((lo, hi, new))
    out = source
    for lo, hi, new in sorted(edits, reverse=True):
        out = out[:lo] + new + out[hi:]
    return out


def _line_offsets(source: str) -> list[int]:
    offs, total = [0], 0
    for line in source.splitlines(keepends=True):
        total += len(line)
        offs.append(total)
    return offs


def _index(source: str, offsets: list[int], lineno: int, col: int) -> int:
    """Character index of an ast (line, UTF-8 byte column) position."""
    start = offsets[lineno - 1]
    line = source[start : offsets[lineno] if lineno < len(offsets) else len(source)]
    return start + len(line.encode()[:col].decode(errors="ignore"))


def _hidden_ranges(lines: list[str]) -> list[tuple[int, int]]:
    out, lo = [], None
    for i, line in enumerate(lines):
        m = _marker(line)
        if m == BEGIN_HIDDEN:
            lo = i
        elif m == END_HIDDEN and lo is not None:
            out.append((lo, i))
            lo = None
    return out


def _in(stmt: ast.stmt, ranges: list[tuple[int, int]]) -> tuple[int, int] | None:
    for lo, hi in ranges:
        if lo < stmt.lineno - 1 < hi:
            return lo, hi
    return None


def _stub_names(tree: ast.Module, lines: list[str]) -> list[str]:
    """Names of top-level ``name = ...`` (or ``a, b = ..., ...``) lines outside regions."""
    inside = _region_lines(lines)
    names: list[str] = []
    for s in tree.body:
        if not isinstance(s, ast.Assign) or s.lineno - 1 in inside:
            continue
        values = s.value.elts if isinstance(s.value, ast.Tuple) else [s.value]
        if not all(isinstance(v, ast.Constant) and v.value is Ellipsis for v in values):
            continue
        for t in s.targets:
            for n in t.elts if isinstance(t, ast.Tuple) else [t]:
                if isinstance(n, ast.Name):
                    names.append(n.id)
    return names


def _region_lines(lines: list[str]) -> set[int]:
    inside, out = False, set()
    for i, line in enumerate(lines):
        m = _marker(line)
        if m == BEGIN_SOLUTION:
            inside = True
        elif m == END_SOLUTION:
            inside = False
        elif inside:
            out.add(i)
    return out


def strip_markers(source: str, where: str = "cell", stub: str = STUB) -> tuple[str, bool]:
    """Student text of a code cell: regions become ``stub`` (indented like the marker),
    hidden blocks vanish, ``verify(`` becomes ``check(``. Returns (text, had_region)."""
    check_markers(source, where)
    out: list[str] = []
    mode = None
    had = False
    for line in source.splitlines():
        m = _marker(line)
        if m == BEGIN_SOLUTION:
            had, mode = True, m
            indent = line[: len(line) - len(line.lstrip())]
            out.extend(indent + s for s in stub.splitlines())
        elif m == BEGIN_HIDDEN:
            mode = m
        elif m in (END_SOLUTION, END_HIDDEN):
            mode = None
        elif mode is None:
            out.append(line)
    return to_check("\n".join(out)), had


def regions(source: str) -> list[str]:
    """The code inside each region of a cell, in order (marker indentation removed)."""
    out: list[list[str]] = []
    inside = False
    for line in source.splitlines():
        m = _marker(line)
        if m == BEGIN_SOLUTION:
            inside = True
            out.append([])
        elif m == END_SOLUTION:
            inside = False
        elif inside:
            out[-1].append(line)
    return ["\n".join(r) for r in out]


def names_read_and_bound(source: str) -> tuple[set[str], set[str]]:
    """(global names the cell reads, names it binds at module level), from symtable.

    Imports, function and class definitions, loop targets, ``with``/``except`` names
    and assignments bind; names local to functions, lambdas and comprehensions do not
    leak out.
    """
    table = symtable.symtable(python_text(source) + "\n", "<cell>", "exec")
    bound = {s.get_name() for s in table.get_symbols() if s.is_assigned() or s.is_imported()}
    read: set[str] = set()

    def walk(t: symtable.SymbolTable, top: bool) -> None:
        for s in t.get_symbols():
            if not s.is_referenced():
                continue
            if top and not (s.is_assigned() or s.is_imported()):
                read.add(s.get_name())
            elif not top and s.is_global() and not s.is_assigned():
                read.add(s.get_name())
        for child in t.get_children():
            walk(child, False)

    walk(table, True)
    return read, bound
