"""Scores computed in the grader's own process, from handed-in data only.

The kernel that runs a student's code is not trusted: at grading time the hidden part
of each test cell only hands values in (:mod:`course_lib.handin`, one display output
of type ``HAND_IN_MIME`` holding one line of JSON). :class:`TrustedGrades` replaces
nbgrader's ``SaveAutoGrades`` in ``Autograde.autograde_preprocessors``: for every test
cell it reads only those outputs (bounded size and depth, strict JSON, only the
``(problem, name)`` pairs that this cell grades according to the course's own key,
each handed in exactly once), compares them with the instructor's plain key by the
entry's acceptance rule (:func:`course_lib.answers.accepts`, the very function of the
students' ``check``), writes the score into the gradebook and replaces the cell's
outputs by the outcome (so the feedback shows it, not what the kernel printed). It
never unpickles, imports or calls anything of the student's.

The course's key, ``COURSE_DIR/grading/trusted_key.json`` (mode 0600, outside the
sandbox), is written by :func:`install_key` at release, from the plain key, the
student key (whose rules it must reproduce exactly, else the student key is stale) and
the source notebooks' test cells; the references and hidden cases of method tests (a
student's function on hidden inputs, :func:`course_lib.handin.hand_in_later`, called
by the grader's last step after the notebook's last cell,
:meth:`course_lib.grader.outputs.CappedExecute.run_later`) are read from
``COURSE_DIR/grading/references.json`` (:mod:`course_lib.grader.references`: the
kernel never sees them) and computed there, by the trusted library. :func:`configure`
sets nbgrader's preprocessors.
"""

from __future__ import annotations

import ast
import importlib
import json
import os
import re
import tomllib
from pathlib import Path
from typing import Any

import nbformat
from nbgrader import utils
from nbgrader.preprocessors import SaveAutoGrades
from traitlets import Unicode

from .. import answers
from ..handin import HAND_IN_MIME, to_plain
from ..handin_reading import (
    MAX_HAND_IN_CHARS,
    MAX_JSON_DEPTH,
    Refused,
    Unreadable,
    compare,
    value_of,
)
from ..variants import given_lines  # the variant cell's and the note's lines
from . import references, repair

KEY_FOLDER = "grading"
KEY_NAME = "trusted_key.json"
FORMAT = "course_lib trusted key 1"
#: ``COURSE_DIR/grading/variants/<assignment>/<student>.json``: a student's variant key
VARIANTS = "variants"
VARIANT_FORMAT = "course_lib variant key 1"
MAX_DEPTH = MAX_JSON_DEPTH
MAX_ELEMENTS = 200_000
#: modules whose functions a method test may name as its reference
REFERENCE_MODULES = ("course_lib", "numpy", "scipy", "control", "math")
HAND_IN_CALLS = {"_hand_in": "value", "_hand_in_results": "method", "_hand_in_later": "method"}
#: the reason of a hidden case whose function called the test's reference
REFERENCE_CALLED = (
    "your function called the course_lib function that this test checks it against: "
    "write the method yourself"
)


class StaleKey(RuntimeError):
    """The student key does not encode the plain key's rules: run ``make key``."""


def key_path(course_root: str | os.PathLike) -> Path:
    return Path(course_root) / KEY_FOLDER / KEY_NAME


# ---------------------------------------------------------------- the course's key


def _reference(spec: str):
    """The function ``module:name`` of a method test's reference (trusted modules only)."""
    module, _, attr = spec.partition(":")
    if not attr or module.split(".")[0] not in REFERENCE_MODULES:
        raise ValueError(f"a method test's reference must be module:function in {spec!r}")
    obj: Any = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


def _call(function, case):
    return function(**case) if isinstance(case, dict) else function(*case)


def _literal(node: ast.AST, where: str) -> Any:
    try:
        return ast.literal_eval(node)
    except (ValueError, SyntaxError, TypeError) as exc:
        raise ValueError(f"{where}: the hand-in needs literal arguments") from exc


def hand_ins(source: str, where: str = "test cell") -> list[dict[str, Any]]:
    """The hand-in calls of a generated test cell: ``{"kind", "problem", "name"}`` and,
    for a method test, its ``cases`` (and, in the instructor's form before
    :func:`course_lib.grader.references.write_references`, ``reference``, ``rtol``,
    ``atol``)."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)):
            continue
        kind = HAND_IN_CALLS.get(node.func.id)
        if kind is None:
            continue
        item = {
            "kind": kind,
            "problem": _literal(node.args[0], where),
            "name": _literal(node.args[1], where),
        }
        if kind == "method":
            # a _hand_in_later call is run by the grader's last step (outputs.CappedExecute)
            item["later"] = node.func.id == references.LATER
            if len(node.args) > 3:  # (the cases of a later call: in the side file)
                item["cases"] = _literal(node.args[3], where)
            # in a course's source, references.write_references has moved these out
            item.update({k.arg: _literal(k.value, where) for k in node.keywords if k.arg})
        out.append(item)
    return out


def _entry_rules(plain: dict, student: dict) -> dict[str, dict[str, Any]]:
    """{problem: {name: {value, floor, rtol}}}; raises StaleKey unless the student key
    encodes exactly these values with these rules."""
    out: dict[str, dict[str, Any]] = {}
    for problem, table in plain.items():
        for name, raw in table.items():
            value = answers._decode(raw)
            hashed = student.get(problem, {}).get(name)
            if hashed is None:
                raise StaleKey(f"the student key has no entry [{problem}] {name}: run make key")
            floor = float(hashed.get("floor", 0.0))
            rtol = float(hashed.get("rtol", answers.DEFAULT_RTOL))
            if answers.quantised_hashes(problem, name, value, floor, rtol) != hashed:
                raise StaleKey(f"the student key's [{problem}] {name} is stale: run make key")
            out.setdefault(problem, {})[name] = {
                "value": to_plain(value),
                "floor": floor,
                "rtol": rtol,
            }
    return out


def _judging(refs: dict, assignment: str, gid: str, item: dict[str, Any]) -> dict[str, Any]:
    """The reference and rule of a method test, from the side file (never the cell);
    for a later call (:data:`references.LATER`) its cases too, as the literal's text
    (``cases_source``, which the grader's last step sends) and its values."""
    for r in refs.get(assignment, {}).get(gid, []):
        if (r["problem"], r["name"]) == (item["problem"], item["name"]):
            out = {"reference": r["reference"], "rtol": float(r["rtol"]), "atol": float(r["atol"])}
            if item.get("later"):
                if "cases" not in r:
                    raise ValueError(f"{assignment} {gid}: no hidden cases for {item['name']}")
                out["cases_source"] = str(r["cases"])
                out["cases"] = ast.literal_eval(out["cases_source"])
                out["guard"] = list(references._guard(r["reference"]))
            return out
    raise ValueError(f"{assignment} {gid}: no reference for [{item['problem']}] {item['name']}")


def _tests(course_root: Path) -> dict[str, dict[str, list[dict[str, Any]]]]:
    """{assignment: {test cell id: [items]}} from the course's source notebooks and the
    method tests' references (:mod:`course_lib.grader.references`)."""
    refs = references.read_references(course_root)
    out: dict[str, dict[str, list[dict[str, Any]]]] = {}
    for path in sorted((course_root / "source").glob("*/*.ipynb")):
        nb = nbformat.read(path, as_version=4)
        for cell in nb.cells:
            meta = cell.get("metadata", {}).get("nbgrader", {})
            if cell.cell_type != "code" or not meta.get("grade") or meta.get("solution"):
                continue
            items = hand_ins(cell.source, f"{path.name} {meta['grade_id']}")
            for item in items:
                if item["kind"] == "method":
                    if set(item) & set(references.JUDGING) or (item["later"] and "cases" in item):
                        # the kernel would see them
                        raise ValueError(f"{path.name} {meta['grade_id']}: run write_references")
                    item.update(_judging(refs, path.parent.name, meta["grade_id"], item))
                    function = _reference(item["reference"])
                    item["expected"] = [to_plain(_call(function, c)) for c in item["cases"]]
                    # as plain data too: a case may hold a complex number (03's poles),
                    # which json cannot write (the cases are read from the cell, not here)
                    item["cases"] = [to_plain(c) for c in item["cases"]]
            out.setdefault(path.parent.name, {})[meta["grade_id"]] = items
    return out


def install_key(
    course_root: str | os.PathLike,
    plain_path: str | os.PathLike | None = None,
    student_path: str | os.PathLike | None = None,
) -> Path:
    """Write the course's trusted key (``COURSE_DIR/grading/trusted_key.json``).

    Call it after the source notebooks are written (``make release``, ``python -m
    tools.hub course``): it first moves the method tests' references and rules out of
    them (:func:`course_lib.grader.references.write_references`). ``plain_path``
    and ``student_path`` default to :func:`course_lib.answers.answers_path` and
    :func:`course_lib.answers.student_key_path`.

    Raises
    ------
    StaleKey
        If the student key does not encode the plain key (``make key`` was not run).
    """
    root = Path(course_root)
    references.write_references(root)  # a no-op after the release's own call
    plain_file = Path(plain_path) if plain_path else answers.answers_path()
    student_file = Path(student_path) if student_path else answers.student_key_path()
    plain = tomllib.loads(plain_file.read_text(encoding="utf-8"))
    student = json.loads(student_file.read_text(encoding="utf-8")).get("entries", {})
    key = {"format": FORMAT, "entries": _entry_rules(plain, student), "tests": _tests(root)}
    target = key_path(root)
    target.parent.mkdir(mode=0o700, exist_ok=True)
    target.parent.chmod(0o700)
    tmp = target.with_suffix(".tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        json.dump(key, fh, sort_keys=True)
    tmp.replace(target)
    return target


# ---------------------------------------------------------------- per-student variants


def variant_key_path(course_root: str | os.PathLike, assignment: str, student: str) -> Path:
    """``COURSE_DIR/grading/variants/<assignment>/<student>.json`` (instructor only)."""
    return Path(course_root) / KEY_FOLDER / VARIANTS / assignment / f"{student}.json"


def has_variants(course_root: str | os.PathLike, assignment: str) -> bool:
    """Whether the release wrote per-student variants of ``assignment``."""
    return (Path(course_root) / KEY_FOLDER / VARIANTS / assignment).is_dir()


def variant_entries(variant_key: dict[str, Any], check_key: dict[str, Any]) -> dict[str, Any]:
    """The trusted key's entries (``{problem: {name: {value, floor, rtol}}}``) of a
    variant's plain key, checked against its student key (raises StaleKey if they
    disagree): the rules of ``check()`` and of the grade are one."""
    return _entry_rules(variant_key, check_key)


def write_variant_key(course_root: str | os.PathLike, record: dict[str, Any]) -> Path:
    """Write one student's variant key (mode 0600, atomic; ``record`` holds
    ``assignment, student, attempt, data, check_key, entries``); returns its path."""
    target = variant_key_path(course_root, record["assignment"], record["student"])
    for folder in (target.parent.parent.parent, target.parent.parent, target.parent):
        folder.mkdir(mode=0o700, exist_ok=True)
        folder.chmod(0o700)
    tmp = target.with_suffix(".tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        json.dump({"format": VARIANT_FORMAT, **record}, fh, sort_keys=True, indent=1)
    tmp.replace(target)
    return target


def read_variant_key(course_root: str | os.PathLike, assignment: str, student: str):
    """The student's variant key (a dict), or None when the release wrote none for them."""
    path = variant_key_path(course_root, assignment, student)
    if not path.is_file():
        return None
    record = json.loads(path.read_text(encoding="utf-8"))
    if record.get("format") != VARIANT_FORMAT or record.get("student") != student:
        raise ValueError(f"{path} is not {student!r}'s {VARIANT_FORMAT!r} file")
    return record


def student_key(key: dict[str, Any], course_root, assignment: str, student: str):
    """(the key to grade ``student`` by, the variant's record or None, a note or '').

    With a variant key for them, its entries replace the course key's (the
    variant-independent entries and the method tests are the course's); an assignment
    with variants but none for this student is graded on variant 0, with a note."""
    if not has_variants(course_root, assignment):
        return key, None, ""
    record = read_variant_key(course_root, assignment, student)
    if record is None:
        note = (
            f"no variant of {assignment} for {student} (not on the roster when the variants "
            "were released): graded on variant 0, the printed problem"
        )
        return key, None, note
    entries = {p: dict(t) for p, t in key.get("entries", {}).items()}
    for problem, table in record["entries"].items():
        entries.setdefault(problem, {}).update(table)
    note = f"graded on the variant of {student} (attempt {record['attempt']}): " + "; ".join(
        given_lines(record["data"])
    )
    return {**key, "entries": entries}, record, note


def variant_cell(student: str, assignment: str, record, note: str):
    """The first cell of an autograded notebook (the Formgrader and the feedback show
    it): whose variant was graded, and its given data."""
    from .feedback import _escape

    if record is None:
        text = f"**Variant of {_escape(student)}: none.** {_escape(note)}."
    else:
        rows = "\n".join(f"- {_escape(line)}" for line in given_lines(record["data"]))
        text = (
            f"**Variant of {_escape(student)}: attempt {int(record['attempt'])}** of "
            f"{_escape(assignment)}, graded against this variant's key. Given data:\n\n{rows}"
        )
    meta = {"course_lib": {"variant": {"student": student, "attempt": record and record["attempt"],
                                        "data": record and record["data"]}}}  # fmt: skip
    return nbformat.v4.new_markdown_cell(text, metadata=meta)


def staged_variant(course_root: str | os.PathLike, assignment: str, student: str, folder: Path):
    """Write the student's variant file (given data and hashed key, no plain key) into
    ``folder`` for the grading kernel; its path, or None (no variant: variant 0)."""
    from ..variants import Variant, write_variant_file

    record = read_variant_key(course_root, assignment, student)
    if record is None:
        return None
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    variant = Variant(
        assignment, student, int(record["attempt"]), record["data"], {}, record["check_key"]
    )
    return write_variant_file(folder / f"{assignment}.variant.json", variant)


def configure(c, course_root: str | os.PathLike) -> None:
    """nbgrader settings of a course graded here: :class:`TrustedGrades` in place of
    ``SaveAutoGrades``, and :class:`course_lib.grader.outputs.CappedExecute` (outputs
    bounded as they arrive) in place of ``Execute`` (the rest of nbgrader 0.9.6's
    autograde chain unchanged, with :class:`course_lib.grader.inert.InertMarkdown`);
    every page rendered from a submission (Formgrader, feedback) sanitised
    (``HTMLExporter.sanitize_html``)."""
    from nbconvert.preprocessors import ClearMetadataPreprocessor
    from nbgrader.preprocessors import (
        AssignLatePenalties,
        CheckCellMetadata,
        IgnorePattern,
        LimitOutput,
    )

    from .inert import InertMarkdown  # Markdown cells rendered and sanitised
    from .outputs import CappedExecute  # nbgrader's Execute, its outputs bounded

    c.Autograde.autograde_preprocessors = [
        CappedExecute,
        IgnorePattern,
        ClearMetadataPreprocessor,
        LimitOutput,
        InertMarkdown,
        TrustedGrades,
        AssignLatePenalties,
        CheckCellMetadata,
    ]
    c.TrustedGrades.key_file = str(key_path(course_root))
    c.CappedExecute.key_file = str(key_path(course_root))  # its last step's hidden cases
    # A student's HTML, Markdown, JavaScript or SVG output, or a raw cell, would run as
    # script in the instructor's Formgrader page (nbgrader renders the autograded
    # notebook with this HTMLExporter config, on the server's own origin) and in the
    # feedback page: both show it as escaped text, JavaScript not at all. (Markdown
    # cells, which nbgrader's templates do not sanitise: InertMarkdown, above.)
    c.HTMLExporter.sanitize_html = True


# ---------------------------------------------------------------- reading hand-ins


def _no_constant(name: str):
    raise Refused(f"{name} is not strict JSON")


def _depth_and_size(obj: Any) -> None:
    stack, count = [(obj, 0)], 0
    while stack:
        x, d = stack.pop()
        count += 1
        if d > MAX_DEPTH or count > MAX_ELEMENTS:
            raise Refused("the handed-in value is nested too deeply or too large")
        if isinstance(x, dict):
            stack.extend((v, d + 1) for v in x.values())
            stack.extend((k, d + 1) for k in x)
        elif isinstance(x, list):
            stack.extend((v, d + 1) for v in x)
        elif isinstance(x, str) and not _encodes(x):  # "\ud800": valid JSON, no text
            raise Refused("the hand-in holds text that is not Unicode (a lone surrogate)")


def _encodes(text: str) -> bool:
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def parse_hand_in(text: Any) -> dict[str, Any]:
    """One hand-in output's text as ``{"problem", "name", "value"}``; raises Refused."""
    if isinstance(text, list) and all(isinstance(t, str) for t in text):
        text = "".join(text)
    if not isinstance(text, str):
        raise Refused("a hand-in is one line of text")
    if len(text) > MAX_HAND_IN_CHARS:
        raise Refused(f"the handed-in value is larger than {MAX_HAND_IN_CHARS} characters")
    try:
        obj = json.loads(text, parse_constant=_no_constant)
    except (ValueError, RecursionError) as exc:
        raise Refused(f"the hand-in is not valid JSON ({type(exc).__name__})") from None
    _depth_and_size(obj)
    if not (
        isinstance(obj, dict)
        and isinstance(obj.get("problem"), str)
        and isinstance(obj.get("name"), str)
        and "value" in obj
    ):
        raise Refused("the hand-in does not name its answer")
    return obj


# ---------------------------------------------------------------- judging


def _judge_value(problem, name, got, want, floor, rtol) -> tuple[bool, str]:
    if isinstance(got, Unreadable):
        return False, f"the value handed in was {got.why}"
    try:
        return compare(problem, name, got, value_of(want), floor, rtol)
    except Refused as exc:
        return False, str(exc)


def judge(item: dict[str, Any], key: dict[str, Any], handed: Any) -> tuple[bool, str]:
    """(passed, reason) of one graded item against the course key, from plain data."""
    problem, name = item["problem"], item["name"]
    if item["kind"] == "value":
        rule = key.get("entries", {}).get(problem, {}).get(name)
        if rule is None:
            return False, f"the course key has no entry [{problem}] {name}"
        try:
            got = value_of(handed)
        except Refused as exc:
            return False, str(exc)
        return _judge_value(problem, name, got, rule["value"], rule["floor"], rule["rtol"])
    expected = item["expected"]
    results = handed.get("results") if isinstance(handed, dict) else None
    if not isinstance(results, list) or len(results) != len(expected):
        return False, "no result for every hidden case"
    passed = 0
    first_fail = ""
    for i, (got, want) in enumerate(zip(results, expected, strict=True)):
        if got == {"raised": "ReferenceCalled"}:
            ok, why = False, REFERENCE_CALLED
        elif isinstance(got, dict) and set(got) == {"raised"}:
            # the kernel names it (a student's class): plain text, as every exception name
            ok, why = False, f"your function raised {_plain_name(str(got['raised']))[:60]}"
        else:
            label = f"{name}#{i}"
            try:
                value = value_of(got)
            except Refused as exc:
                value = Unreadable(f"refused: {exc}")
            ok, why = _judge_value(
                problem, label, value, want, max(item["atol"], 1e-12), item["rtol"]
            )
        passed += ok
        if not ok and not first_fail:
            first_fail = f"hidden case {i + 1}: {why}" if why else f"hidden case {i + 1}"
    if passed == len(expected):
        return True, f"{passed} of {len(expected)} hidden cases"
    return False, f"{passed} of {len(expected)} hidden cases match ({first_fail})"


def _plain_name(name: str) -> str:
    from .outputs import plain_name

    return plain_name(name)


def outcome(cell, items: list[dict[str, Any]], key: dict[str, Any]) -> tuple[bool, str]:
    """(passed, reason) of a test cell from its hand-in outputs only."""
    passed, reasons = _outcome(cell, items, key)
    return passed, "; ".join(full for full, _ in reasons)


_CASES = re.compile(r"^(\d+ of \d+ hidden cases match)")


def _outcome(cell, items, key) -> tuple[bool, list[tuple[str, str]]]:
    wanted = {(i["problem"], i["name"]): i for i in items}
    if not wanted:
        why = "this test has no trusted check (an instructor must grade it)"
        return False, [(why, why)]
    handed: dict[tuple[str, str], list[Any]] = {k: [] for k in wanted}
    refused = ""
    for out in cell.get("outputs", []):
        data = (
            out.get("data", {})
            if out.get("output_type") in ("display_data", "execute_result")
            else {}
        )
        if HAND_IN_MIME not in data:
            continue
        try:
            obj = parse_hand_in(data[HAND_IN_MIME])
        except Refused as exc:
            refused = refused or str(exc)
            continue
        pair = (obj["problem"], obj["name"])
        if pair in handed:
            handed[pair].append(obj["value"])
    reasons: list[tuple[str, str]] = []
    for pair, item in wanted.items():
        values = handed[pair]
        label = f"[{pair[0]}] {pair[1]}"
        if len(values) > 1:
            full = f"{label} was handed in {len(values)} times (once is graded)"
            reasons.append((full, f"{label} was handed in more than once (once is graded)"))
            continue
        if not values:
            reasons.append((f"{label}: " + (refused or _no_value(cell)), f"{label}: no value"))
            continue
        try:
            ok, why = judge(item, key, values[0])
        except Exception as exc:  # a last guard: data that is no value scores 0, never a crash
            ok, why = False, f"the handed-in data could not be read ({type(exc).__name__})"
        if not ok:
            cases = _CASES.match(why) if item["kind"] == "method" else None
            reasons.append(
                (
                    f"{label} does not match the key" + (f": {why}" if why else ""),
                    f"{label} does not match the key" + (f": {cases[1]}" if cases else ""),
                )
            )
    return (not reasons), reasons


def _no_value(cell) -> str:
    from .outputs import NOTE

    if any(NOTE in str(o.get("text", "")) for o in cell.get("outputs", [])):
        return "no value handed in (the cell's output was cut at the grader's limit)"
    errors = [o for o in cell.get("outputs", []) if o.get("output_type") == "error"]
    # (a method test's own fail-safe AnswerMismatch says nothing: the error before it)
    errors = [e for e in errors if e.get("ename") != "AnswerMismatch"] or errors
    if errors:
        e = errors[-1]
        return f"no value handed in (the cell raised {str(e.get('ename', ''))[:60]})"
    return "no value handed in"


def _outputs(passed: bool, reason: str, items: list[dict[str, Any]]) -> list:
    if passed:
        names = ", ".join(f"[{i['problem']}] {i['name']}" for i in items)
        text = f"{names}: matches the key (graded by the course's grader)\n"
        return [nbformat.v4.new_output("stream", name="stdout", text=text)]
    return [nbformat.v4.new_output("error", ename="AnswerMismatch", evalue=reason, traceback=[])]


class TrustedGrades(SaveAutoGrades):
    """``SaveAutoGrades`` whose test-cell scores come from hand-ins and the course key."""

    key_file = Unicode("", help="the course's trusted key (install_key)").tag(config=True)

    def preprocess(self, nb, resources):
        if not self.key_file:
            raise RuntimeError("TrustedGrades.key_file is not set (trusted.configure)")
        with open(self.key_file, encoding="utf-8") as fh:
            self._key = json.load(fh)
        assignment = resources["nbgrader"]["assignment"]
        student = resources["nbgrader"]["student"]
        root = Path(self.key_file).parent.parent
        self._key, record, note = student_key(self._key, root, assignment, student)
        if note:  # the gradebook's record of the variant: the first cell, and the notes
            nb.cells.insert(0, variant_cell(student, assignment, record, note))
            from . import state

            state.add_notes(root, student, assignment, [note])
        self._tests = self._key.get("tests", {}).get(assignment, {})
        self._first = set(repair.first_copies(nb.cells).values())
        return self._save_all(nb, resources)

    def _save_all(self, nb, resources):
        """``SaveAutoGrades.preprocess`` in one transaction: nbgrader commits the gradebook
        after every graded cell (each an SQLite commit, with its sync to disk: 11 % of a
        grader's time on 05's 40 test cells, py-spy); here the cells' grades and comments
        are committed once, at the end, so a grading step that dies half-way leaves none
        of them (the completion marker is not written either: graded again)."""
        from nbgrader.preprocessors import NbGraderPreprocessor, saveautogrades

        nbg = resources["nbgrader"]
        self.notebook_id, self.assignment_id = nbg["notebook"], nbg["assignment"]
        self.student_id, self.db_url = nbg["student"], nbg["db_url"]
        self.gradebook = saveautogrades.Gradebook(self.db_url)  # (its module's, as nbgrader)
        with self.gradebook:
            nb, resources = NbGraderPreprocessor.preprocess(self, nb, resources)
            self.gradebook.db.commit()
        return nb, resources

    def _add_comment(self, cell, resources) -> None:
        """nbgrader's ``_add_comment`` without its commit (:meth:`_save_all` commits)."""
        comment = self.gradebook.find_comment(
            cell.metadata["nbgrader"]["grade_id"],
            self.notebook_id,
            self.assignment_id,
            self.student_id,
        )
        unchanged = cell.metadata.nbgrader.get("checksum", None) == utils.compute_checksum(cell)
        comment.auto_comment = "No response." if unchanged and not utils.is_task(cell) else None

    def preprocess_cell(self, cell, resources, cell_index):
        gid = cell.get("metadata", {}).get("nbgrader", {}).get("grade_id")
        if gid is not None and cell_index not in self._first:  # one rule: the first copy
            if utils.is_grade(cell) and cell.cell_type == "code":
                text = f"a copy of {gid}: the first copy is graded\n"
                cell.outputs = [nbformat.v4.new_output("stream", name="stdout", text=text)]
            return cell, resources
        if utils.is_grade(cell) and cell.cell_type == "code" and not utils.is_solution(cell):
            items = self._tests.get(cell.metadata["nbgrader"]["grade_id"], [])
            passed, reasons = _outcome(cell, items, self._key)
            cell.outputs = _outputs(passed, "; ".join(f for f, _ in reasons), items)
            # the reason without the kernel's words, for the feedback (RedactTests)
            plain = "; ".join(p for _, p in reasons)
            mine = cell.metadata.setdefault("course_lib", {})
            mine["plain_reason"] = plain
            # a method test's reason comes from results made on hidden inputs: the
            # feedback shows only its plain form (feedback.RedactTests)
            mine["method"] = any(i["kind"] == "method" for i in items)
            self._passed, self._unchecked = passed, not items
        return super().preprocess_cell(cell, resources, cell_index)

    def _add_score(self, cell, resources) -> None:
        if cell.cell_type != "code" or utils.is_solution(cell):
            return super()._add_score(cell, resources)
        grade = self.gradebook.find_grade(
            cell.metadata["nbgrader"]["grade_id"],
            self.notebook_id,
            self.assignment_id,
            self.student_id,
        )
        grade.auto_score = float(grade.max_score) if self._passed else 0.0
        # a test cell the course key has no check for is left to the instructor
        grade.needs_manual_grade = grade.manual_score is not None or self._unchecked
        # (committed once for the notebook: _save_all)
