"""``python -m tools.variants``: sample an assignment's variants, show a student's.

* ``sample 04_cables --n 200``: the rejection rate of each of the notebook's claims;
* ``show 04_cables --student ann [--course-dir build/course] [--json]``: the student's
  given data (``P20.length = 4540 m``, with the data file's units) and key, from the course
  secret (``COURSE_DIR/grading/variant_secret``, made on first use);
* ``release 04_cables [--students ann,bob] [--course-dir build/course]``: each roster
  student's (the gradebook's, or ``--students``) variant file to deliver,
  ``COURSE_DIR/variants/<student>/04_cables.variant.json`` (given data and hashed key,
  no plain key), and their variant key for grading,
  ``COURSE_DIR/grading/variants/04_cables/<student>.json`` (``make release`` does the
  same for every assignment with variants); with ``--out DIR`` only the variant files,
  as ``DIR/<student>/04_cables.variant.json``;
* ``table 04_cables [--course-dir build/course]``: the class table (student, attempt,
  given data with units) of the released variants.
"""

from __future__ import annotations

import argparse
import json
import sys

from . import (
    MODULES,
    class_table,
    course_secret,
    given_lines,
    key_lines,
    release_course,
    release_files,
    roster,
    sample,
    student_variant,
)


def _sample(args: argparse.Namespace) -> int:
    result = sample(args.assignment, args.n)
    n = result["n"]
    print(f"{args.assignment}: {n} draws, {result['rejected']} rejected "
          f"({100 * result['rejected'] / n:.1f} %)")  # fmt: skip
    for claim, count in result["per_claim"].items():
        print(f"  {100 * count / n:5.1f} %  {claim}")
    return 0


def _show(args: argparse.Namespace) -> int:
    variant = student_variant(course_secret(args.course_dir), args.assignment, args.student)
    if args.json:
        print(json.dumps({"student": variant.student, "attempt": variant.attempt,
                          "given": variant.data, "key": variant.key}, indent=1))  # fmt: skip
        return 0
    print(f"{args.assignment}: variant of {variant.student}, attempt {variant.attempt}")
    print("given data:")
    for line in given_lines(variant.data):
        print(f"  {line}")
    print("key:")
    for line in key_lines(variant.key):
        print(f"  {line}")
    return 0


def _release(args: argparse.Namespace) -> int:
    students = args.students.split(",") if args.students else roster(args.course_dir)
    if not students:
        print(f"no students: the gradebook of {args.course_dir} has none (--students)")
        return 1
    if args.out:
        secret = course_secret(args.course_dir)
        for path in release_files(secret, args.assignment, students, args.out):
            print(f"wrote {path}")
        return 0
    changed = release_course(args.course_dir, args.assignment, students)
    print(f"{args.assignment}: {len(students)} students, {len(changed)} new or changed "
          f"variants ({', '.join(changed) or 'none'})")  # fmt: skip
    return 0


def _table(args: argparse.Namespace) -> int:
    rows = class_table(args.course_dir, args.assignment)
    if not rows:
        print(f"{args.assignment}: no variants released in {args.course_dir}")
        return 1
    print("student\tattempt\tgiven data")
    for row in rows:
        print(f"{row['student']}\t{row['attempt']}\t{'; '.join(row['given'])}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tools.variants", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    s = sub.add_parser("sample", help="rejection rate per claim")
    s.add_argument("assignment", choices=sorted(MODULES))
    s.add_argument("--n", type=int, default=200)
    s.set_defaults(run=_sample)
    v = sub.add_parser("show", help="a student's given data and key")
    v.add_argument("assignment", choices=sorted(MODULES))
    v.add_argument("--student", required=True)
    v.add_argument("--course-dir", default="build/course")
    v.add_argument("--json", action="store_true", help="as JSON (values without units)")
    v.set_defaults(run=_show)
    r = sub.add_parser("release", help="each student's variant file: given data, hashed key")
    r.add_argument("assignment", choices=sorted(MODULES))
    r.add_argument("--students", help="comma-separated student ids (default: the gradebook's)")
    r.add_argument("--course-dir", default="build/course")
    r.add_argument("--out", help="only the variant files, into this folder")
    r.set_defaults(run=_release)
    t = sub.add_parser("table", help="the class table: student, attempt, given data")
    t.add_argument("assignment", choices=sorted(MODULES))
    t.add_argument("--course-dir", default="build/course")
    t.set_defaults(run=_table)
    args = parser.parse_args(argv)
    return int(args.run(args))


if __name__ == "__main__":
    sys.exit(main())
