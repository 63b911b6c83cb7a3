"""``python -m tools.variants``: sample an assignment's variants, show a student's.

* ``sample 04_cables --n 200``: the rejection rate of each of the notebook's claims;
* ``show 04_cables --student ann [--course-dir build/course]``: the student's given data
  and key, from the course secret (``COURSE_DIR/grading/variant_secret``, made on first use);
* ``release 04_cables --students ann,bob --out DIR``: each student's variant file
  ``DIR/<student>/04_cables.variant.json`` (given data and hashed key, no plain key).
"""

from __future__ import annotations

import argparse
import json
import sys

from . import MODULES, course_secret, release_files, sample, student_variant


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
    print(json.dumps({"student": variant.student, "attempt": variant.attempt,
                      "given": variant.data, "key": variant.key}, indent=1))  # fmt: skip
    return 0


def _release(args: argparse.Namespace) -> int:
    secret = course_secret(args.course_dir)
    for path in release_files(secret, args.assignment, args.students.split(","), args.out):
        print(f"wrote {path}")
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
    v.set_defaults(run=_show)
    r = sub.add_parser("release", help="each student's variant file: given data, hashed key")
    r.add_argument("assignment", choices=sorted(MODULES))
    r.add_argument("--students", required=True, help="comma-separated student ids")
    r.add_argument("--course-dir", default="build/course")
    r.add_argument("--out", required=True)
    r.set_defaults(run=_release)
    args = parser.parse_args(argv)
    return int(args.run(args))


if __name__ == "__main__":
    sys.exit(main())
