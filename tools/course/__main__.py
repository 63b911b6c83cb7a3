"""``python -m tools.course key|release|autograde [COURSE_DIR] [options]``."""

from __future__ import annotations

import sys

# (rfc3987_syntax, a costly optional import of nbformat's jsonschema, is blocked by
# tools/course/__init__.py, which this module's package imports first)

USAGE = (
    "usage: python -m tools.course key | release [COURSE_DIR]"
    " | autograde [COURSE_DIR] [--jobs N] [--force] [--no-sandbox]"
)


def main(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):
        print(USAGE)
        return 0 if argv else 2
    cmd, rest = argv[0], argv[1:]
    if cmd == "key":
        from .key import build

        print(f"wrote {build()}")
        return 0
    if cmd == "release":
        from .release import main as release

        return release(rest)
    if cmd == "autograde":
        from .incremental import up_to_date

        done = up_to_date(rest)  # nothing new: decided without importing nbgrader
        if done is not None:
            return done
        from .autograde import main as autograde

        return autograde(rest)
    print(USAGE)
    return 2


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
