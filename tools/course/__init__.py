"""The nbgrader course built from the notebooks: student key, release, autograding.

* :mod:`tools.course.cells`     - our exercise markers, parsed once
* :mod:`tools.course.key`       - the student (hashed) key from ``data/answers.toml``
* :mod:`tools.course.source`    - instructor notebook -> nbgrader source notebook
* :mod:`tools.course.release`   - ``make release``: the course directory
* :mod:`tools.course.autograde` - ``make autograde``: grades, feedback, grades.csv
* :mod:`tools.course.sandbox`   - the grading kernel in bubblewrap (now
  :mod:`course_lib.grader.sandbox`, re-exported)

What nbgrader itself runs (config, staging, repairs, feedback, the sandbox launcher)
is in :mod:`course_lib.grader`, which ships in the wheel: a course folder needs no
checkout.
"""

import sys

# nbformat imports jsonschema, whose format checkers import rfc3987_syntax if it is
# installed (jupyter_events pulls it in): building its grammar costs 3 to 10 s of CPU per
# process, for an "iri" format no notebook schema uses. A None entry makes that optional
# import fail, which jsonschema expects and skips (nbformat's validation is unchanged:
# tests/tooling/test_quick_imports.py). Here, not only in __main__.py: every process that
# grades imports this package first, the spawned grading workers of autograde included
# (they import tools.course.autograde to run its functions).
sys.modules.setdefault("rfc3987_syntax", None)  # type: ignore[arg-type]
